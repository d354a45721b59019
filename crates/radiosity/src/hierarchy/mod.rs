//! Hierarchical radiosity with clustering, the second [`Strategy`]: interactions are links
//! between nodes at any level (Hanrahan, Salzman & Aupperle 1991), starting from the root
//! cluster's self-link, so no polygon pair is ever enumerated (Smits, Arvo & Greenberg 1994;
//! Sillion 1995). Refinement ([`links`]) splits a link's larger node while the link may carry
//! too much power wrongly; the solve gathers over links and pushes irradiance down and pulls
//! radiosity up the hierarchy ([`Hierarchy::gather`]); after each solve, links that now carry
//! too much are refined again ([`Hierarchy::refine`]), which is what adaptive subdivision is in
//! the patch-and-element method.
//!
//! Elements are the mesh's (one per polygon at the root, split into quadtrees as links ask),
//! so display, reports and saved solutions work unchanged. This strategy carries diffuse
//! interreflection, diffuse transmission (a translucent leaf is `E + rho H + tau H_twin`,
//! [`Hierarchy::twin_irradiance`], its faces' quadtrees kept alike by
//! [`Hierarchy::match_twins`]), light through panes (T'(theta) in every link ray, [`links`])
//! and the specular paths (mirror images, the panes' reflection, ray-cast paths through glass
//! and metal): extended rows on the leaves, by source node ([`Hierarchy::update_extended`],
//! [`Hierarchy::refine_extended`]), where a cluster seen through a mirror small enough by the
//! links' oracle is one lumped virtual source ([`Hierarchy::node_sources`]).

mod links;
mod tree;

use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;

use crate::mesh::Mesh;
use crate::solve::{Solution, Start, StepHook};
use crate::strategy::{Finished, History, Inputs, Strategy};
use crate::{Error, Stats};
pub use links::Link;
pub(crate) use links::LinkCache;
pub(crate) use crate::luminance;
use links::Refiner;
use tree::{Tree, NONE};

/// Bytes a link takes: itself, and its copy while links are re-sorted and refined.
const LINK_BYTES: u64 = 2 * std::mem::size_of::<Link>() as u64;
/// Bytes a node takes beyond itself: its representatives' list, its entry in the element map,
/// its link range, and the gather's per-node radiosity, irradiance and sums (five 3-vectors).
const NODE_EXTRA_BYTES: u64 = 24 + 4 + 8 + 5 * 24;
/// Bytes an element takes beyond itself in the finished solution: radiosity, irradiance and
/// direct share (f32 3-vectors), two sets of display corners, and display bookkeeping.
const ELEMENT_EXTRA_BYTES: u64 = 3 * 12 + 2 * 48 + 64;

/// What the hierarchy with `links` links, `nodes` nodes and `elements` mesh elements takes
/// (bytes): the measure the memory budget is held to.
pub(crate) fn footprint(links: usize, nodes: usize, elements: usize) -> u64 {
    let node = std::mem::size_of::<tree::Node>() as u64 + NODE_EXTRA_BYTES;
    let element = std::mem::size_of::<crate::mesh::Element>() as u64 + ELEMENT_EXTRA_BYTES;
    links as u64 * LINK_BYTES + nodes as u64 * node + elements as u64 * element
}

/// A receiver is split while its links together may carry this many times the threshold
/// wrongly.
const RECEIVER_FACTOR: f64 = 16.0;

/// The hierarchy's state over a solve.
pub struct Hierarchy {
    mesh: Mesh,
    tree: Tree,
    links: Vec<Link>,
    /// Per node, the range of its links in `links` (sorted by receiver).
    ranges: Vec<(u32, u32)>,
    leaves: Vec<u32>,
    history: History,
    /// Radiosity per node of the last gather.
    b: Vec<DVec3>,
    /// Irradiance per node pushed down in the last gather (leaves' is their total).
    h: Vec<DVec3>,
    /// The power a link may carry wrongly: the link threshold's share of the power that
    /// reaches scattering surfaces (see `from_parts`).
    epsilon: f64,
    /// How many times `epsilon` an extended row's source may bring before it is resolved
    /// finer: the emitted power over the power `epsilon` is a share of, so that extended rows
    /// keep the threshold of the emitted power they were measured at.
    extended_scale: f64,
    ambient: f64,
    link_time: f64,
    refined_links: usize,
    /// The emitted power (W, luminance; punctual lights' as they deliver it). The threshold is
    /// relative to `power / extended_scale`.
    power: f64,
    /// Links the memory budget left coarse, and the power they carry.
    stopped: usize,
    stopped_power: f64,
    /// The coarsest mesh and its tree (exposure measured), kept where a memory budget may make
    /// the links start again coarser.
    coarse: Option<(Mesh, Tree)>,
    /// How many times the threshold was raised to fit the links in the memory budget.
    coarsened: f64,
    /// Restored from a checkpoint: the links are there already.
    restored: bool,
    /// Per node, a translucent leaf's twin on the other face ([`Hierarchy::find_twins`]; empty
    /// in a scene without translucency).
    twins: Vec<u32>,
    /// Per node, a leaf's extended row (mirror images, ray-cast paths through glass and metal)
    /// by source node ([`Hierarchy::update_extended`]; empty where
    /// the plan has no extended effect).
    extended: Vec<Option<crate::extended::ExtRow>>,
    /// Surface nodes that gathered the whole scene by rays, with what those rays found through
    /// the planar reflectors (source node, RGB factor): the leaves at and below them take this
    /// for the mirror images' chains in their extended rows ([`links::Probe::gather`]).
    mirrored: std::collections::HashMap<u32, Vec<(u32, glam::Vec3)>>,
    /// Receivers that gathered by rays ([`links::Probe::gather`]).
    gathered: usize,
    /// Per node, the caustic irradiance shot into it (leaves only; [`crate::extended::caustics`]),
    /// binned again whenever the leaves change.
    caustic: Vec<DVec3>,
    /// Per node, the punctual lights' direct irradiance (leaves only; [`crate::punctual`]), and
    /// whether it is known (computed for new leaves at each gather).
    punctual: Vec<Option<DVec3>>,
    extended_counters: crate::extended::ExtendedCounters,
    /// Seconds spent on extended rows, and the part of it inside gathers (which the driver
    /// counts as solving).
    extended_time: f64,
    extended_in_gather: f64,
    /// Per node, its range of `hidden` (sorted by receiver at the end, [`Hierarchy::conclude`]).
    hidden_ranges: Vec<(u32, u32)>,
    /// Transfers of an earlier solve of this geometry, and this solve's (`--form-factor-cache`).
    link_cache: Option<Arc<LinkCache>>,
    /// Pairs whose kept rays were all blocked, for the leaf gather (factor zero).
    hidden: Vec<(u32, u32)>,
    leaf_gather_time: f64,
    /// Counts of the links' shafts (refinement's and the leaf gather's).
    shafts: Arc<links::ShaftStats>,
    /// Per leaf, once refinement has stopped: irradiance and radiosity after the leaf gather,
    /// and the direct share of the irradiance ([`Hierarchy::conclude`]).
    concluded: Option<[Vec<DVec3>; 3]>,
}

/// Links and hidden pairs counted as links for [`footprint`]: a hidden pair (receiver and source,
/// 8 bytes) takes a quarter of a link's bytes.
pub(crate) fn link_equivalents(links: usize, hidden: usize) -> usize {
    links + hidden / 4
}

/// Sorts `links` by `pair` (receiver, source) and returns each of the `nodes` nodes' range of
/// them as a receiver.
fn by_receiver<T>(links: &mut [T], nodes: usize, pair: impl Fn(&T) -> (u32, u32)) -> Vec<(u32, u32)> {
    links.sort_by_key(&pair);
    let mut ranges = vec![(0, 0); nodes];
    let mut k = 0;
    while k < links.len() {
        let (r, start) = (pair(&links[k]).0, k);
        while k < links.len() && pair(&links[k]).0 == r {
            k += 1;
        }
        ranges[r as usize] = (start as u32, k as u32);
    }
    ranges
}

/// A hidden pair's source is left out of a leaf's gather where it can give no more than this
/// share of the leaf's irradiance: they are many (11 M on the office floor, of which 3% prove
/// visible from some leaf), so the bar is higher than [`LEAF_GATHER_SHARE`]; 0.002 instead of
/// 0.01 made the office 0.1 points better in a third more time.
const HIDDEN_SHARE: f64 = 0.01;

/// Receiver points per axis with which the punctual lights' power is estimated on the coarsest
/// leaves, for the threshold's scale.
const PUNCTUAL_POWER_POINTS: u32 = 8;

/// What a leaf gets from a link above it in the leaf gather ([`Hierarchy::leaf_shares`]):
/// its own factor, and where its visible rays fell on the source.
struct LeafShare {
    leaf: u32,
    /// The link in `links` (its mean taken out), or `NONE` for a hidden pair's.
    link: u32,
    source: u32,
    factor: f64,
    bins: [u8; 8],
}

/// Exposure rays per node along each axis ([`tree::Node::exposed`]).
const EXPOSURE_RAYS: u32 = 4;

/// The leaf gather retakes a link's factor at the leaves below its receiver where the factor
/// varies over the receiver by more than this share of its mean...
const LEAF_GATHER_SPREAD: f64 = 0.05;

/// ... and where the most it can be wrong by at a leaf (the source's radiosity seen times the
/// factor's spread) is above this share of the leaf's irradiance.
const LEAF_GATHER_SHARE: f64 = 2e-4;

/// Leaves split where their indirect radiosity differs from a neighbour's by this many times
/// the adaptive threshold ([`Hierarchy::refine_gradients`]). Measured on the translucent screen
/// against Mitsuba (patch and element 1.32% in 1.6 s): without it 2.44% in 1.0 s; at 3 times,
/// 1.36% in 1.3 s; at 4.5, 1.92%; at 6, 2.48%. On the office at 3 it costs no time that
/// shows (38 to 40 s); on the office floor 13% more leaves and time. Splitting on the whole
/// radiosity instead (direct light included, which the final gather takes again per pixel)
/// cost the office 20% and the floor 45%.
const GRADIENT_SCALE: f64 = 3.0;

/// Leaves whose second draw of extended rows is held at once ([`Hierarchy::refine_extended`]).
const PROBE_CHUNK: usize = 16_384;

/// Where less than this share of the emitted power reaches surfaces that scatter it, the link
/// threshold is a share of what does. A window room in a sky box (0.7% reaches its walls) had
/// its interior's light 12% short at the emitted power's threshold, and 1% with it; the public
/// living room (22%) was as right either way (7.9% and 7.8% on 4x4 blocks, means within 0.1%
/// and 1.2%), in 1.45 times the time with it.
const REACHED_SHARE: f64 = 0.1;

/// The link threshold is raised at most this many times (doubling) to fit the budget.
const MAX_COARSENINGS: u32 = 12;

impl Hierarchy {
    /// The strategy over `mesh` (one element per polygon: [`crate::mesh::MeshSizes::coarsest`]);
    /// an error if that coarsest level does not fit in the memory budget.
    pub fn new(mesh: Mesh, inputs: &Inputs) -> Result<Hierarchy, Error> {
        let settings = inputs.settings;
        if let Some(budget) = settings.hierarchy.memory_budget {
            // The coarsest level: a node per polygon, as many clusters, a link per polygon.
            let polygons = mesh.polygons.len();
            let need = footprint(polygons, 2 * polygons, mesh.elements.len());
            if need > budget {
                return Err(Error::TooLarge(format!("the hierarchy's coarsest level ({polygons} polygons) needs {} MiB, over the memory budget of {} MiB (--memory-budget)", need >> 20, budget >> 20)));
            }
        }
        let mut tree = Tree::build(&mesh, settings.refine.min_element_size * mesh.scope.length);
        tree.measure_exposure(&mesh, inputs.accel, &inputs.plan.panes, EXPOSURE_RAYS);
        Ok(Hierarchy::from_parts(mesh, tree, inputs))
    }

    /// Reuses and fills `cache`'s transfers (see [`LinkCache`]).
    pub(crate) fn with_link_cache(mut self, cache: Arc<LinkCache>) -> Hierarchy {
        self.link_cache = Some(cache);
        self
    }

    /// The strategy over the coarsest `mesh` and its `tree`, before any link.
    fn from_parts(mesh: Mesh, tree: Tree, inputs: &Inputs) -> Hierarchy {
        let settings = inputs.settings;
        // Kept to start again from under a memory budget (one element per polygon: small).
        let coarse = settings.hierarchy.memory_budget.map(|_| (mesh.clone(), tree.clone()));
        // The power scale the threshold is relative to (what the emitters give off), and the
        // ambient radiosity a room of the scene's mean reflectance would reach, which sources
        // not yet solved are assumed to have.
        let (mut power, mut area, mut rho) = (0.0, 0.0, 0.0);
        for n in tree.nodes.iter().filter(|n| !n.is_cluster() && n.parent != NONE && tree.nodes[n.parent as usize].is_cluster()) {
            power += luminance(n.emission) * n.area;
            area += n.area;
            rho += luminance(n.scattering()) * n.area;
        }
        // Punctual lights' power counts as the emitters' does: what they deliver to the
        // surfaces, estimated on the coarsest leaves (8x8 points each, with their shadow rays).
        // Their bound (a directional light's irradiance over a disc the scene's size) would
        // overstate a sun seen through a window many times, and the threshold with it: on the
        // sunlit room 25 times, which left its walls 2.8% too bright (7.5% on 4x4 blocks).
        let scope = mesh.scope;
        let mut reached = scope.emitted_onto_scatterers(inputs.scene, &mesh, inputs.accel);
        if !inputs.scene.lights.is_empty() {
            let leaves = mesh.leaves();
            let given = crate::punctual::irradiance(inputs.scene, &mesh, inputs.accel, &inputs.plan.panes, &leaves, PUNCTUAL_POWER_POINTS);
            for (&e, h) in leaves.iter().zip(&given) {
                let el = &mesh.elements[e as usize];
                let delivered = luminance(*h) * el.area;
                power += delivered;
                if scope.contains(mesh.rect_corners(el.polygon, el.rect).iter().sum::<DVec3>() / 4.0) {
                    reached += delivered;
                }
            }
        }
        // The threshold is a share of the power that reaches surfaces that scatter it: where
        // less than [`REACHED_SHARE`] of the emitted power does (a sky box's faces light each
        // other, black, far more than the room inside), that, else the emitted power, as it
        // always was. A local scope's is what reaches its detail, by its emitters' rays and its
        // coarsest leaves' share of the punctual lights (see `crate::scope`). Nothing reaching
        // them: the emitted power.
        let threshold_power = if reached > 0.0 && (scope.is_local() || reached < REACHED_SHARE * power) { power.min(reached) } else { power };
        let mean_rho = if area > 0.0 { (rho / area).min(0.99) } else { 0.0 };
        let mean_b = if area > 0.0 { power / area / (1.0 - mean_rho) } else { 0.0 };
        let ambient = mean_b * mean_rho;
        let leaves = mesh.leaves();
        Hierarchy { mesh, tree, links: Vec::new(), ranges: Vec::new(), leaves, history: History::default(), b: Vec::new(), h: Vec::new(), epsilon: settings.hierarchy.link_threshold * threshold_power, extended_scale: power / threshold_power.max(f64::MIN_POSITIVE), ambient, link_time: 0.0, refined_links: 0, power, stopped: 0, stopped_power: 0.0, coarse, coarsened: 1.0, restored: false, twins: Vec::new(), extended: Vec::new(), mirrored: Default::default(), gathered: 0, caustic: Vec::new(), punctual: Vec::new(), extended_counters: Default::default(), extended_time: 0.0, extended_in_gather: 0.0, hidden_ranges: Vec::new(), link_cache: None, hidden: Vec::new(), leaf_gather_time: 0.0, shafts: Default::default(), concluded: None }
    }

    /// What deciding a pair and estimating a transfer read.
    fn probe<'a>(&self, inputs: &Inputs<'a>) -> links::Probe<'a> {
        links::Probe { accel: inputs.accel, epsilon: self.epsilon, ambient: self.ambient, rays: inputs.settings.hierarchy.visibility_rays, panes: &inputs.plan.panes, plan: inputs.plan, cache: self.link_cache.clone(), use_shafts: inputs.settings.hierarchy.shafts, shafts: self.shafts.clone() }
    }

    fn refiner<'a>(&self, inputs: &Inputs<'a>) -> Refiner<'a> {
        Refiner {
            scene: inputs.scene,
            probe: self.probe(inputs),
            budget: inputs.settings.hierarchy.memory_budget,
            links_elsewhere: std::cell::Cell::new(self.links.len()),
            stopped: std::cell::Cell::new(0),
            stopped_power: std::cell::Cell::new(0.0),
            abandon_at_budget: false,
            progress: inputs.progress,
            decided: std::cell::Cell::new(0),
            branching: std::cell::Cell::new(1.0),
            hidden: Default::default(),
            mirrored: Default::default(),
            gathered: Default::default(),
            hidden_elsewhere: self.hidden.len(),
        }
    }

    /// Takes the refiner's count of links the budget left coarse.
    fn tally(&mut self, refiner: &Refiner) {
        self.stopped += refiner.stopped.get();
        self.stopped_power += refiner.stopped_power.get();
        self.hidden.append(&mut refiner.hidden.borrow_mut());
        self.mirrored.extend(refiner.mirrored.take());
        self.gathered += refiner.gathered.get();
    }

    /// Splits receivers whose links together may carry too much power wrongly, though each
    /// alone is within the threshold (a corner's links err the same way), and refines their
    /// links onto the children; repeated until none is left. Returns how many were split.
    fn refine_receivers(&mut self, refiner: &Refiner, scene: &radray_scene::Scene, b: &mut Vec<DVec3>) -> usize {
        let mut split_count = 0;
        for _ in 0..=crate::mesh::MAX_LEVEL {
            let mut total = vec![0.0f64; self.tree.nodes.len()];
            for l in &self.links {
                total[l.receiver as usize] += refiner.link_error(&self.tree, l, b);
            }
            let over: Vec<bool> = (0..self.tree.nodes.len() as u32).map(|n| total[n as usize] > RECEIVER_FACTOR * refiner.probe.epsilon_at(&self.tree, n) && self.tree.splittable(&self.mesh, n) && !self.tree.nodes[n as usize].is_cluster()).collect();
            if !over.iter().any(|&o| o) {
                break;
            }
            refiner.links_elsewhere.set(self.links.len());
            if refiner.over_budget(&self.tree, &self.mesh, 0) {
                for l in self.links.iter().filter(|l| over[l.receiver as usize]) {
                    refiner.stop(refiner.carried(&self.tree, l, b));
                }
                break;
            }
            let (moved, kept): (Vec<Link>, Vec<Link>) = std::mem::take(&mut self.links).into_iter().partition(|l| over[l.receiver as usize]);
            self.links = kept;
            let mut splits = Vec::new();
            let mut out = Vec::new();
            let count = moved.len();
            for (k, l) in moved.into_iter().enumerate() {
                // Each split is held to the budget, not only the round's first: the links kept,
                // those still to be moved, and (pending, as `refine` counts them) those made.
                refiner.links_elsewhere.set(self.links.len() + count - k);
                if refiner.over_budget(&self.tree, &self.mesh, out.len()) {
                    refiner.stop(refiner.carried(&self.tree, &l, b));
                    self.links.push(l);
                    continue;
                }
                let before = self.tree.nodes.len();
                let kids = self.tree.split(&mut self.mesh, scene, l.receiver, &mut splits);
                self.tree.inherit(b);
                if before < self.tree.nodes.len() {
                    split_count += 1;
                }
                for c in kids {
                    refiner.refine(&mut self.tree, &mut self.mesh, c, l.source, b, &mut splits, &mut out);
                    self.tree.inherit(b);
                }
            }
            self.links.extend(out);
            self.history.splits.extend(splits);
        }
        split_count
    }

    /// Splits translucent leaves wherever the other face is split further, until the two
    /// faces' quadtrees match: a face's radiosity is `E + rho H + tau H_twin`, and the light
    /// through a screen from a lamp behind it varies as finely as the lit face's irradiance,
    /// which that face's own links (dim, on the dark side) never ask for. New leaves take their
    /// parent's links by the push, and their parent's value in `b`. Returns how many were split.
    fn match_twins(&mut self, scene: &radray_scene::Scene, b: &mut Vec<DVec3>) -> usize {
        let mut count = 0;
        loop {
            let split: Vec<u32> = (0..self.tree.nodes.len() as u32)
                .filter(|&n| {
                    self.twin_element(n).is_some_and(|t| {
                        let twin = &self.mesh.elements[t as usize];
                        twin.rect == self.mesh.elements[self.tree.nodes[n as usize].element as usize].rect && twin.children.is_some() && self.tree.splittable(&self.mesh, n)
                    })
                })
                .collect();
            if split.is_empty() {
                return count;
            }
            let mut splits = Vec::new();
            for n in split {
                self.tree.split(&mut self.mesh, scene, n, &mut splits);
                self.tree.inherit(b);
                count += 1;
            }
            self.history.splits.extend(splits);
        }
    }

    /// Splits the leaves whose extended rows bring them too much power to leave unresolved
    /// (what the mirror images or the glass carry is in no link's error, so the links never
    /// split the spot a mirror throws the light onto, or a glass sphere's caustic), level by
    /// level while the power exceeds the link threshold; each level's new leaves get rows of
    /// their own first. Decided on a second, independent draw of the rows: a small light seen
    /// through a glossy lobe or a sphere is hit by few rays, and splitting where the kept draw
    /// happened to be high (and keeping it where it was low) left the glossy box 10% dark.
    /// Returns how many were split.
    fn refine_extended(&mut self, inputs: &Inputs, b: &mut Vec<DVec3>) -> usize {
        if !inputs.plan.has_extended() || b.is_empty() {
            return 0;
        }
        let mut count = 0;
        // After the first level only the new leaves are decided: the others' second draw and
        // the radiosity it is weighed by are those that kept them already.
        let mut new_from = 0;
        for _ in 0..=crate::mesh::MAX_LEVEL {
            self.update_extended(inputs, b);
            // Leaves whose row is empty see no mirror, pane or object at all (a fact of
            // geometry, not of the draw's luck): no second draw for them.
            let leaves: Vec<u32> = (new_from..self.extended.len() as u32).filter(|&n| (self.extended[n as usize].as_ref().is_some_and(|r| !r.is_empty()) || self.caustic_at(n) != DVec3::ZERO) && self.tree.splittable(&self.mesh, n)).collect();
            new_from = self.tree.nodes.len() as u32;
            // A chunk of leaves at a time, each row dropped once its power is known: the rows
            // of a quarter million leaves seen by mirrors held 8 GB a draw.
            let mut over: Vec<u32> = Vec::new();
            for chunk in leaves.chunks(PROBE_CHUNK) {
                let probe = self.leaf_rows(inputs, chunk, 1, b);
                over.extend(chunk.iter().zip(&probe).filter(|&(&n, row)| {
                    let node = &self.tree.nodes[n as usize];
                    // The caustic's particles are not drawn again by a split, so the kept ones
                    // decide for them without bias.
                    let power = luminance(node.scattering()) * luminance(self.row_irradiance(row, b) + self.caustic_at(n)) * node.area;
                    power > self.epsilon * self.extended_scale
                }).map(|(&n, _)| n));
            }
            if over.is_empty() {
                break;
            }
            let mut splits = Vec::new();
            for &n in &over {
                self.tree.split(&mut self.mesh, inputs.scene, n, &mut splits);
                self.tree.inherit(b);
            }
            self.history.splits.extend(splits);
            count += over.len();
        }
        count
    }

    /// Splits the leaves whose indirect radiosity differs from a neighbour's by more than
    /// [`GRADIENT_SCALE`] times the adaptive threshold (`--refine-threshold`, as patch and
    /// element's adaptive subdivision does, [`crate::adaptive`]): the links' oracle bounds the
    /// power a link may carry wrongly, not how a steep but well carried gradient looks between
    /// leaves (a translucent screen's face, bright under the lamp behind it and dim at its
    /// edges, rippled 8% on 4x4 blocks), and the leaf gather retakes each varying link's factor
    /// at the new leaves. Indirect, since the final gather takes the direct light again per
    /// pixel; radiosity, since a dark surface's irradiance edges do not show. Decided on the
    /// solve's values, before the links are refined. Returns how many were split.
    fn refine_gradients(&mut self, inputs: &Inputs, refiner: &Refiner, b: &mut Vec<DVec3>) -> usize {
        if b.len() < self.tree.nodes.len() {
            return 0;
        }
        // The light the final gather leaves to pass one: all but the emission and the direct
        // light reflected, which it takes again per pixel. A translucent face's light from
        // the lamp behind it stays (no shadow ray from its dark side reaches the lamp).
        // Leaves in node order, the tree's (the mesh's leaves include specular polygons').
        let nodes: Vec<u32> = (0..self.tree.nodes.len() as u32).filter(|&n| self.tree.nodes[n as usize].child_count == 0 && !self.tree.nodes[n as usize].is_cluster()).collect();
        let leaves: Vec<u32> = nodes.iter().map(|&n| self.tree.nodes[n as usize].element).collect();
        let direct = self.pushed(&self.emission());
        let radiosity: Vec<DVec3> = nodes
            .iter()
            .map(|&n| {
                let node = &self.tree.nodes[n as usize];
                let punctual = self.punctual.get(n as usize).copied().flatten().unwrap_or(DVec3::ZERO);
                (b[n as usize] - node.emission - node.reflectance * (direct[n as usize] + punctual)).max(DVec3::ZERO)
            })
            .collect();
        let settings = crate::adaptive::RefineSettings { threshold: GRADIENT_SCALE * inputs.settings.refine.threshold, ..inputs.settings.refine };
        let chosen = crate::adaptive::select(&self.mesh, &leaves, &radiosity, &radiosity, &settings);
        let mut splits = Vec::new();
        let mut count = 0;
        for e in chosen {
            // Within the memory budget, as the links' splits are.
            if refiner.over_budget(&self.tree, &self.mesh, 0) {
                break;
            }
            let n = self.tree.node_of_element[e as usize];
            if n != NONE && self.tree.splittable(&self.mesh, n) {
                self.tree.split(&mut self.mesh, inputs.scene, n, &mut splits);
                count += 1;
            }
        }
        self.tree.inherit(b);
        self.history.splits.extend(splits);
        count
    }

    /// Sorts the links by receiver and indexes them.
    fn index_links(&mut self) {
        self.ranges = by_receiver(&mut self.links, self.tree.nodes.len(), |l| (l.receiver, l.source));
        self.leaves = self.mesh.leaves();
    }

    /// Pushes irradiance down from `n` (with `above` gathered by its ancestors): writes `h`, per
    /// node what it and its ancestors gathered (a leaf's total irradiance).
    fn push(&self, n: u32, above: DVec3, gathered: &[DVec3], h: &mut [DVec3]) {
        let node = &self.tree.nodes[n as usize];
        let total = above + gathered[n as usize];
        h[n as usize] = total;
        // A cluster's links carry light to its members' elements only by their own links.
        let down = if node.is_cluster() { DVec3::ZERO } else { total };
        for &c in node.children() {
            self.push(c, down, gathered, h);
        }
    }

    /// Pushes irradiance down and pulls radiosity up the tree from the gathered irradiance per
    /// node: writes `h` ([`Hierarchy::push`]) and `b`, per node its radiosity (a leaf's `E +
    /// rho H + tau H_twin`, a parent's the mean of its children's by [`Tree::weight`]).
    fn push_pull(&self, gathered: &[DVec3], b: &mut [DVec3], h: &mut [DVec3]) {
        let root = self.tree.root;
        self.push(root, DVec3::ZERO, gathered, h);
        self.radiosity_up(root, h, b);
    }

    /// Leaf radiosity from the irradiance `h`, pulled up from `n`; returns `n`'s.
    fn radiosity_up(&self, n: u32, h: &[DVec3], b: &mut [DVec3]) -> DVec3 {
        let node = &self.tree.nodes[n as usize];
        let value = if node.child_count == 0 {
            node.emission + node.reflectance * h[n as usize] + node.transmittance * self.twin_irradiance(n, h)
        } else {
            let (mut sum, mut area) = (DVec3::ZERO, 0.0);
            for &c in node.children() {
                let a = self.tree.weight(c);
                sum += self.radiosity_up(c, h, b) * a;
                area += a;
            }
            if area > 0.0 {
                sum / area
            } else {
                DVec3::ZERO
            }
        };
        b[n as usize] = value;
        value
    }

    /// What the other face of translucent leaf `n` receives over `n`'s rectangle: the mean by
    /// area of the irradiance of its twin's leaves there (zero where `n` has no twin).
    fn twin_irradiance(&self, n: u32, h: &[DVec3]) -> DVec3 {
        match self.twins.get(n as usize) {
            Some(&t) if t != NONE => self.mean_irradiance(t, h),
            _ => DVec3::ZERO,
        }
    }

    /// The mean by area of the leaves' irradiance below surface node `n`.
    fn mean_irradiance(&self, n: u32, h: &[DVec3]) -> DVec3 {
        let node = &self.tree.nodes[n as usize];
        if node.child_count == 0 {
            return h[n as usize];
        }
        let (mut sum, mut area) = (DVec3::ZERO, 0.0);
        for &c in node.children() {
            let a = self.tree.nodes[c as usize].area;
            sum += self.mean_irradiance(c, h) * a;
            area += a;
        }
        if area > 0.0 {
            sum / area
        } else {
            DVec3::ZERO
        }
    }

    /// Finds, for every translucent leaf, the node of its polygon's other face over the same
    /// rectangle (or the leaf there that holds it): the faces share their (u, v) map and
    /// lattice, so the two quadtrees' rectangles line up wherever both are split.
    fn find_twins(&mut self) {
        self.twins.clear();
        if !self.tree.nodes.iter().any(|n| n.transmittance.max_element() > 0.0) {
            return;
        }
        self.twins = (0..self.tree.nodes.len() as u32).map(|n| self.twin_element(n).and_then(|e| self.tree.node_of_element.get(e as usize).copied()).unwrap_or(NONE)).collect();
    }

    /// For translucent leaf `n`, the element of its polygon's other face over the same
    /// lattice rectangle (or the leaf there that holds it); `None` for any other node.
    fn twin_element(&self, n: u32) -> Option<u32> {
        let node = &self.tree.nodes[n as usize];
        if node.child_count > 0 || node.is_cluster() || node.transmittance.max_element() <= 0.0 {
            return None;
        }
        let el = &self.mesh.elements[node.element as usize];
        self.mesh.other_face(el.polygon).map(|other| self.mesh.element_over(other, el.rect))
    }

    /// Pulls leaf values up the tree below `n` (means weighted by [`Tree::weight`]); returns
    /// `n`'s.
    fn pull(&self, n: u32, b: &mut [DVec3]) -> DVec3 {
        let node = &self.tree.nodes[n as usize];
        if node.child_count == 0 {
            return b[n as usize];
        }
        let (mut sum, mut area) = (DVec3::ZERO, 0.0);
        for &c in node.children() {
            let a = self.tree.weight(c);
            sum += self.pull(c, b) * a;
            area += a;
        }
        b[n as usize] = if area > 0.0 { sum / area } else { DVec3::ZERO };
        b[n as usize]
    }

    /// What every node gathers over its links and its extended row from per-node radiosity
    /// `b`.
    fn gather_all(&self, b: &[DVec3]) -> Vec<DVec3> {
        let mut gathered = self.gather_links(b);
        for (n, g) in gathered.iter_mut().enumerate().take(self.extended.len()) {
            *g += self.extended_irradiance(n as u32, b);
        }
        for (g, p) in gathered.iter_mut().zip(&self.punctual) {
            *g += p.unwrap_or(DVec3::ZERO);
        }
        gathered
    }

    /// The punctual lights' direct irradiance of the leaves that have none yet (and none for
    /// nodes split since).
    fn update_punctual(&mut self, inputs: &Inputs) {
        if inputs.scene.lights.is_empty() {
            return;
        }
        self.punctual.resize(self.tree.nodes.len(), None);
        let mut missing = Vec::new();
        for (k, node) in self.tree.nodes.iter().enumerate() {
            if node.is_cluster() || node.child_count > 0 {
                self.punctual[k] = None;
            } else if self.punctual[k].is_none() {
                missing.push(k as u32);
            }
        }
        let elements: Vec<u32> = missing.iter().map(|&n| self.tree.nodes[n as usize].element).collect();
        let h = crate::punctual::irradiance(inputs.scene, &self.mesh, inputs.accel, &inputs.plan.panes, &elements, inputs.settings.formfactor.receiver_samples);
        for (n, v) in missing.into_iter().zip(h) {
            self.punctual[n as usize] = Some(v);
        }
    }

    /// Gives every leaf its extended row (computed for the leaves that have none) and takes
    /// them from nodes split since: light through mirrors, panes' reflection, glass and metal
    /// reaches leaves only, and the push must not hand a parent's row down on top of its
    /// children's.
    fn update_extended(&mut self, inputs: &Inputs, b: &[DVec3]) {
        if !inputs.plan.has_extended() {
            return;
        }
        self.extended.resize(self.tree.nodes.len(), None);
        self.bin_caustics(inputs);
        let mut missing = Vec::new();
        for (k, node) in self.tree.nodes.iter().enumerate() {
            let leaf = !node.is_cluster() && node.child_count == 0;
            if !leaf {
                self.extended[k] = None;
            } else if self.extended[k].is_none() {
                missing.push(k as u32);
            }
        }
        if missing.is_empty() {
            return;
        }
        let rows = self.leaf_rows(inputs, &missing, 0, b);
        for (n, row) in missing.into_iter().zip(rows) {
            self.extended[n as usize] = Some(row);
        }
    }

    /// Draw `draw` of the extended rows of leaves `nodes` ([`Hierarchy::extended_rows`]), where
    /// a leaf is at or below a receiver that gathered the whole scene by rays
    /// ([`Hierarchy::mirrored`]), with what those rays found through the reflectors in place of
    /// the mirror images' chains.
    fn leaf_rows(&mut self, inputs: &Inputs, nodes: &[u32], draw: u64, b: &[DVec3]) -> Vec<crate::extended::ExtRow> {
        let gathered: Vec<Option<u32>> = nodes
            .iter()
            .map(|&n| {
                let mut up = n;
                while up != NONE && !self.tree.nodes[up as usize].is_cluster() {
                    if self.mirrored.contains_key(&up) {
                        return Some(up);
                    }
                    up = self.tree.nodes[up as usize].parent;
                }
                None
            })
            .collect();
        let without_chains: Vec<bool> = gathered.iter().map(Option::is_some).collect();
        let mut rows = self.extended_rows(inputs, nodes, draw, b, Some(&without_chains));
        for (row, by) in rows.iter_mut().zip(gathered) {
            let Some(g) = by else { continue };
            row.sources.extend(self.mirrored[&g].iter().copied());
            links::merge_by_source(&mut row.sources);
        }
        rows
    }

    /// Draw `draw` of the extended rows of leaves `nodes` (0: the rows kept), timed; `b` is the
    /// radiosity per node known so far (empty before the first solve), for the oracle that
    /// lumps clusters seen through mirrors.
    fn extended_rows(&mut self, inputs: &Inputs, nodes: &[u32], draw: u64, b: &[DVec3], without_chains: Option<&[bool]>) -> Vec<crate::extended::ExtRow> {
        let t = Instant::now();
        let elements: Vec<u32> = nodes.iter().map(|&n| self.tree.nodes[n as usize].element).collect();
        let f = &inputs.settings.formfactor;
        let sources = self.node_sources(b);
        let rows = crate::extended::compute_rows_by_node(inputs.plan, inputs.scene, &self.mesh, inputs.accel, &elements, f.receiver_samples, f.source_samples, &self.extended_counters, inputs.progress, &sources, draw, without_chains);
        self.extended_time += t.elapsed().as_secs_f64();
        rows
    }

    /// The tree as the extended rows' sources: clusters with their representatives, the
    /// polygons' roots, and the radiosity the oracle takes each to have (as a link's source:
    /// its own in `b`, at least its emission and the ambient estimate).
    fn node_sources(&self, b: &[DVec3]) -> crate::extended::NodeSources<'_> {
        use crate::extended::{Member, SourceKind, SourceNode};
        let mut patch_node = vec![NONE; self.mesh.patches.len()];
        let nodes = self
            .tree
            .nodes
            .iter()
            .enumerate()
            .map(|(k, node)| {
                let kind = if node.is_cluster() {
                    let members = self.tree.samples[k]
                        .iter()
                        .map(|&(m, stands_for)| {
                            let mn = &self.tree.nodes[m as usize];
                            Member { element: mn.element, centre: mn.centre, normal: mn.normal, area: mn.area, stands_for }
                        })
                        .collect();
                    SourceKind::Cluster { children: node.children().to_vec(), members }
                } else if self.mesh.elements[node.element as usize].level == 0 {
                    let patch = self.mesh.elements[node.element as usize].patch;
                    patch_node[patch as usize] = k as u32;
                    SourceKind::Polygon(patch)
                } else {
                    SourceKind::Below
                };
                let radiosity = b.get(k).map_or(0.0, |v| luminance(*v)).max(luminance(node.emission)).max(self.ambient);
                SourceNode { centre: node.centre, radius: node.radius, radiosity, kind }
            })
            .collect();
        crate::extended::NodeSources { node_of_element: &self.tree.node_of_element, patch_node, nodes, root: self.tree.root, epsilon: self.epsilon * self.extended_scale }
    }

    /// The caustic particles binned into the current leaves.
    fn bin_caustics(&mut self, inputs: &Inputs) {
        if inputs.caustics.landed() == 0 {
            return;
        }
        let by_element = inputs.caustics.irradiance(&self.mesh);
        self.caustic = vec![DVec3::ZERO; self.tree.nodes.len()];
        for (k, node) in self.tree.nodes.iter().enumerate() {
            if !node.is_cluster() && node.child_count == 0 {
                self.caustic[k] = by_element[node.element as usize];
            }
        }
    }

    /// The caustic irradiance of leaf `n` (zero elsewhere).
    fn caustic_at(&self, n: u32) -> DVec3 {
        self.caustic.get(n as usize).copied().unwrap_or(DVec3::ZERO)
    }

    /// The irradiance leaf `n` gathers over its extended row from per-node radiosity `b`, and
    /// the caustic shot into it.
    fn extended_irradiance(&self, n: u32, b: &[DVec3]) -> DVec3 {
        let row = match self.extended.get(n as usize) {
            Some(Some(row)) => self.row_irradiance(row, b),
            _ => DVec3::ZERO,
        };
        row + self.caustic_at(n)
    }

    /// The irradiance over extended row `row` (by source node) from per-node radiosity `b`,
    /// less the emission of shot emitters it reaches (the particles carry that).
    fn row_irradiance(&self, row: &crate::extended::ExtRow, b: &[DVec3]) -> DVec3 {
        row.sources.iter().map(|&(q, f)| f.as_dvec3() * b[q as usize]).sum::<DVec3>() - row.shot_emission.as_dvec3()
    }

    /// What every node gathers over its links from per-node radiosity `b`.
    fn gather_links(&self, b: &[DVec3]) -> Vec<DVec3> {
        let facing = tree::Facing::new(&self.tree, b);
        (0..self.tree.nodes.len())
            .into_par_iter()
            .map(|n| {
                let (s, e) = self.ranges[n];
                self.links[s as usize..e as usize].iter().map(|l| self.seen_radiosity(l, b, &facing) * l.factor as f64).sum()
            })
            .collect()
    }

    /// The radiosity link `l` carries: its source's children's, weighted by how its visible
    /// rays fell over them, where the source has children; else the source's own. A cluster's
    /// is what its faces turned towards the receiver give ([`tree::Facing`]).
    fn seen_radiosity(&self, l: &Link, b: &[DVec3], facing: &tree::Facing) -> DVec3 {
        self.binned_radiosity(l.source, &l.children, b, facing, self.tree.nodes[l.receiver as usize].centre)
    }

    /// Source `source`'s radiosity seen from `at`, weighted by the visible shares `children`
    /// (see [`Link::children`]): its own where they are all zero. A cluster's (and a
    /// cluster child's) is the radiosity of its faces turned towards `at` ([`tree::Facing`]),
    /// not its mean over every face: a sheet's two faces are one cluster, and the one lit by
    /// the sky outside must not light the room inside.
    fn binned_radiosity(&self, source: u32, children: &[u8; 8], b: &[DVec3], facing: &tree::Facing, at: DVec3) -> DVec3 {
        let q = &self.tree.nodes[source as usize];
        let seen = |n: u32| facing.towards(&self.tree, n, b, at);
        let (mut sum, mut w) = (DVec3::ZERO, 0.0);
        for (k1, &c1) in q.children().iter().enumerate() {
            let shares: [u8; 4] = std::array::from_fn(|k2| links::share(children, 4 * k1 + k2));
            let n1 = &self.tree.nodes[c1 as usize];
            if n1.child_count > 0 {
                for (k2, &c2) in n1.children().iter().enumerate() {
                    if shares[k2] > 0 {
                        sum += seen(c2) * shares[k2] as f64;
                        w += shares[k2] as f64;
                    }
                }
            } else {
                let share: f64 = shares.iter().map(|&v| v as f64).sum();
                if share > 0.0 {
                    sum += seen(c1) * share;
                    w += share;
                }
            }
        }
        if w > 0.0 {
            sum / w
        } else {
            seen(source)
        }
    }

    /// Emission per node: the leaves' own, pulled up the tree.
    fn emission(&self) -> Vec<DVec3> {
        let mut e: Vec<DVec3> = self.tree.nodes.iter().map(|n| if n.child_count == 0 { n.emission } else { DVec3::ZERO }).collect();
        if self.tree.root != NONE {
            self.pull(self.tree.root, &mut e);
        }
        e
    }

    /// Irradiance per node pushed down from radiosity per node `b` over the links alone (no
    /// extended row): from emission, the direct light.
    fn pushed(&self, b: &[DVec3]) -> Vec<DVec3> {
        let gathered = self.gather_links(b);
        let mut h = vec![DVec3::ZERO; self.tree.nodes.len()];
        if self.tree.root != NONE {
            self.push(self.tree.root, DVec3::ZERO, &gathered, &mut h);
        }
        h
    }

    /// Once refinement has stopped: the leaf gather, the radiosity it gives, and the direct
    /// share of the irradiance (straight from the emitters over the links, leaf gathered
    /// likewise), for [`Strategy::finish`].
    fn conclude(&mut self, inputs: &Inputs) {
        if self.h.is_empty() || self.tree.root == NONE {
            return;
        }
        let t = Instant::now();
        self.hidden_ranges = by_receiver(&mut self.hidden, self.tree.nodes.len(), |&(r, q)| (r, q));
        let probe = self.probe(inputs);
        let shares = self.leaf_shares(&probe);
        let h = self.leaf_gather(&shares, &self.b, &self.h);
        let mut b = vec![DVec3::ZERO; self.tree.nodes.len()];
        self.radiosity_up(self.tree.root, &h, &mut b);
        let e = self.emission();
        let mut direct = self.leaf_gather(&shares, &e, &self.pushed(&e));
        // The punctual lights' direct light is the final gather's too.
        for (d, p) in direct.iter_mut().zip(&self.punctual) {
            *d += p.unwrap_or(DVec3::ZERO);
        }
        self.concluded = Some([self.leaf_values(&h), self.leaf_values(&b), self.leaf_values(&direct)]);
        self.leaf_gather_time += t.elapsed().as_secs_f64();
    }

    /// The leaf gather's factors: for the links above each leaf whose share at the leaf may
    /// differ from their receiver's mean, what the leaf itself gets. A link's factor is its
    /// receiver's mean, and the push hands that mean to every leaf below it, which the
    /// oracle allows where the receiver is small; but where the factor varies, the errors of
    /// all the links above a leaf have one sign (a leaf along a room's edge sees the far
    /// parts of both walls it meets at grazing angles: in the furnace the leaves along the
    /// edges were 15% bright), and where a link is partly occluded its visible share is its
    /// receiver's mean too (the top of a shelf's side panel, above the books that hide the
    /// room from the rest of it, was half as bright as it is). So once refinement has
    /// stopped, each leaf below a link whose factor varies over its receiver
    /// ([`LEAF_GATHER_SPREAD`]) takes the link's unoccluded factor over its own rectangle,
    /// times the link's visible share, and each leaf below a partly occluded link casts rays
    /// of its own, as Lischinski, Tampieri & Greenberg (1993) gather over the links at the
    /// final resolution; a leaf skips a link that can change its irradiance by no more than
    /// [`LEAF_GATHER_SHARE`] of it. Pairs whose kept rays were all blocked carry nothing and are
    /// not links; they are kept aside (`hidden`) for this, since a leaf below the receiver may
    /// see the source over what hid it from the rest (the top of a book's side, above a
    /// shorter neighbour): each leaf below casts rays of its own where the source could give
    /// it more than [`HIDDEN_SHARE`]. What the corrections would emit again is second order
    /// and not fed back.
    fn leaf_shares(&self, probe: &links::Probe) -> Vec<Vec<LeafShare>> {
        let facing = tree::Facing::new(&self.tree, &self.b);
        let receivers: Vec<u32> = (0..self.tree.nodes.len() as u32)
            .filter(|&n| {
                let node = &self.tree.nodes[n as usize];
                let (s, e) = self.ranges[n as usize];
                let (hs, he) = self.hidden_ranges.get(n as usize).copied().unwrap_or((0, 0));
                !node.is_cluster() && node.child_count > 0 && (e > s || he > hs)
            })
            .collect();
        receivers.par_iter().map(|&a| self.leaf_shares_below(probe, a, &facing)).collect()
    }

    /// The leaf gather's factors for the leaves below surface node `a` from `a`'s links (see
    /// [`Hierarchy::leaf_shares`]); each link's source is set up once for all of them.
    fn leaf_shares_below(&self, probe: &links::Probe, a: u32, facing: &tree::Facing) -> Vec<LeafShare> {
        let mut below = Vec::new();
        let mut stack = vec![a];
        while let Some(n) = stack.pop() {
            let node = &self.tree.nodes[n as usize];
            if node.child_count == 0 {
                below.push(n);
            } else {
                stack.extend_from_slice(node.children());
            }
        }
        let mut out = Vec::new();
        let (s, e) = self.ranges[a as usize];
        for (k, l) in self.links[s as usize..e as usize].iter().enumerate() {
            let (open, spread) = (l.open as f64, l.spread as f64);
            let partial = l.visibility < 1.0;
            if !(open > 0.0) || (spread <= LEAF_GATHER_SPREAD * open && !partial) {
                continue;
            }
            let seen = luminance(self.seen_radiosity(l, &self.b, facing));
            // The most the leaf's share can differ from the link's: its factor's spread, or,
            // partly occluded, all of what the link carries and what its occluders hide.
            let bound = if partial { seen * (open + spread) } else { seen * spread * l.factor as f64 / open };
            let source = links::Source::new(&self.tree, &self.mesh, l.source);
            // The link's shaft, built for the first leaf that casts rays.
            let mut shaft = None;
            for &n in &below {
                if bound <= LEAF_GATHER_SHARE * luminance(self.h[n as usize]) {
                    continue;
                }
                let (here, _) = links::unoccluded(&self.tree, &self.mesh, n, &source);
                let (factor, bins) = if !partial {
                    (here * l.factor as f64 / open, l.children)
                } else if here > 0.0 {
                    // What the leaf itself sees of the source: rays of its own.
                    let shaft = shaft.get_or_insert_with(|| probe.shaft(&self.tree, &self.mesh, a, l.source, None));
                    probe.leaf_transfer(&self.tree, &self.mesh, n, l.source, here, shaft.as_deref())
                } else {
                    (0.0, [0; 8])
                };
                out.push(LeafShare { leaf: n, link: s + k as u32, source: l.source, factor, bins });
            }
        }
        // Hidden pairs: what a leaf sees of the source, where that can matter.
        let (s, e) = self.hidden_ranges.get(a as usize).copied().unwrap_or((0, 0));
        for &(_, q_id) in &self.hidden[s as usize..e as usize] {
            let source = links::Source::new(&self.tree, &self.mesh, q_id);
            let q = &self.tree.nodes[q_id as usize];
            let b = luminance(self.b[q_id as usize]);
            let mut shaft = None;
            for &n in &below {
                // A bound first (the source as a disc no nearer than the nodes' spheres allow),
                // then the factor, then rays.
                let p = &self.tree.nodes[n as usize];
                let gap = ((q.centre - p.centre).length() - p.radius - q.radius).max(0.0);
                let most = (q.area / (std::f64::consts::PI * gap * gap)).min(1.0);
                if b * most <= HIDDEN_SHARE * luminance(self.h[n as usize]) {
                    continue;
                }
                let (here, _) = links::unoccluded(&self.tree, &self.mesh, n, &source);
                if !(here > 0.0) || b * here <= HIDDEN_SHARE * luminance(self.h[n as usize]) {
                    continue;
                }
                let shaft = shaft.get_or_insert_with(|| probe.shaft(&self.tree, &self.mesh, a, q_id, None));
                let (factor, bins) = probe.leaf_transfer(&self.tree, &self.mesh, n, q_id, here, shaft.as_deref());
                if factor > 0.0 {
                    out.push(LeafShare { leaf: n, link: NONE, source: q_id, factor, bins });
                }
            }
        }
        out
    }

    /// Irradiance per node `h` (pushed down from radiosity per node `b`) with the leaf
    /// gather's `shares` in place of their links' means, summed in node order whatever the
    /// thread count.
    fn leaf_gather(&self, shares: &[Vec<LeafShare>], b: &[DVec3], h: &[DVec3]) -> Vec<DVec3> {
        let mut out = h.to_vec();
        let facing = tree::Facing::new(&self.tree, b);
        for s in shares.iter().flatten() {
            out[s.leaf as usize] += self.binned_radiosity(s.source, &s.bins, b, &facing, self.tree.nodes[s.leaf as usize].centre) * s.factor;
            if s.link != NONE {
                let l = &self.links[s.link as usize];
                out[s.leaf as usize] -= self.seen_radiosity(l, b, &facing) * l.factor as f64;
            }
        }
        for v in &mut out {
            *v = v.max(DVec3::ZERO);
        }
        out
    }

    /// Radiosity per leaf (in `leaves` order) from radiosity per node.
    fn leaf_values(&self, per_node: &[DVec3]) -> Vec<DVec3> {
        self.leaves.iter().map(|&e| self.tree.node_of_element.get(e as usize).copied().filter(|&n| n != NONE).map_or(DVec3::ZERO, |n| per_node[n as usize])).collect()
    }
}

impl Strategy for Hierarchy {
    /// Replays the saved splits (in their order they give every node and element the id it
    /// had) and takes the saved links of the round the checkpoint was made in, so the solve
    /// goes on exactly where it stopped.
    fn restore(&mut self, inputs: &Inputs, history: &History) -> Result<(), Error> {
        let bad = |m: String| Err(Error::BadFile(m));
        let mut splits = Vec::new();
        for &e in &history.splits {
            let Some(&n) = self.tree.node_of_element.get(e as usize).filter(|&&n| n != NONE) else {
                return bad(format!("the checkpoint splits element {e}, which this scene's hierarchy does not have"));
            };
            if self.tree.nodes[n as usize].child_count > 0 || !self.tree.splittable(&self.mesh, n) {
                return bad(format!("the checkpoint splits element {e}, which cannot be split here"));
            }
            self.tree.split(&mut self.mesh, inputs.scene, n, &mut splits);
        }
        let nodes = self.tree.nodes.len() as u32;
        if let Some(l) = history.links.iter().find(|l| l.receiver >= nodes || l.source >= nodes || self.tree.nodes[l.receiver as usize].is_cluster() || !(l.factor.is_finite() && l.factor >= 0.0)) {
            return bad(format!("the checkpoint holds a link ({} from {}) that does not fit this hierarchy", l.receiver, l.source));
        }
        if !(history.threshold_scale >= 1.0 && history.threshold_scale.is_finite()) {
            return bad("the checkpoint's link threshold is out of range".into());
        }
        let (hidden, links): (Vec<Link>, Vec<Link>) = history.links.iter().partition(|l| l.factor == 0.0);
        self.hidden = hidden.iter().map(|l| (l.receiver, l.source)).collect();
        self.links = links;
        self.history = History { splits: history.splits.clone(), round: history.round, links: Vec::new(), threshold_scale: history.threshold_scale };
        self.epsilon *= history.threshold_scale;
        self.coarsened = history.threshold_scale;
        self.restored = true;
        self.index_links();
        Ok(())
    }

    fn build_interactions(&mut self, inputs: &Inputs) -> Result<(), Error> {
        if self.restored {
            return Ok(());
        }
        let t = Instant::now();
        let mut attempt = 0;
        while self.tree.root != NONE {
            let mut refiner = self.refiner(inputs);
            // Under a budget, an attempt that reaches it is abandoned and the links start again
            // at twice the threshold: a hierarchy refined evenly to a coarser threshold, not one
            // refined finely in parts and left at the root's level elsewhere.
            refiner.abandon_at_budget = attempt < MAX_COARSENINGS;
            let mut links = Vec::new();
            let mut splits = Vec::new();
            inputs.progress.start("links", 1);
            let root = self.tree.root;
            refiner.refine(&mut self.tree, &mut self.mesh, root, root, &[], &mut splits, &mut links);
            self.links = links;
            // The splits in the order they were made (a saved solution replays them).
            self.history.splits.extend(splits);
            let mut none = Vec::new();
            if refiner.stopped.get() == 0 || !refiner.abandon_at_budget {
                self.refine_receivers(&refiner, inputs.scene, &mut none);
                self.match_twins(inputs.scene, &mut none);
            }
            inputs.progress.finish();
            if refiner.stopped.get() > 0 && refiner.abandon_at_budget {
                let (mesh, tree) = self.coarse.clone().expect("a budget keeps the coarsest mesh");
                let (epsilon, coarsened, link_time) = (self.epsilon * 2.0, self.coarsened * 2.0, self.link_time + t.elapsed().as_secs_f64());
                let link_cache = self.link_cache.take();
                *self = Hierarchy::from_parts(mesh, tree, inputs);
                self.link_cache = link_cache;
                (self.epsilon, self.coarsened, self.link_time) = (epsilon, coarsened, link_time);
                attempt += 1;
                continue;
            }
            self.tally(&refiner);
            break;
        }
        self.index_links();
        self.link_time += t.elapsed().as_secs_f64();
        Ok(())
    }

    fn gather(&mut self, inputs: &Inputs, start: Start, hook: StepHook) -> Result<Solution, Error> {
        self.tree.measure_split_exposure(&self.mesh, inputs.accel, &inputs.plan.panes, EXPOSURE_RAYS);
        self.find_twins();
        self.update_punctual(inputs);
        let before = self.extended_time;
        let known = std::mem::take(&mut self.b);
        self.update_extended(inputs, &known);
        self.b = known;
        self.extended_in_gather += self.extended_time - before;
        let nodes = self.tree.nodes.len();
        let mut b = vec![DVec3::ZERO; nodes];
        let mut h = vec![DVec3::ZERO; nodes];
        // Start: given leaf values pulled up, else emission.
        if let Some(start_b) = start.radiosity {
            for (&e, v) in self.leaves.iter().zip(start_b) {
                if let Some(&n) = self.tree.node_of_element.get(e as usize).filter(|&&n| n != NONE) {
                    b[n as usize] = *v;
                }
            }
            // Pull only: the start values up the tree (a push would recompute the leaves).
            if self.tree.root != NONE {
                self.pull(self.tree.root, &mut b);
            }
        } else {
            for (k, n) in self.tree.nodes.iter().enumerate() {
                b[k] = n.emission;
            }
        }
        let settings = &inputs.settings.solve;
        let area_total: f64 = self.leaves.iter().map(|&e| self.mesh.elements[e as usize].area).sum();
        // The leaves' reflectance plus transmittance: its mean by area and its largest channel
        // anywhere bound the rate the sweeps converge at (`crate::solve::Convergence`).
        let scattering = |e: u32| {
            let el = &self.mesh.elements[e as usize];
            el.reflectance.as_dvec3() + self.mesh.polygons[el.polygon as usize].transmittance.as_dvec3()
        };
        let mean_rho = {
            let s: f64 = self.leaves.iter().map(|&e| luminance(scattering(e)) * self.mesh.elements[e as usize].area).sum();
            if area_total > 0.0 { (s / area_total).min(0.999_999) } else { 0.0 }
        };
        let most = self.leaves.iter().map(|&e| scattering(e).max_element()).fold(0.0, f64::max);
        let mut iterations = start.iterations;
        let mut convergence = crate::solve::Convergence::new(mean_rho, most, start.convergence);
        let (mut converged, mut interrupted, mut error) = (false, false, f64::INFINITY);
        while self.tree.root != NONE && iterations < settings.max_iterations {
            // Gather over every node's links (in parallel) and extended rows; then push-pull.
            let gathered = self.gather_all(&b);
            let mut next = vec![DVec3::ZERO; nodes];
            self.push_pull(&gathered, &mut next, &mut h);
            iterations += 1;
            // Estimated remaining relative error: the sweep's change over the scattered power
            // (`crate::solve::Convergence`).
            let (mut change, mut scattered) = (0.0, 0.0);
            for &e in &self.leaves {
                if let Some(&n) = self.tree.node_of_element.get(e as usize).filter(|&&n| n != NONE) {
                    let a = self.mesh.elements[e as usize].area;
                    change += luminance((next[n as usize] - b[n as usize]).abs()) * a;
                    scattered += luminance((next[n as usize] - self.tree.nodes[n as usize].emission).abs()) * a;
                }
            }
            error = convergence.error(change, scattered);
            if error < settings.tolerance {
                b = next;
                converged = true;
                break;
            }
            // One slow mode left: the rest of its series added at once, every node by its own
            // last change (never below its emission), and the sweeps go on from there.
            if let Some(r) = convergence.steady_rate() {
                let g = r / (1.0 - r);
                for (k, v) in next.iter_mut().enumerate() {
                    *v = (*v + (*v - b[k]) * g).max(self.tree.nodes[k].emission);
                }
                convergence.restart();
            }
            b = next;
            if b.iter().any(|v| !v.is_finite()) {
                return Err(Error::NonFinite("hierarchical radiosity produced a non-finite value".into()));
            }
            let leaf_b = self.leaf_values(&b);
            if hook(&leaf_b, None, iterations, convergence.state()) {
                interrupted = true;
                break;
            }
        }
        if self.tree.root == NONE {
            converged = true;
            error = 0.0;
        }
        let radiosity = self.leaf_values(&b);
        self.b = b;
        self.h = h;
        Ok(Solution { radiosity, iterations, error_estimate: error, converged, interrupted })
    }

    fn refine(&mut self, inputs: &Inputs, _solution: &Solution) -> Result<Option<Vec<DVec3>>, Error> {
        if self.history.round >= inputs.settings.refine.max_rounds || self.tree.root == NONE {
            self.conclude(inputs);
            return Ok(None);
        }
        let t = Instant::now();
        let refiner = self.refiner(inputs);
        let mut b = std::mem::take(&mut self.b);
        // First, while the solve's values still match the tree.
        let gradient_splits = self.refine_gradients(inputs, &refiner, &mut b);
        let old = std::mem::take(&mut self.links);
        let (mut keep, mut redo) = (Vec::with_capacity(old.len()), Vec::new());
        for l in old {
            if refiner.needs_refinement(&self.tree, &self.mesh, &l, &b) {
                redo.push(l);
            } else {
                keep.push(l);
            }
        }
        // Refined only within the memory budget: links past it stay as they are.
        refiner.links_elsewhere.set(keep.len() + redo.len());
        if !redo.is_empty() && refiner.over_budget(&self.tree, &self.mesh, 0) {
            for l in &redo {
                refiner.stop(refiner.carried(&self.tree, l, &b));
            }
            keep.append(&mut redo);
        }
        let refined = !redo.is_empty();
        // Radiosity of nodes created now: their parent's.
        if refined {
            self.refined_links += redo.len();
            let mut splits = Vec::new();
            let count = redo.len();
            for (k, l) in redo.iter().enumerate() {
                refiner.links_elsewhere.set(keep.len() + count - k);
                if refiner.over_budget(&self.tree, &self.mesh, 0) {
                    refiner.stop(refiner.carried(&self.tree, l, &b));
                    keep.push(*l);
                    continue;
                }
                // Split one level: re-refine the pair from its current nodes with the known values.
                let mut out = Vec::new();
                let (p, q) = (l.receiver, l.source);
                let pairs: Vec<(u32, u32)> = match links::choose_split(&self.tree, &self.mesh, p, q, false) {
                    links::Split::Source => links::split_source(&mut self.tree, &mut self.mesh, inputs.scene, q, &mut splits).into_iter().map(|c| (p, c)).collect(),
                    links::Split::Receiver => self.tree.split(&mut self.mesh, inputs.scene, p, &mut splits).iter().map(|&c| (c, q)).collect(),
                    links::Split::Neither => vec![(p, q)],
                };
                self.tree.inherit(&mut b);
                for (p, q) in pairs {
                    refiner.refine(&mut self.tree, &mut self.mesh, p, q, &b, &mut splits, &mut out);
                    self.tree.inherit(&mut b);
                }
                keep.extend(out);
            }
            self.history.splits.extend(splits);
        }
        self.links = keep;
        if refined {
            self.refine_receivers(&refiner, inputs.scene, &mut b);
        }
        // Even where the links are fine, the extended rows may ask for finer receivers.
        let before = self.extended_time;
        let extended_splits = self.refine_extended(inputs, &mut b);
        let extended = self.extended_time - before;
        self.tally(&refiner);
        if !refined && extended_splits == 0 && gradient_splits == 0 {
            // The links past the budget were put back out of order: the gathers that finish
            // the solve (direct light, the leaf gather) read them by receiver.
            self.index_links();
            self.b = b;
            self.link_time += t.elapsed().as_secs_f64() - extended;
            self.conclude(inputs);
            return Ok(None);
        }
        self.match_twins(inputs.scene, &mut b);
        self.history.round += 1;
        self.index_links();
        self.link_time += t.elapsed().as_secs_f64() - extended;
        Ok(Some(self.leaf_values(&b)))
    }

    fn label(&self) -> &'static str {
        "hierarchy"
    }

    fn leaves(&self) -> &[u32] {
        &self.leaves
    }

    fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    fn history(&self) -> History {
        // The hidden pairs go with the links, factor zero, so a resumed solve has them too.
        let hidden = self.hidden.iter().map(|&(receiver, source)| Link { receiver, source, factor: 0.0, open: 0.0, visibility: 0.0, spread: 0.0, children: [0; 8] });
        History { links: self.links.iter().copied().chain(hidden).collect(), threshold_scale: self.coarsened, ..self.history.clone() }
    }

    fn finish(mut self, _radiosity: &[DVec3], stats: &mut Stats) -> Finished {
        // Nothing concluded only where nothing was solved (no tree).
        let (irradiance, radiosity, direct) = match self.concluded.take() {
            Some([irradiance, radiosity, direct]) => (irradiance, Some(radiosity), direct),
            None => (vec![DVec3::ZERO; self.leaves.len()], None, vec![DVec3::ZERO; self.leaves.len()]),
        };
        stats.time_leaf_gather_s = self.leaf_gather_time;
        stats.refinement_rounds = self.history.round;
        stats.refined_elements = self.history.splits.len();
        stats.elements = self.leaves.len();
        stats.links = self.links.len();
        stats.link_bytes = std::mem::size_of::<Link>();
        stats.nodes = self.tree.nodes.len();
        stats.clusters = self.tree.nodes.iter().filter(|n| n.is_cluster()).count();
        stats.refined_links = self.refined_links;
        stats.budget_stopped_links = self.stopped;
        stats.threshold_raised = self.coarsened;
        stats.budget_stopped_power = if self.power > 0.0 { self.stopped_power / self.power } else { 0.0 };
        // With the leaves' extended rows (their sources' heap vectors and the rows themselves).
        let rows: u64 = self.extended.iter().flatten().map(|r| (r.sources.capacity() * std::mem::size_of::<(u32, glam::Vec3)>()) as u64).sum::<u64>() + (self.extended.len() * std::mem::size_of::<Option<crate::extended::ExtRow>>()) as u64;
        stats.footprint_bytes = footprint(link_equivalents(self.links.len(), self.hidden.len()), self.tree.nodes.len(), self.mesh.elements.len()) + rows;
        stats.hidden_links = self.hidden.len();
        stats.gathered_receivers = [self.gathered, self.mirrored.len()];
        stats.threshold_power = [self.power, self.power / self.extended_scale.max(f64::MIN_POSITIVE)];
        stats.local_scope = self.mesh.scope.is_local();
        {
            use std::sync::atomic::Ordering::Relaxed;
            let s = &self.shafts;
            stats.shafts = [s.built.load(Relaxed), s.listed.load(Relaxed), s.candidates.load(Relaxed), s.empty.load(Relaxed)];
        }
        stats.time_form_factors_s = self.link_time;
        stats.time_extended_s = self.extended_time;
        stats.time_solve_s = (stats.time_solve_s - self.extended_in_gather).max(0.0);
        {
            use std::sync::atomic::Ordering::Relaxed;
            stats.virtual_pairs = self.extended_counters.virtual_pairs.load(Relaxed);
            stats.virtual_clusters = self.extended_counters.virtual_clusters.load(Relaxed);
            stats.image_rays = self.extended_counters.image_rays.load(Relaxed);
            stats.ray_cast_paths = self.extended_counters.ray_cast_paths.load(Relaxed);
        }
        stats.strategy = "hierarchy".into();
        Finished { mesh: self.mesh, leaves: self.leaves, history: self.history, irradiance, direct, radiosity }
    }
}
