//! Links, their transfer and their refinement (Hanrahan, Salzman & Aupperle 1991): a link
//! carries light from a source node (a cluster or an element) to a receiving element, as the
//! form factor F (the receiver's mean irradiance per unit radiosity of the source) with the
//! visibility folded in. A link is refined while the power it may carry wrongly, rho_p B_q A_p
//! times how much F varies over the receiver (BF refinement that looks at the transfer's
//! variation, not only its size), is above the threshold, or while it is partly occluded and
//! above a sixteenth of it ([`PARTIAL_SHARE`]), or while its source is a cluster whose bounding
//! sphere holds the receiver: shadow edges are resolved, smooth and dim transfers stay coarse.
//! A receiver whose links together err too much is split too (`Hierarchy::refine_receivers`).
//!
//! Transfers respect orientation, so coarse links cannot carry light to a face from behind it:
//! an element's form factor to an element is Lambert's contour integral at a few points of the
//! receiver, each clipped to the receiver's hemisphere and zero where the receiver is behind
//! the source; to a cluster it is the sum over the cluster's representative polygons of each
//! one's disc form factor per unit area with both cosines clamped, times the area it stands for
//! (representatives are drawn by area, [`super::tree`]). Visibility
//! is a few rays from the receiver's points to points of the source, never through the
//! receiver's or the source's own polygon, each passing T'(theta) of the panes it crosses
//! (window links). They are traced through the whole BVH, or with `--link-shafts on` tested
//! against the pair's shaft (Haines & Wallace 1991, [`LinkShaft`]), whose candidates are
//! handed down to the pairs a link is refined into: the same visibility bit for bit, but
//! slower on every scene measured, since a pair casts only a few rays and most shafts in a
//! furnished room hold too many triangles to list (91% on the office). A link
//! keeps the share seen by a second, independent draw of them, since the first decided whether
//! to refine it. Those rays also record which of the source's grandchildren they reached, and
//! the gather weighs the source's radiosity by them ([`Link::children`]).

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use glam::DVec3;
use radray_accel::Accel;
use radray_optics::Rng;
use rayon::prelude::*;
use radray_scene::Scene;

use super::tree::{Tree, NONE};
use crate::formfactor::point_polygon_form_factor;
use crate::luminance;
use crate::mesh::Mesh;
use crate::persist::{Transfer, TransferKey};
use crate::quadrature::element_seed;
use crate::visibility::{pass_among, LinkShaft, Panes};

/// One link: light from `source` received at `receiver` (a surface node) as `factor` times the
/// source's radiosity (panes crossed included, by their T'(theta)); `open` is the factor
/// unoccluded (the leaf gather retakes it at each leaf below the receiver,
/// `Hierarchy::leaf_gather`), `visibility` the share of its rays no opaque surface blocked and
/// `spread` how much the unoccluded factor varies over the receiver (both kept for later
/// refinement rounds), and `children` where the visible part of the source lies. 32 bytes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link {
    pub receiver: u32,
    pub source: u32,
    pub factor: f32,
    pub open: f32,
    pub visibility: f32,
    pub spread: f32,
    /// Where the visible part of the source lies: the kernel-weighted rays that got through,
    /// binned by the source's grandchild they reached (child x 4 + grandchild: a surface's
    /// quadrants of quadrants, a cluster's two children's children), 4 bits a bin scaled so the
    /// largest is 15; all zero where no ray got through. The gather weighs the grandchildren's
    /// radiosity by them, since the part of a source a receiver sees is not its mean: the
    /// floor under a desk is hidden from the wall and from the lights alike.
    pub children: [u8; 8],
}

impl Link {
    /// The visible share (0 to 15) that fell in bin `k` of the source (see `children`).
    pub fn share(&self, k: usize) -> u8 {
        share(&self.children, k)
    }
}

/// The visible share (0 to 15) that fell in bin `k` of `children` (see [`Link::children`]).
pub fn share(children: &[u8; 8], k: usize) -> u8 {
    (children[k / 2] >> (4 * (k % 2))) & 15
}

/// The draw of rays the leaf gather takes (0 decides refinement, 1 is what a link keeps).
const LEAF_GATHER_DRAW: u64 = 2;

/// Fixed inputs of refinement.
pub(crate) struct Refiner<'a> {
    pub scene: &'a Scene,
    /// What deciding a pair reads (the threshold among it).
    pub probe: Probe<'a>,
    /// The memory budget (bytes), with the links kept outside the refinement under way.
    pub budget: Option<u64>,
    pub links_elsewhere: std::cell::Cell<usize>,
    /// Links the budget left coarser than the threshold asked, and the power they carry
    /// together (reflected by their receivers; W, luminance).
    pub stopped: std::cell::Cell<usize>,
    pub stopped_power: std::cell::Cell<f64>,
    /// Give up refining at the first link the budget stops (the caller starts again coarser).
    pub abandon_at_budget: bool,
    /// Told how far refinement has got, a chunk of pairs at a time.
    pub progress: &'a dyn crate::Progress,
    /// Pairs decided so far, and the pairs each decision has made lately (a moving mean), for
    /// the share done told to `progress`.
    pub decided: std::cell::Cell<u64>,
    pub branching: std::cell::Cell<f64>,
    /// Pairs (receiver, source) whose kept rays were all blocked: they carry nothing, but a
    /// leaf below the receiver may see the source (`Hierarchy::leaf_shares`).
    pub hidden: std::cell::RefCell<Vec<(u32, u32)>>,
    /// Hidden pairs kept before this refinement (they count against the budget too).
    pub hidden_elsewhere: usize,
    /// Receivers that gathered the whole scene by rays, with what their rays found through
    /// the planar reflectors (by source node, RGB factor): their leaves' extended rows take
    /// this instead of the mirror images' chains ([`Probe::gather`]).
    pub mirrored: std::cell::RefCell<Vec<(u32, Vec<(u32, glam::Vec3)>)>>,
    /// Receivers that gathered by rays ([`Probe::gather`]).
    pub gathered: std::cell::Cell<usize>,
}


/// The transfers of an earlier solve of the same geometry, by node pair (see
/// [`crate::persist::FormFactorCache`]), and those this solve uses, to be saved.
#[derive(Default)]
pub(crate) struct LinkCache {
    pub earlier: HashMap<TransferKey, Transfer>,
    pub used: Mutex<HashMap<TransferKey, Transfer>>,
    pub hits: AtomicUsize,
    pub misses: AtomicUsize,
}

/// Node `n` by geometry: its polygon and lattice rectangle, or a cluster's index (clusters are
/// built from the geometry before any element is split).
fn node_key(tree: &Tree, mesh: &Mesh, n: u32) -> [u32; 5] {
    let node = &tree.nodes[n as usize];
    if node.is_cluster() {
        return [u32::MAX, n, 0, 0, 0];
    }
    let el = &mesh.elements[node.element as usize];
    [el.polygon, el.rect[0], el.rect[1], el.rect[2], el.rect[3]]
}

impl Refiner<'_> {
    /// Refines the interaction of receiver `p` with source `q` (either may be a cluster) into
    /// links, appended to `out`; splits nodes (and the mesh's elements, recorded in `splits`)
    /// as needed. `b` is the radiosity per node known so far (empty before the first solve).
    ///
    /// Breadth first, so that where the memory budget stops refinement every part of the scene
    /// has been refined about as far; a whole level (a wave) of pairs is decided in parallel
    /// against the tree as it stands ([`Probe::decide`] reads nothing a split changes), then
    /// applied in order, so the links and splits are those of one pair at a time, at any
    /// thread count.
    #[allow(clippy::too_many_arguments)] // the tree and mesh it grows, and the two outputs
    pub fn refine(&self, tree: &mut Tree, mesh: &mut Mesh, p: u32, q: u32, b: &[DVec3], splits: &mut Vec<u32>, out: &mut Vec<Link>) {
        let probe = &self.probe;
        // The pairs of a wave, and with `--link-shafts on` their shafts beside them (kept
        // apart so a wave of millions of pairs costs 8 bytes a pair without them).
        let mut wave = vec![(p, q)];
        let mut wave_shafts: Vec<Shaft> = if probe.use_shafts { vec![None] } else { Vec::new() };
        while !wave.is_empty() {
            let mut next = Vec::new();
            let mut next_shafts: Vec<Shaft> = Vec::new();
            let handed = |i: usize| wave_shafts.get(i).cloned().flatten();
            // Decided a chunk at a time, so the decisions held stay small whatever the wave.
            for start in (0..wave.len()).step_by(WAVE_CHUNK) {
                let chunk = &wave[start..wave.len().min(start + WAVE_CHUNK)];
                let made_before = next.len();
                let steps: Vec<Step> = {
                    let (tree, mesh) = (&*tree, &*mesh);
                    let within: Vec<Shaft> = (start..start + chunk.len()).map(handed).collect();
                    chunk.par_iter().zip(&within).map(|(&(p, q), shaft)| probe.decide(tree, mesh, p, q, b, shaft.as_deref())).collect()
                };
                for (k, (&(p, q), step)) in chunk.iter().zip(steps).enumerate() {
                    let i = start + k;
                    let Step::Link { transfer, mut refine, contains, split, bound, kept, shaft } = step else {
                        match step {
                            Step::ReceiverCluster => hand_down(&mut next, &mut next_shafts, probe.use_shafts, tree.nodes[p as usize].children().iter().map(|&c| (c, q)), &handed(i)),
                            Step::Gather(links, mirrored) => {
                                out.extend(links);
                                self.gathered.set(self.gathered.get() + 1);
                                if let Some(row) = mirrored {
                                    self.mirrored.borrow_mut().push((p, row));
                                }
                            }
                            _ => {}
                        }
                        continue;
                    };
                    // The pairs still to be decided count against the budget as links.
                    if refine && !contains && self.over_budget(tree, mesh, out.len() + wave.len() - i - 1 + next.len()) {
                        self.stop(bound);
                        if self.abandon_at_budget {
                            return;
                        }
                        refine = false;
                    }
                    if refine {
                        match split {
                            Split::Source => {
                                hand_down(&mut next, &mut next_shafts, probe.use_shafts, split_source(tree, mesh, self.scene, q, splits).into_iter().map(|c| (p, c)), &shaft);
                                continue;
                            }
                            Split::Receiver => {
                                hand_down(&mut next, &mut next_shafts, probe.use_shafts, tree.split(mesh, self.scene, p, splits).into_iter().map(|c| (c, q)), &shaft);
                                continue;
                            }
                            Split::Neither => {}
                        }
                    }
                    let Some(t) = transfer else { continue };
                    if t.open <= 0.0 {
                        continue;
                    }
                    let kept = kept.unwrap_or_else(|| probe.transfer(tree, mesh, p, q, Some(1), Some(&t), shaft.as_deref()));
                    if kept.seen > 0.0 {
                        out.push(Link { receiver: p, source: q, factor: kept.seen as f32, open: t.open as f32, visibility: kept.clear as f32, spread: t.spread as f32, children: kept.children });
                    } else if tree.nodes[p as usize].child_count > 0 || tree.splittable(mesh, p) {
                        self.hidden.borrow_mut().push((p, q));
                    }
                }
                let pending = wave.len() - start - chunk.len() + next.len();
                self.decided.set(self.decided.get() + chunk.len() as u64);
                let made = (next.len() - made_before) as f64 / chunk.len() as f64;
                self.branching.set(0.8 * self.branching.get() + 0.2 * made);
                self.progress.status_share(&format!("{} links, {} nodes, {pending} pairs to decide", self.links_elsewhere.get() + out.len(), tree.nodes.len()), self.share_decided(pending));
            }
            wave = next;
            wave_shafts = next_shafts;
        }
    }

    /// A guess of the share of this refinement's decisions made, with `pending` pairs waiting:
    /// a branching process whose pairs each make `branching` pairs leaves `pending / (1 -
    /// branching)` decisions to make. NaN (no guess) while the pairs still multiply.
    fn share_decided(&self, pending: usize) -> f64 {
        let c = self.branching.get();
        if c >= 0.95 {
            return f64::NAN;
        }
        let decided = self.decided.get() as f64;
        decided / (decided + pending as f64 / (1.0 - c))
    }

    /// Whether the hierarchy with `pending` links more than those kept elsewhere would pass
    /// the memory budget with one split more (four nodes, elements and links).
    pub fn over_budget(&self, tree: &Tree, mesh: &Mesh, pending: usize) -> bool {
        let links = super::link_equivalents(self.links_elsewhere.get() + pending + 4, self.hidden_elsewhere + self.hidden.borrow().len());
        self.budget.is_some_and(|b| super::footprint(links, tree.nodes.len() + 4, mesh.elements.len() + 4) > b)
    }

    /// Records a link left coarse by the budget, which carries `power`.
    pub fn stop(&self, power: f64) {
        self.stopped.set(self.stopped.get() + 1);
        self.stopped_power.set(self.stopped_power.get() + power);
    }

    /// The power link `l` carries (reflected by its receiver), given the sources' radiosity
    /// `b` (empty: emission and the ambient estimate).
    pub fn carried(&self, tree: &Tree, l: &Link, b: &[DVec3]) -> f64 {
        let pn = &tree.nodes[l.receiver as usize];
        luminance(pn.scattering()) * self.source_radiosity(tree, l, b) * l.factor as f64 * pn.area
    }

    /// The power link `l` may carry wrongly, given the sources' radiosity `b` (empty: emission
    /// and the ambient estimate).
    pub fn link_error(&self, tree: &Tree, l: &Link, b: &[DVec3]) -> f64 {
        let (pn, qn) = (&tree.nodes[l.receiver as usize], &tree.nodes[l.source as usize]);
        let open = l.factor as f64 / (l.visibility as f64).max(1e-6);
        link_error(pn, qn, self.source_radiosity(tree, l, b), open, l.spread as f64)
    }

    /// The radiosity (luminance) link `l`'s source is taken to have: its own in `b` (empty:
    /// the ambient estimate), at least its emission.
    fn source_radiosity(&self, tree: &Tree, l: &Link, b: &[DVec3]) -> f64 {
        b.get(l.source as usize).map_or(self.probe.ambient, |v| luminance(*v)).max(luminance(tree.nodes[l.source as usize].emission))
    }

    /// Whether link `l` should be refined now that the sources' radiosity `b` is known.
    pub fn needs_refinement(&self, tree: &Tree, mesh: &Mesh, l: &Link, b: &[DVec3]) -> bool {
        let (pn, qn) = (&tree.nodes[l.receiver as usize], &tree.nodes[l.source as usize]);
        let source_b = luminance(b[l.source as usize]).max(luminance(qn.emission));
        let open = l.factor as f64 / (l.visibility as f64).max(1e-6);
        let error = link_error(pn, qn, source_b, open, l.spread as f64);
        let partial = l.visibility < 1.0;
        let epsilon = self.probe.epsilon_at(tree, l.receiver);
        (error > epsilon || (partial && error > PARTIAL_SHARE * epsilon)) && (tree.splittable(mesh, l.receiver) || tree.splittable(mesh, l.source))
    }

}

/// Appends the pairs a pair is refined into to the next wave, and with shafts on the shaft
/// they are handed to the shafts beside it.
fn hand_down(next: &mut Vec<(u32, u32)>, next_shafts: &mut Vec<Shaft>, use_shafts: bool, pairs: impl IntoIterator<Item = (u32, u32)>, shaft: &Shaft) {
    let before = next.len();
    next.extend(pairs);
    if use_shafts {
        next_shafts.resize(next.len(), None);
        next_shafts[before..].fill(shaft.clone());
    }
}

/// Pairs of a wave decided together (see [`Refiner::refine`]).
const WAVE_CHUNK: usize = 4096;

/// A pair's shaft: the complete list of triangles that may block its rays, shared with the
/// pairs it is refined into; `None` where it was too long to list ([`SHAFT_LIST_MAX`]).
///
/// [`SHAFT_LIST_MAX`]: crate::visibility::SHAFT_LIST_MAX
type Shaft = Option<Arc<[u32]>>;

/// How the shafts of links fared: built, listed (and their candidates together), and empty
/// (the pair casts no ray).
#[derive(Default, Debug)]
pub(crate) struct ShaftStats {
    pub built: AtomicUsize,
    pub listed: AtomicUsize,
    pub candidates: AtomicUsize,
    pub empty: AtomicUsize,
}

/// What refinement reads to decide a pair: shared by the threads deciding a wave.
#[derive(Clone)]
pub(crate) struct Probe<'a> {
    pub accel: &'a Accel,
    /// Power a link may carry wrongly (W, luminance).
    pub epsilon: f64,
    /// Radiosity assumed for sources not yet solved: the room's ambient estimate.
    pub ambient: f64,
    /// Visibility rays per link (a square).
    pub rays: u32,
    /// The thin panes rays pass through, with T'(theta) (window links).
    pub panes: &'a Panes,
    /// The planar reflectors the mirror images carry, which a small receiver's gathering
    /// rays follow where it gathers the whole scene ([`Probe::gather`]).
    pub plan: &'a crate::extended::Plan,
    /// Transfers of an earlier solve to reuse, and this one's to keep (`--form-factor-cache`).
    pub cache: Option<Arc<LinkCache>>,
    /// Whether rays are tested against shafts (`--link-shafts`), and counts of those built.
    pub use_shafts: bool,
    pub shafts: Arc<ShaftStats>,
}

/// What refinement decided for one pair, against the tree as it stood.
#[allow(clippy::large_enum_variant)] // held a chunk at a time; boxing would allocate per pair
enum Step {
    /// Nothing to link.
    Skip,
    /// A cluster receiving: its children receive instead.
    ReceiverCluster,
    /// A small receiver among the source's polygons: links gathered by rays, and where it
    /// gathered the whole scene what its rays found through the planar reflectors
    /// ([`Probe::gather`]).
    Gather(Vec<Link>, Option<Vec<(u32, glam::Vec3)>>),
    /// Refined by `split` if `refine` (unless the memory budget stops it, when the link carries
    /// at most `bound`), else linked by `kept`'s rays (drawn already where the pair was not
    /// to be refined).
    Link { transfer: Option<Transfer>, refine: bool, contains: bool, split: Split, bound: f64, kept: Option<Transfer>, shaft: Shaft },
}

impl Probe<'_> {
    /// The power a link to receiver `p` may carry wrongly: the threshold, times the scope's
    /// tolerance where `p` is far from a local scope's detail (1 elsewhere).
    pub fn epsilon_at(&self, tree: &Tree, p: u32) -> f64 {
        let n = &tree.nodes[p as usize];
        self.epsilon * tree.scope.tolerance(n.centre, n.radius)
    }

    /// Decides pair `p` <- `q`, reading the tree and mesh only; `within` is the shaft of the
    /// pair it was refined from, if listed.
    #[allow(clippy::too_many_arguments)]
    fn decide(&self, tree: &Tree, mesh: &Mesh, p: u32, q: u32, b: &[DVec3], within: Option<&[u32]>) -> Step {
        let (pn, qn) = (&tree.nodes[p as usize], &tree.nodes[q as usize]);
        // Receivers are elements: a cluster receiving is split into its children.
        if pn.is_cluster() {
            return Step::ReceiverCluster;
        }
        if p == q || (!qn.is_cluster() && mesh.elements[qn.element as usize].polygon == mesh.elements[pn.element as usize].polygon) {
            return Step::Skip;
        }
        // Coplanar surfaces (a screen's two faces, tiles of one floor) exchange nothing.
        if !qn.is_cluster() && pn.normal.dot(qn.normal).abs() > 1.0 - 1e-9 && qn.normal.dot(pn.centre - qn.centre).abs() <= 1e-9 * mesh.diagonal {
            return Step::Skip;
        }
        // Wholly behind the receiver, or the receiver wholly behind a surface source.
        if pn.normal.dot(qn.centre - pn.centre) < -qn.radius - 1e-12 * mesh.diagonal {
            return Step::Skip;
        }
        if !qn.is_cluster() && qn.normal.dot(pn.centre - qn.centre) < -pn.radius - 1e-12 * mesh.diagonal {
            return Step::Skip;
        }
        let contains = qn.is_cluster() && is_ancestor(tree, q, p);
        let epsilon = self.epsilon_at(tree, p);
        let source_b = b.get(q as usize).map_or(0.0, |v| luminance(*v)).max(luminance(qn.emission)).max(self.ambient);
        let inside = qn.is_cluster() && (qn.centre - pn.centre).length() - pn.radius < qn.radius;
        // A receiver that could carry no more than the threshold wrongly whatever it saw of
        // the cluster gathers it by rays instead ([`Probe::gather`]), decided before any
        // factor or shaft is computed for the pair: opening the cluster around each of them
        // cost tens of links a receiver, and a sofa of ten thousand triangles in a living
        // room of 143,000 did not finish in an hour (12 M links).
        if (contains || inside) && luminance(pn.scattering()).max(1e-3) * source_b * pn.area <= epsilon {
            return self.gather(tree, mesh, p, q);
        }
        // The unoccluded factor first: rays are drawn only where they decide something.
        let t = if contains { None } else { Some(self.transfer(tree, mesh, p, q, None, None, None)) };
        let open = t.as_ref().map_or(f64::INFINITY, |t| t.open);
        if open <= 0.0 && !qn.is_cluster() {
            return Step::Skip;
        }
        // Its shaft, for its rays and its children's shafts (a cluster holding the receiver has
        // every triangle it holds in its shaft). Without a list handed down, only a near pair
        // asks the BVH for one: a far pair's shaft is long, and in a furnished room full (on
        // the office, asking for every pair took the links from 60 s to 73 s).
        let shaft: Shaft = if contains || (within.is_none() && !near_pair(pn, qn)) { None } else { self.shaft(tree, mesh, p, q, within).map(Arc::from) };
        // A cluster's factor is estimated from a few representatives, which can miss the
        // part of a large polygon in front of the receiver: its error is bounded by the
        // cluster's bounding sphere instead, so a cluster is linked only where it is small
        // as seen from the receiver.
        let spread = t.as_ref().map_or(f64::INFINITY, |t| t.spread);
        let error = link_error(pn, qn, source_b, open, spread);
        // Partly occluded, or seemingly wholly: a few rays that all hit an occluder do not
        // prove the source hidden, and dropping such links would darken what is seen
        // through gaps, so both are refined while they matter.
        // Above the threshold the link is refined and below its partial share it is kept,
        // whatever is occluded: the first draw of rays is needed only in between.
        let partial = match &t {
            Some(t) if error > PARTIAL_SHARE * epsilon && error <= epsilon => self.transfer(tree, mesh, p, q, Some(0), Some(t), shaft.as_deref()).clear < 1.0 - 1e-9,
            _ => false,
        };
        // A cluster is no source for a receiver within its bounding sphere, however little
        // the link carries: a few representatives' disc factors cannot stand for polygons
        // on every side of the receiver and at every distance from it. Small receivers
        // (books, a chair's parts) carry little each and stayed linked to whole rooms,
        // their light 30 to 50% low.
        let refine = contains || inside || error > epsilon || (partial && error > PARTIAL_SHARE * epsilon);
        let split = if refine { choose_split(tree, mesh, p, q, contains) } else { Split::Neither };
        // (An upper bound: the factor unoccluded.)
        let bound = t.as_ref().map_or(0.0, |t| luminance(pn.scattering()) * source_b * t.open * pn.area);
        // What the link keeps is measured by rays of their own, not the ones that decided
        // it was fine enough: those were read to stop refining where they saw no occluder,
        // and refining further where they saw one, so the links they leave err high where
        // they stopped and would not average out (+1.7% on the furnished furnace).
        let kept = match &t {
            Some(t) if t.open > 0.0 && matches!(split, Split::Neither) => Some(self.transfer(tree, mesh, p, q, Some(1), Some(t), shaft.as_deref())),
            _ => None,
        };
        Step::Link { transfer: t, refine, contains, split, bound, kept, shaft }
    }

    /// The links of small surface node `p` to what it sees of cluster `q` that holds it or
    /// whose bounding sphere it overlaps, gathered by rays: [`GATHER_RAYS`]^2 cosine-distributed
    /// rays from stratified points of `p` (a pane passes its T'(theta)); each that first hits
    /// a diffuse face below `q` adds its share to a link to the largest node above that face's
    /// leaf that is small as seen from `p` ([`GATHER_SEEN`]) and does not hold `p`. The factor
    /// is Monte Carlo's, unbiased with the occlusion in it, and each source's radiosity is
    /// that of a node small in `p`'s view, so neither depends on a cluster's few
    /// representatives, which cannot stand for the polygons around a receiver among them
    /// (books on a shelf, linked to the room, were 30 to 50% dark). Links to the same node
    /// are merged; rays that hit nothing below `q` carry nothing (what `p` sees elsewhere
    /// is other links').
    fn gather(&self, tree: &Tree, mesh: &Mesh, p: u32, q: u32) -> Step {
        let pn = &tree.nodes[p as usize];
        let pe = &mesh.elements[pn.element as usize];
        let ppoly = &mesh.polygons[pe.polygon as usize];
        let [u0, v0, u1, v1] = mesh.uv_rect(pe.polygon, pe.rect);
        let n = GATHER_RAYS;
        let mut rng = Rng::new(element_seed(mesh, pn.element), q as u64 | 1 << 62, 0x6A7E_12E5);
        let eps = mesh.diagonal * 1e-6;
        let own = ppoly.triangles;
        // Only a receiver gathering the whole scene follows the reflectors: the mirror images
        // are then not needed at its leaves, which would otherwise count those paths again.
        let whole = q == tree.root && !self.plan.chains.is_empty();
        let reflections = if whole { self.plan.settings.mirror_depth as usize } else { 0 };
        // The nodes holding `p`: a link's source is never one of them.
        let mut holding = Vec::new();
        let mut up = pn.parent;
        while up != NONE {
            holding.push(up);
            up = tree.nodes[up as usize].parent;
        }
        let share = 1.0 / (n * n) as f64;
        let mut hits: Vec<(u32, f64)> = Vec::new();
        let mut mirrored: Vec<(u32, glam::Vec3)> = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let x = ppoly.point(u0 + (i as f64 + rng.next_f64()) / n as f64 * (u1 - u0), v0 + (j as f64 + rng.next_f64()) / n as f64 * (v1 - v0));
                // The directions' strata too ((i, j) -> (i + j mod n, i) is one to one).
                let d = radray_optics::sampling::cosine_hemisphere(pn.normal, (((i + j) % n) as f64 + rng.next_f64()) / n as f64, (i as f64 + rng.next_f64()) / n as f64);
                let Some(Gathered { leaf, pass, from, before, reflected }) = self.follow(tree, mesh, x + pn.normal * eps, d, |t| own.contains(&t), reflections, &mut rng) else { continue };
                if !is_ancestor(tree, q, leaf) {
                    continue;
                }
                // The largest node above the leaf small as seen from where the ray last left
                // (the receiver, or its image in the last reflector).
                let small = |m: u32| {
                    let node = &tree.nodes[m as usize];
                    node.radius <= GATHER_SEEN * (before + (node.centre - from).length() - pn.radius)
                };
                let mut m = leaf;
                while m != q {
                    let parent = tree.nodes[m as usize].parent;
                    if parent == NONE || holding.contains(&parent) || !small(parent) {
                        break;
                    }
                    m = parent;
                }
                match reflected {
                    None => hits.push((m, share * pass as f64)),
                    Some(colour) => mirrored.push((m, colour * pass * share as f32)),
                }
            }
        }
        hits.sort_by_key(|&(m, _)| m);
        let mut links: Vec<Link> = Vec::new();
        for (m, f) in hits {
            match links.last_mut() {
                Some(l) if l.source == m => l.factor += f as f32,
                _ => links.push(Link { receiver: p, source: m, factor: f as f32, open: 0.0, visibility: 1.0, spread: 0.0, children: [0; 8] }),
            }
        }
        for l in &mut links {
            l.open = l.factor;
        }
        merge_by_source(&mut mirrored);
        Step::Gather(links, whole.then_some(mirrored))
    }

    /// Follows a gathering ray from `origin` along unit `dir` (triangles `skip` accepts never
    /// count on its first leg) to the leaf node of the diffuse face it reaches: through panes
    /// (their T'(theta)), and, up to `reflections` times, off the mirror images' planar
    /// reflectors (their colour; a pane that is one reflects by Russian roulette in proportion
    /// to R'(theta), which keeps the estimate unbiased). `None` where it escapes, or meets a
    /// specular or black face of another kind (the ray-cast objects' rows carry those paths).
    #[allow(clippy::too_many_arguments)]
    fn follow(&self, tree: &Tree, mesh: &Mesh, mut origin: DVec3, mut dir: DVec3, skip: impl Fn(u32) -> bool, reflections: usize, rng: &mut Rng) -> Option<Gathered> {
        let (mut pass, mut from, mut before, mut reflected): (f32, DVec3, f64, Option<glam::Vec3>) = (1.0, origin, 0.0, None);
        let mut bounces = 0;
        let step = 1e-6 * mesh.diagonal;
        for leg in 0..=(GATHER_PANES + reflections) {
            let hit = self.accel.intersect(origin.as_vec3(), dir.as_vec3(), f32::INFINITY, |t| leg > 0 || !skip(t))?;
            let at = origin + dir * hit.t as f64;
            let facing = [radray_scene::Face::Front, radray_scene::Face::Back].into_iter().filter_map(|f| mesh.polygon_of(hit.triangle, f)).find(|&k| mesh.polygons[k as usize].normal.dot(dir) < 0.0);
            let reflector = facing.map(|k| self.plan.reflector_of_polygon.get(k as usize).copied().unwrap_or(NONE)).filter(|&r| r != NONE && bounces < reflections);
            if self.panes.is_pane(hit.triangle) {
                let ior = self.panes.ior[hit.triangle as usize];
                let [a, b, c] = self.accel.triangle(hit.triangle);
                let (r, t) = radray_optics::thin_slab((b - a).cross(c - a).normalize_or_zero().dot(dir.as_vec3()), ior);
                let mirror = reflector.filter(|_| (rng.next_f64() as f32) * (r + t) < r);
                pass *= if reflector.is_some() { r + t } else { t };
                if pass <= 0.0 {
                    return None;
                }
                if let Some(k) = mirror {
                    let normal = self.plan.reflectors[k as usize].normal;
                    dir -= 2.0 * normal.dot(dir) * normal;
                    reflected = Some(reflected.unwrap_or(glam::Vec3::ONE));
                    bounces += 1;
                    before += (at - from).length();
                    from = at;
                    origin = at + dir * step;
                } else {
                    origin = at + dir * step;
                }
                continue;
            }
            let poly = facing?;
            let polygon = &mesh.polygons[poly as usize];
            if polygon.specular {
                let k = reflector?;
                let r = &self.plan.reflectors[k as usize];
                // A pane that is no window in pass one (its transmission left to pass two)
                // still reflects R'(theta), not its colour of 1.
                let colour = match r.pane_ior {
                    Some(ior) => glam::Vec3::splat(radray_optics::thin_slab(r.normal.dot(dir).abs() as f32, ior).0),
                    None => r.colour,
                };
                dir -= 2.0 * r.normal.dot(dir) * r.normal;
                reflected = Some(reflected.unwrap_or(glam::Vec3::ONE) * colour);
                bounces += 1;
                before += (at - from).length();
                from = at;
                origin = at + dir * step;
                continue;
            }
            let leaf = mesh.leaf_at(poly, polygon.uv_of(at));
            let node = tree.node_of_element.get(leaf as usize).copied().unwrap_or(NONE);
            return (node != NONE).then_some(Gathered { leaf: node, pass, from, before, reflected });
        }
        None
    }

    /// The triangles that may block rays between surface node `p` and node `q` (see
    /// [`LinkShaft`]), from `within` (the shaft of a pair holding this one) or the BVH; `None`
    /// where there are more than [`SHAFT_LIST_MAX`], and without `--link-shafts on`.
    ///
    /// [`SHAFT_LIST_MAX`]: crate::visibility::SHAFT_LIST_MAX
    pub fn shaft(&self, tree: &Tree, mesh: &Mesh, p: u32, q: u32, within: Option<&[u32]>) -> Option<Vec<u32>> {
        if !self.use_shafts {
            return None;
        }
        let (pn, qn) = (&tree.nodes[p as usize], &tree.nodes[q as usize]);
        let corners = |n: &super::tree::Node| {
            let el = &mesh.elements[n.element as usize];
            mesh.rect_corners(el.polygon, el.rect)
        };
        let a = corners(pn);
        let (b, face): (Vec<DVec3>, _) = if qn.is_cluster() {
            let r = DVec3::splat(qn.radius);
            ((0..8).map(|k| qn.centre + r * DVec3::new([-1.0, 1.0][k & 1], [-1.0, 1.0][k >> 1 & 1], [-1.0, 1.0][k >> 2])).collect(), None)
        } else {
            let c = corners(qn);
            (c.to_vec(), Some((qn.normal, c[0])))
        };
        // The rays leave the surfaces 1e-6 of the scene off them ([`Probe::estimate`]).
        let shaft = LinkShaft::new(&a, &b, [Some((pn.normal, a[0])), face], 1e-6 * mesh.diagonal);
        let list = shaft.candidates(self.accel, within);
        let stats = &self.shafts;
        stats.built.fetch_add(1, Ordering::Relaxed);
        if let Some(l) = &list {
            stats.listed.fetch_add(1, Ordering::Relaxed);
            stats.candidates.fetch_add(l.len(), Ordering::Relaxed);
            if l.is_empty() {
                stats.empty.fetch_add(1, Ordering::Relaxed);
            }
        }
        list
    }

    /// The form factor from surface node `p` to node `q`, unoccluded and seen. The unoccluded
    /// factor is a fixed 3x3 (6x6 for near pairs) midpoint quadrature over the receiver (not
    /// jittered: refinement decides on this estimate, and a random one would keep the links it
    /// underestimates), or `known`'s; the visible share is from `rays` x `rays` jittered rays of
    /// draw `draw` (with none, no rays: `seen` is the unoccluded factor), tested against the
    /// pair's `shaft` where it is listed.
    #[allow(clippy::too_many_arguments)]
    fn transfer(&self, tree: &Tree, mesh: &Mesh, p: u32, q: u32, draw: Option<u64>, known: Option<&Transfer>, shaft: Option<&[u32]>) -> Transfer {
        let Some(cache) = &self.cache else {
            return self.estimate(tree, mesh, p, q, draw, known, shaft);
        };
        let (a, b) = (node_key(tree, mesh, p), node_key(tree, mesh, q));
        let key = ([a[0], a[1], a[2], a[3], a[4], b[0], b[1], b[2], b[3], b[4]], draw.map_or(0, |d| d as u8 + 1));
        let t = match cache.earlier.get(&key) {
            Some(t) => {
                cache.hits.fetch_add(1, Ordering::Relaxed);
                *t
            }
            None => {
                cache.misses.fetch_add(1, Ordering::Relaxed);
                self.estimate(tree, mesh, p, q, draw, known, shaft)
            }
        };
        cache.used.lock().expect("the link cache").insert(key, t);
        t
    }

    /// The visible factor from `q` at leaf `p`, whose unoccluded factor is `open`, by rays of
    /// the leaf gather's own draw, and where they fell on the source (see [`Link::children`]),
    /// tested against `shaft` (a pair's holding this one) where it is listed. Not kept in the
    /// link cache (there are many, and they are seeded by geometry, so computing them again
    /// gives the same).
    pub fn leaf_transfer(&self, tree: &Tree, mesh: &Mesh, p: u32, q: u32, open: f64, shaft: Option<&[u32]>) -> (f64, [u8; 8]) {
        let known = Transfer { open, seen: open, clear: 1.0, spread: 0.0, children: [0; 8] };
        let t = self.estimate(tree, mesh, p, q, Some(LEAF_GATHER_DRAW), Some(&known), shaft);
        (t.seen, t.children)
    }

    /// [`Probe::transfer`] computed. Its rays are seeded by the two nodes' geometry, so a
    /// transfer from the cache is the one computing it again would give.
    #[allow(clippy::too_many_arguments)]
    fn estimate(&self, tree: &Tree, mesh: &Mesh, p: u32, q: u32, draw: Option<u64>, known: Option<&Transfer>, shaft: Option<&[u32]>) -> Transfer {
        let pn = &tree.nodes[p as usize];
        let qn = &tree.nodes[q as usize];
        let pe = &mesh.elements[pn.element as usize];
        let ppoly = &mesh.polygons[pe.polygon as usize];
        let [u0, v0, u1, v1] = mesh.uv_rect(pe.polygon, pe.rect);
        let at = |a: f64, c: f64| ppoly.point(u0 + a * (u1 - u0), v0 + c * (v1 - v0));
        let source = Source::new(tree, mesh, q);
        let factor_at = |x: DVec3, shares: &mut [f64; 16]| source.factor_at(tree, x, pn.normal, shares);
        let (q_poly, members) = (&source.polygon, source.members);
        let mut shares = [0.0f64; 16];
        // The unoccluded factor: `known`'s (when only rays are to be drawn), else the fixed
        // quadrature.
        let (open, spread) = match known {
            Some(t) => (t.open, t.spread),
            None => {
                let (open, spread) = unoccluded(tree, mesh, p, &source);
                if open <= 0.0 {
                    return Transfer { open: 0.0, seen: 0.0, clear: 1.0, spread: 0.0, children: [0; 8] };
                }
                (open, spread)
            }
        };
        let Some(draw) = draw else {
            return Transfer { open, seen: open, clear: 1.0, spread, children: [0; 8] };
        };
        // Visibility: rays from jittered receiver points to points of the source, weighted by
        // the factor at their origin.
        let n = self.rays.max(1);
        let source_seed = if qn.is_cluster() { q as u64 | 1 << 63 } else { element_seed(mesh, qn.element) };
        let mut rng = Rng::new(element_seed(mesh, pn.element), source_seed, 0x5EED_4812 ^ (draw << 40));
        let eps = mesh.diagonal * 1e-6;
        let own = ppoly.triangles;
        let (mut weight, mut through, mut clear) = (0.0, 0.0, 0.0);
        let mut children = [0.0f64; 16];
        for j in 0..n {
            for i in 0..n {
                let x = at((i as f64 + rng.next_f64()) / n as f64, (j as f64 + rng.next_f64()) / n as f64);
                let f = factor_at(x, &mut shares);
                // The source's strata too, one ray each ((i, j) -> (i + j mod n, i) is one to
                // one): four rays reach four quadrants of it, not four draws that may share one.
                let (u, w) = ((((i + j) % n) as f64 + rng.next_f64()) / n as f64, (i as f64 + rng.next_f64()) / n as f64);
                let mut chosen_rep = NONE;
                let target_element = match q_poly {
                    Some(_) => qn.element,
                    None => {
                        // A representative drawn in proportion to its share.
                        let total: f64 = shares[..members.len()].iter().sum();
                        if total <= 0.0 {
                            continue;
                        }
                        let mut pick = rng.next_f64() * total;
                        let mut chosen = members.len() - 1;
                        for (k, s) in shares.iter().enumerate().take(members.len()) {
                            if pick < *s {
                                chosen = k;
                                break;
                            }
                            pick -= s;
                        }
                        chosen_rep = members[chosen].0;
                        tree.nodes[members[chosen].0 as usize].element
                    }
                };
                if f <= 0.0 {
                    continue;
                }
                let te = &mesh.elements[target_element as usize];
                let tpoly = &mesh.polygons[te.polygon as usize];
                // A point of the target's part in front of x: one behind x's plane tests nothing,
                // and a link whose rays all fell there was taken as wholly seen (a sky box around
                // a room straddles every face's horizon; a closed room of sheets inside one
                // glowed at 1% of the sky, 8% in places).
                let [s0, t0, s1, t1] = mesh.uv_rect(te.polygon, te.rect);
                let corners = mesh.rect_corners(te.polygon, te.rect);
                let (y, u, w) = if corners.iter().all(|c| pn.normal.dot(*c - x) > 0.0) {
                    (tpoly.point(s0 + u * (s1 - s0), t0 + w * (t1 - t0)), u, w)
                } else {
                    let Some(y) = front_point(&corners, x, pn.normal, u, w) else { continue };
                    let at = tpoly.uv_of(y);
                    (y, ((at.x - s0) / (s1 - s0)).clamp(0.0, 1.0 - f64::EPSILON), ((at.y - t0) / (t1 - t0)).clamp(0.0, 1.0 - f64::EPSILON))
                };
                // Weighted by the point-to-point kernel: a target behind the receiver, or a
                // receiver point behind the target, exchanges nothing and must not count as
                // blocked.
                let d = y - x;
                let r2 = d.length_squared();
                let (cx, cy) = (pn.normal.dot(d), -tpoly.normal.dot(d));
                if !(cx > 0.0 && cy > 0.0 && r2 > 0.0) {
                    continue;
                }
                // The ratio estimator of the visible share: a ray to a uniform point of an
                // element counts by its kernel; a ray to a representative drawn in proportion
                // to its share stands for the point's whole factor.
                let k = if q_poly.is_some() { cx * cy / (r2 * r2) } else { f };
                let theirs = tpoly.triangles;
                let from = x + pn.normal * eps;
                let to = y + tpoly.normal * eps;
                weight += k;
                let pass = pass_among(self.accel, self.panes, shaft, |t| own.contains(&t) || theirs.contains(&t), from, to);
                if pass > 0.0 {
                    through += k * pass;
                    clear += k;
                    children[tree.grandchild_bin(q, chosen_rep, u, w)] += k * pass;
                }
            }
        }
        // No ray could test the pair (every receiver point behind the source, or seeing none
        // of it): what it could carry is a sliver's, counted unseen, never a leak.
        let (visible, clear) = if weight > 0.0 { (through / weight, clear / weight) } else { (0.0, 0.0) };
        Transfer { open, seen: open * visible, clear, spread, children: quantize(children) }
    }
}

/// What a receiver point sees of a source node unoccluded: an element's polygon (Lambert's
/// contour integral), or a cluster's representatives (disc factors, both cosines clamped).
pub(crate) struct Source<'a> {
    node: &'a super::tree::Node,
    /// The element's corners (none for a cluster).
    pub polygon: Option<Vec<DVec3>>,
    /// A cluster's representatives, with the area each stands for.
    pub members: &'a [(u32, f64)],
    /// Receiver points this close to the source's plane see nothing of it (the other face of
    /// a translucent screen, where rounding puts them a hair in front).
    in_plane: f64,
}

impl<'a> Source<'a> {
    pub fn new(tree: &'a Tree, mesh: &Mesh, q: u32) -> Source<'a> {
        let node = &tree.nodes[q as usize];
        Source { node, polygon: (!node.is_cluster()).then(|| tree.polygon(mesh, q)), members: &tree.samples[q as usize], in_plane: 1e-9 * mesh.diagonal }
    }

    /// The factor at receiver point `x` of normal `normal`; `shares` gets each
    /// representative's part of it (clusters).
    pub fn factor_at(&self, tree: &Tree, x: DVec3, normal: DVec3, shares: &mut [f64; 16]) -> f64 {
        match &self.polygon {
            Some(poly) => {
                if self.node.normal.dot(x - self.node.centre) <= self.in_plane {
                    0.0
                } else {
                    point_polygon_form_factor(x, normal, poly)
                }
            }
            None => {
                let mut total = 0.0;
                for (k, &(m, stands_for)) in self.members.iter().enumerate() {
                    let mn = &tree.nodes[m as usize];
                    let d = mn.centre - x;
                    let r2 = d.length_squared();
                    let (cx, cy) = (normal.dot(d), -mn.normal.dot(d));
                    let share = if cx > 0.0 && cy > 0.0 && r2 > 0.0 { stands_for * cx * cy / (r2 * (std::f64::consts::PI * r2 + mn.area)) } else { 0.0 };
                    shares[k] = share;
                    total += share;
                }
                total
            }
        }
    }
}

/// Whether two nodes are closer than their sizes: pairs whose factor varies most over the
/// receiver, and whose shafts may hold few triangles.
fn near_pair(p: &super::tree::Node, q: &super::tree::Node) -> bool {
    (q.centre - p.centre).length() < 2.0 * (p.radius + q.radius)
}

/// The unoccluded form factor from `source` to surface node `p`, and its spread (largest less
/// smallest) over `p`: a fixed 3x3 midpoint quadrature over the receiver, 6x6 for near pairs
/// (closer than their sizes), which vary most across it.
pub(crate) fn unoccluded(tree: &Tree, mesh: &Mesh, p: u32, source: &Source) -> (f64, f64) {
    let pn = &tree.nodes[p as usize];
    let pe = &mesh.elements[pn.element as usize];
    let ppoly = &mesh.polygons[pe.polygon as usize];
    let [u0, v0, u1, v1] = mesh.uv_rect(pe.polygon, pe.rect);
    let m = if near_pair(pn, source.node) { 6 } else { 3 };
    let mut shares = [0.0f64; 16];
    let (mut open, mut lo, mut hi) = (0.0, f64::INFINITY, 0.0f64);
    for j in 0..m {
        for i in 0..m {
            let x = ppoly.point(u0 + (i as f64 + 0.5) / m as f64 * (u1 - u0), v0 + (j as f64 + 0.5) / m as f64 * (v1 - v0));
            let f = source.factor_at(tree, x, pn.normal, &mut shares);
            open += f / (m * m) as f64;
            lo = lo.min(f);
            hi = hi.max(f);
        }
    }
    (open, hi - lo)
}

/// A point of the convex planar polygon `corners` in front of the plane through `x` of unit
/// normal `n`, uniform by area over that part, from `(u, w)` in [0, 1)^2; `None` where none of
/// it is in front.
fn front_point(corners: &[DVec3; 4], x: DVec3, n: DVec3, u: f64, w: f64) -> Option<DVec3> {
    let mut clipped = [DVec3::ZERO; 8];
    let len = crate::formfactor::clip_to_hemisphere(x, n, corners, &mut clipped);
    radray_optics::sampling::polygon_point(&clipped[..len], u, w)
}

/// The bins' weights in 4 bits each, scaled so the largest is 15 (see [`Link::children`]).
fn quantize(c: [f64; 16]) -> [u8; 8] {
    let top = c.iter().copied().fold(0.0, f64::max);
    let mut out = [0u8; 8];
    if top <= 0.0 {
        return out;
    }
    for (k, v) in c.iter().enumerate() {
        out[k / 2] |= ((v / top * 15.0).round() as u8) << (4 * (k % 2));
    }
    out
}

/// A partly occluded link is refined until the power it may carry wrongly is below this share
/// of the threshold (a wholly visible one, to the threshold itself). Coarse partly occluded
/// links err low on average, not only noisily: gathering from rays against pass one's own
/// solution, the office's walls received 3% less over their links than the rays found (per
/// bounce, which the walls' reflectance multiplies several times), most of it over partly
/// occluded links and ones whose rays all hit an occluder. The parts of a source hidden from a
/// receiver (a wall's foot behind a desk, the inside of a shelf) are likely hidden from the
/// lights too, darker than the source's mean that the link applies to what it sees.
const PARTIAL_SHARE: f64 = 1.0 / 16.0;

/// An element source is split before the receiver only while it is this many times larger
/// (by bounding radius): its radiosity varies over it, but its factor needs no help, and a
/// link's bins ([`Link::children`]) carry the variation over its grandchildren. Measured at 2, 3
/// and 4 on the office's three views and the office floor once split elements were weighted by
/// their exposure ([`super::tree::Tree::measure_split_exposure`]): 3 was best on the office
/// (4.9%, 4.2% and 2.8% on blocks, means within 1.3%; 4 was 1 to 2% bright, 2 up to 1.8%
/// dark) and within 0.1% of the best on the floor.
const SOURCE_RATIO: f64 = 3.0;

/// Which node of a link to refine.
#[derive(Clone, Copy)]
pub(crate) enum Split {
    Receiver,
    Source,
    Neither,
}

/// The node to split of link `p` <- `q`: a cluster source larger than the receiver (or holding
/// it) first, since its factor is the rougher estimate; else the receiver, whose quadrature is
/// what limits a factor to an element (the contour integral to a source element is exact at
/// each point, whatever its size); an element source only while it is [`SOURCE_RATIO`] times
/// the receiver's size, or once the receiver is as fine as it may be (for the variation of its
/// radiosity).
pub(crate) fn choose_split(tree: &Tree, mesh: &Mesh, p: u32, q: u32, contains: bool) -> Split {
    let (can_p, can_q) = (tree.splittable(mesh, p), tree.splittable(mesh, q));
    let qn = &tree.nodes[q as usize];
    let (rp, rq) = (tree.nodes[p as usize].radius, qn.radius);
    let cluster_first = qn.is_cluster() && (contains || !can_p || rq > rp);
    let large_element = can_q && !qn.is_cluster() && rq > SOURCE_RATIO * rp;
    if cluster_first || large_element {
        Split::Source
    } else if can_p {
        Split::Receiver
    } else if can_q {
        Split::Source
    } else {
        Split::Neither
    }
}

/// The children of source `q`: a cluster's, or a split element's.
pub(crate) fn split_source(tree: &mut Tree, mesh: &mut Mesh, scene: &Scene, q: u32, splits: &mut Vec<u32>) -> Vec<u32> {
    let kids = if tree.nodes[q as usize].is_cluster() { tree.nodes[q as usize].children } else { tree.split(mesh, scene, q, splits) };
    kids.into_iter().filter(|&c| c != NONE).collect()
}

/// The power link `p` <- `q` may carry wrongly: the receiver's reflectance (and transmittance:
/// a translucent face passes its error to the other side) times the source's
/// radiosity times the receiver's area times how wrong the factor may be over it. For an
/// element source, that is how much the factor varies over the receiver (pushing a mean down
/// to the receiver's children is exact where it does not vary), with a tenth of the factor
/// itself for what the quadrature cannot see; for a cluster, its bounding-sphere bound, since
/// its representatives can miss what it holds.
fn link_error(p: &super::tree::Node, q: &super::tree::Node, source_b: f64, open: f64, spread: f64) -> f64 {
    let wrong = if q.is_cluster() { open.max(cluster_bound(p, q)) } else { spread.max(0.1 * open) };
    luminance(p.scattering()).max(1e-3) * source_b * wrong * p.area
}

/// An upper bound of the form factor from receiver `p` to cluster `q`: the solid angle of
/// `q`'s bounding sphere over pi, from the nearest point of `p`'s; 1 where they overlap.
fn cluster_bound(p: &super::tree::Node, q: &super::tree::Node) -> f64 {
    let d = (q.centre - p.centre).length() - p.radius;
    if d <= q.radius {
        1.0
    } else {
        (q.radius / d).powi(2).min(1.0)
    }
}

/// A gathering receiver's rays, a side of their square of strata ([`Probe::gather`]): 64 rays
/// leave a receiver's factor to what it gathers 1/8 off at most in one standard deviation,
/// on receivers whose links together may err by the threshold at most.
const GATHER_RAYS: u32 = 8;

/// A gathering ray's hit stands for the largest node above its leaf whose bounding radius is
/// at most this share of its distance from the receiver (the node's radiosity is taken for
/// what the ray hit). Measured on the office floor: a quarter left its means 0.962 to 0.978
/// (a node's mean is not what a receiver sees of it: a table's top seen from the ceiling is
/// brighter than its legs), a tenth 0.966 to 0.980 (0.971 to 0.984 without gathering), at
/// about the same number of links.
const GATHER_SEEN: f64 = 0.1;

/// Pane crossings a gathering ray follows before it is taken as blocked.
const GATHER_PANES: usize = 8;

/// Where a gathering ray ended ([`Probe::follow`]): the leaf node it reached, the share the
/// panes on its way let through, the point it last left (the receiver's, or a reflector's)
/// and how far it had come to it, and the reflectors' colour where it was reflected.
struct Gathered {
    leaf: u32,
    pass: f32,
    from: DVec3,
    before: f64,
    reflected: Option<glam::Vec3>,
}

/// Sorts `(source, factor)` entries by source and sums the factors of each source into one.
pub(crate) fn merge_by_source(entries: &mut Vec<(u32, glam::Vec3)>) {
    entries.sort_by_key(|&(j, _)| j);
    entries.dedup_by(|b, a| {
        let same = a.0 == b.0;
        if same {
            a.1 += b.1;
        }
        same
    });
}

/// Whether cluster `a` is `n` or one of its ancestors.
fn is_ancestor(tree: &Tree, a: u32, mut n: u32) -> bool {
    while n != NONE {
        if n == a {
            return true;
        }
        n = tree.nodes[n as usize].parent;
    }
    false
}
