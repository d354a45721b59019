//! The hierarchy's nodes: a volume cluster tree over the input polygons (built top-down from
//! their bounding spheres, by median splits along the longest axis, as a BVH is), above one
//! quadtree per polygon whose nodes are the mesh's elements (Smits, Arvo & Greenberg 1994;
//! Sillion 1995). Surface nodes are split lazily, as links ask for it.

use glam::DVec3;

use crate::mesh::{Mesh, MAX_LEVEL};
use crate::visibility::{pass_skipping, Panes};

/// "No node".
pub(crate) const NONE: u32 = u32::MAX;

/// One node: a cluster of polygons, or an element of one polygon.
#[derive(Clone, Debug)]
pub(crate) struct Node {
    /// The element of a surface node; [`NONE`] for a cluster.
    pub element: u32,
    /// A cluster's two children, or a split surface node's four (consecutive) children.
    pub children: [u32; 4],
    pub child_count: u8,
    pub parent: u32,
    /// Receiving area: the element's, or the sum of a cluster's polygons'.
    pub area: f64,
    /// Bounding sphere.
    pub centre: DVec3,
    pub radius: f64,
    /// Unit normal of a surface node; zero for a cluster.
    pub normal: DVec3,
    /// Area-weighted means over the node: diffuse reflectance and emitted radiosity.
    pub reflectance: DVec3,
    pub emission: DVec3,
    /// Diffuse transmittance to the other face of a translucent polygon (zero elsewhere, and
    /// for clusters): a surface node's light is `E + rho H + tau H_twin`.
    pub transmittance: DVec3,
    /// The area through which the node's light leaves its parent: a polygon's area times the
    /// share of its hemisphere open beyond its cluster's radius; a cluster's, the sum of its
    /// children's; a split element's child's, its area times the share open within its radius
    /// (its area until measured, [`Tree::measure_split_exposure`]). A node's radiosity is the
    /// mean of its children's by this weight, not by area, so the parts a node hides (books
    /// pressed together, a desk's underside, the ceiling under a light's housing), which are
    /// dark, do not darken what it shows.
    pub exposed: f64,
}

impl Node {
    pub fn is_cluster(&self) -> bool {
        self.element == NONE
    }

    /// What the node sends on of the light it receives: reflectance plus transmittance.
    pub fn scattering(&self) -> DVec3 {
        self.reflectance + self.transmittance
    }

    pub fn children(&self) -> &[u32] {
        &self.children[..self.child_count as usize]
    }
}

#[derive(Clone)]
/// The nodes, with the cluster tree's root and, per cluster, the polygons' root nodes that
/// stand for it in transfers (a few, spread over its area).
pub(crate) struct Tree {
    pub nodes: Vec<Node>,
    pub root: u32,
    /// Per node: for clusters, representative surface roots, each with the area (m^2) it stands
    /// for; empty for surfaces.
    pub samples: Vec<Vec<(u32, f64)>>,
    /// Per element id: its node, or [`NONE`].
    pub node_of_element: Vec<u32>,
    /// The smallest edge a surface node in the detail may be split to (m); away from it,
    /// [`crate::scope::Scope::grade`] times that.
    pub min_edge: f64,
    pub scope: crate::scope::Scope,
    /// Nodes below this id have their exposure measured (nodes are only ever appended; those
    /// split off since are measured before the next solve, [`Tree::measure_split_exposure`]).
    exposure_measured: usize,
}

/// Representative members per cluster.
const SAMPLES_PER_CLUSTER: usize = 16;

/// How far (in radii) a split element's exposure rays reach. Far enough to find what covers it
/// (a housing 1 mm off the ceiling, a shelf 2 cm off the wall, a board 3 cm over the floor),
/// short of what is merely near (the next wall at a room's corner). Measured at 0.5, 1 and 2:
/// the office floor 7.1%, 6.9% and 6.8% on blocks; the furnace at reflectance 0.9 off by
/// -0.14%, -0.34% and -0.66% in the mean (a corner's leaves count for less the further the
/// rays reach, though nothing hides them).
const SPLIT_REACH: f64 = 1.0;

/// The element's corners, area centroid and bounding radius.
fn element_geometry(mesh: &Mesh, e: u32) -> ([DVec3; 4], DVec3, f64) {
    let el = &mesh.elements[e as usize];
    let c = mesh.rect_corners(el.polygon, el.rect);
    let (a1, a2) = ((c[1] - c[0]).cross(c[2] - c[0]).length(), (c[2] - c[0]).cross(c[3] - c[0]).length());
    let centre = if a1 + a2 > 0.0 { ((c[0] + c[1] + c[2]) * a1 + (c[0] + c[2] + c[3]) * a2) / (3.0 * (a1 + a2)) } else { (c[0] + c[1] + c[2] + c[3]) / 4.0 };
    let radius = c.iter().map(|p| (*p - centre).length()).fold(0.0, f64::max);
    (c, centre, radius)
}

impl Tree {
    /// Surface roots for every level-0 element of a non-specular polygon, and the clusters
    /// above them.
    pub fn build(mesh: &Mesh, min_edge: f64) -> Tree {
        let mut tree = Tree { nodes: Vec::new(), root: NONE, samples: Vec::new(), node_of_element: vec![NONE; mesh.elements.len()], min_edge, scope: mesh.scope, exposure_measured: 0 };
        let roots: Vec<u32> = (0..mesh.elements.len() as u32).filter(|&e| mesh.elements[e as usize].level == 0 && !mesh.polygons[mesh.elements[e as usize].polygon as usize].specular).map(|e| tree.add_surface(mesh, e, NONE)).collect();
        tree.root = if roots.is_empty() { NONE } else { tree.cluster(roots) };
        if tree.root != NONE && !tree.nodes[tree.root as usize].is_cluster() {
            // A scene of one polygon: still a cluster on top, so linking starts from a cluster.
            let only = tree.root;
            tree.root = tree.add_cluster(&[only]);
        }
        tree
    }

    fn add_surface(&mut self, mesh: &Mesh, e: u32, parent: u32) -> u32 {
        let el = &mesh.elements[e as usize];
        let (_, centre, radius) = element_geometry(mesh, e);
        let id = self.nodes.len() as u32;
        self.nodes.push(Node {
            element: e,
            children: [NONE; 4],
            child_count: 0,
            parent,
            area: el.area,
            centre,
            radius,
            normal: mesh.polygons[el.polygon as usize].normal,
            reflectance: el.reflectance.as_dvec3(),
            emission: el.emission.as_dvec3(),
            transmittance: mesh.polygons[el.polygon as usize].transmittance.as_dvec3(),
            exposed: el.area,
        });
        self.samples.push(Vec::new());
        if self.node_of_element.len() <= e as usize {
            self.node_of_element.resize(e as usize + 1, NONE);
        }
        self.node_of_element[e as usize] = id;
        id
    }

    /// A cluster over `items` (node ids), split at the median of their centres along the
    /// longest axis until one item is left.
    fn cluster(&mut self, mut items: Vec<u32>) -> u32 {
        if items.len() == 1 {
            return items[0];
        }
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for &i in &items {
            lo = lo.min(self.nodes[i as usize].centre);
            hi = hi.max(self.nodes[i as usize].centre);
        }
        let axis = (hi - lo).max_position();
        items.sort_by(|&a, &b| self.nodes[a as usize].centre[axis].total_cmp(&self.nodes[b as usize].centre[axis]).then(a.cmp(&b)));
        let right = items.split_off(items.len() / 2);
        let (l, r) = (self.cluster(items), self.cluster(right));
        self.add_cluster(&[l, r])
    }

    fn add_cluster(&mut self, children: &[u32]) -> u32 {
        let id = self.nodes.len() as u32;
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        let (mut area, mut rho, mut emit, mut exposed) = (0.0, DVec3::ZERO, DVec3::ZERO, 0.0);
        for &c in children {
            let n = &self.nodes[c as usize];
            lo = lo.min(n.centre - n.radius);
            hi = hi.max(n.centre + n.radius);
            area += n.area;
            rho += n.reflectance * n.area;
            emit += n.emission * n.area;
            exposed += n.exposed;
        }
        let centre = (lo + hi) * 0.5;
        let radius = children.iter().map(|&c| (self.nodes[c as usize].centre - centre).length() + self.nodes[c as usize].radius).fold(0.0, f64::max);
        let mut kids = [NONE; 4];
        kids[..children.len()].copy_from_slice(children);
        let inv = if area > 0.0 { 1.0 / area } else { 0.0 };
        self.nodes.push(Node { element: NONE, children: kids, child_count: children.len() as u8, parent: NONE, area, centre, radius, normal: DVec3::ZERO, reflectance: rho * inv, emission: emit * inv, transmittance: DVec3::ZERO, exposed });
        for &c in children {
            self.nodes[c as usize].parent = id;
        }
        self.samples.push(Vec::new());
        self.choose_representatives(id);
        id
    }

    /// Chooses cluster `c`'s representatives from its children's (a surface child stands for
    /// itself) by systematic sampling over the area each stands for, so each stands for an
    /// equal share of the cluster's area (a large polygon drawn twice, for two). Drawn by count
    /// instead, a cluster of a thousand books and a wall is seen through books alone, scaled to
    /// the wall's area too: a book's spine across the room got 0.37 of its form factor from
    /// the far shelf.
    fn choose_representatives(&mut self, c: u32) {
        let mut members: Vec<(u32, f64)> = Vec::new();
        for &k in self.nodes[c as usize].children() {
            if self.nodes[k as usize].is_cluster() {
                members.extend(self.samples[k as usize].iter().copied());
            } else {
                members.push((k, self.nodes[k as usize].area));
            }
        }
        if members.len() > SAMPLES_PER_CLUSTER {
            let total: f64 = members.iter().map(|m| m.1).sum();
            let share = total / SAMPLES_PER_CLUSTER as f64;
            let mut chosen: Vec<(u32, f64)> = Vec::with_capacity(SAMPLES_PER_CLUSTER);
            let (mut below, mut next) = (0.0, 0);
            for (m, w) in members {
                below += w;
                while next < SAMPLES_PER_CLUSTER && (next as f64 + 0.5) * share < below {
                    match chosen.last_mut() {
                        Some(last) if last.0 == m => last.1 += share,
                        _ => chosen.push((m, share)),
                    }
                    next += 1;
                }
            }
            members = chosen;
        }
        self.samples[c as usize] = members;
    }

    /// Measures each polygon's exposure ([`Node::exposed`]): `rays` x `rays` cosine-distributed
    /// rays from stratified points of the polygon, of the length of its cluster's radius; the
    /// clusters' sums follow.
    pub fn measure_exposure(&mut self, mesh: &Mesh, accel: &radray_accel::Accel, panes: &Panes, rays: u32) {
        let roots: Vec<u32> = (0..self.nodes.len() as u32).filter(|&n| !self.nodes[n as usize].is_cluster() && self.nodes[n as usize].parent != NONE && self.nodes[self.nodes[n as usize].parent as usize].is_cluster()).collect();
        self.expose(mesh, accel, panes, &roots, rays, |tree, node| tree.nodes[node.parent as usize].radius);
        // Clusters were built after their children: their ids are larger, so one pass in id
        // order sums bottom-up.
        for k in 0..self.nodes.len() {
            if self.nodes[k].is_cluster() {
                let sum = self.nodes[k].children().iter().map(|&c| self.nodes[c as usize].exposed).sum();
                self.nodes[k].exposed = sum;
            }
        }
        self.exposure_measured = self.nodes.len();
    }

    /// Measures the exposure of the surface nodes split off since the last call: the share of
    /// `rays` x `rays` cosine rays that leave within the node's radius ([`SPLIT_REACH`]), in
    /// parallel. A split element's children are weighted by it in their parent's radiosity
    /// ([`Tree::weight`]), so the part of a ceiling under a light's housing, of a wall behind a
    /// shelf or of a floor under a cabinet, dark and hidden from everything, does not darken
    /// what the rest of the element shows.
    pub fn measure_split_exposure(&mut self, mesh: &Mesh, accel: &radray_accel::Accel, panes: &Panes, rays: u32) {
        let fresh: Vec<u32> = (self.exposure_measured as u32..self.nodes.len() as u32).collect();
        self.expose(mesh, accel, panes, &fresh, rays, |_, node| SPLIT_REACH * node.radius);
        self.exposure_measured = self.nodes.len();
    }

    /// Sets the exposure of surface nodes `nodes`, each from rays of length `reach(tree, node)`
    /// (a pane in the way passes its T'(theta)).
    fn expose(&mut self, mesh: &Mesh, accel: &radray_accel::Accel, panes: &Panes, nodes: &[u32], rays: u32, reach: impl Fn(&Tree, &Node) -> f64 + Sync) {
        use rayon::prelude::*;
        let open: Vec<f64> = nodes.par_iter().map(|&n| self.open_share(mesh, accel, panes, n, reach(self, &self.nodes[n as usize]), rays)).collect();
        for (&n, w) in nodes.iter().zip(open) {
            let node = &mut self.nodes[n as usize];
            node.exposed = node.area * w;
        }
    }

    /// The share of `rays` x `rays` cosine-distributed rays from stratified points of surface
    /// node `n` that travel `reach` unblocked (its own polygon never blocks).
    fn open_share(&self, mesh: &Mesh, accel: &radray_accel::Accel, panes: &Panes, n: u32, reach: f64, rays: u32) -> f64 {
        let node = &self.nodes[n as usize];
        let el = &mesh.elements[node.element as usize];
        let poly = &mesh.polygons[el.polygon as usize];
        let [u0, v0, u1, v1] = mesh.uv_rect(el.polygon, el.rect);
        let eps = mesh.diagonal * 1e-6;
        let mut rng = radray_optics::Rng::new(crate::quadrature::element_seed(mesh, node.element), 0, 0xE7_905E);
        let own = poly.triangles;
        let mut free = 0.0;
        for j in 0..rays {
            for i in 0..rays {
                let x = poly.point(u0 + (i as f64 + rng.next_f64()) / rays as f64 * (u1 - u0), v0 + (j as f64 + rng.next_f64()) / rays as f64 * (v1 - v0));
                let d = radray_optics::sampling::cosine_hemisphere(node.normal, rng.next_f64(), rng.next_f64());
                let from = x + node.normal * eps;
                free += pass_skipping(accel, panes, |t| own.contains(&t), from, from + d * reach);
            }
        }
        free / (rays * rays).max(1) as f64
    }

    /// Extends `b` (a value per node, or empty before the first solve) to the nodes split off
    /// since: each new node starts from its parent's value.
    pub fn inherit(&self, b: &mut Vec<DVec3>) {
        if b.is_empty() {
            return;
        }
        for k in b.len()..self.nodes.len() {
            b.push(b[self.nodes[k].parent as usize]);
        }
    }

    /// The weight of node `n` in its parent's radiosity: its exposed area (with a floor, so a
    /// node of wholly hidden faces still has one).
    pub fn weight(&self, n: u32) -> f64 {
        let node = &self.nodes[n as usize];
        match node.parent {
            NONE => node.area,
            _ => node.exposed.max(1e-3 * node.area),
        }
    }

    /// The bin (child x 4 + grandchild) of source `q` that a visibility ray's target falls in:
    /// the point at `(u, w)` of a surface source's element, or of representative `rep` (a
    /// descendant) of a cluster, found in one walk up from it.
    pub fn grandchild_bin(&self, q: u32, rep: u32, u: f64, w: f64) -> usize {
        let quadrant = |u: f64, w: f64| (u >= 0.5) as usize + 2 * (w >= 0.5) as usize;
        if !self.nodes[q as usize].is_cluster() {
            let (u2, w2) = ((2.0 * u).fract(), (2.0 * w).fract());
            return 4 * quadrant(u, w) + quadrant(u2, w2);
        }
        // The nodes just below `q` and below that on the way up from `rep`.
        let (mut child, mut grandchild) = (rep, NONE);
        while self.nodes[child as usize].parent != q {
            grandchild = child;
            child = self.nodes[child as usize].parent;
        }
        let position = |parent: u32, n: u32| self.nodes[parent as usize].children().iter().position(|&k| k == n).unwrap_or(0);
        let k2 = if child == rep { quadrant(u, w) } else { position(child, grandchild) };
        4 * position(q, child) + k2
    }

    /// Whether surface node `n` may be split further.
    pub fn splittable(&self, mesh: &Mesh, n: u32) -> bool {
        let node = &self.nodes[n as usize];
        if node.is_cluster() {
            return true;
        }
        if node.child_count > 0 {
            return true;
        }
        let el = &mesh.elements[node.element as usize];
        if el.level >= MAX_LEVEL {
            return false;
        }
        let c = mesh.rect_corners(el.polygon, el.rect);
        let edge = (0..4).map(|k| (c[(k + 1) % 4] - c[k]).length()).fold(0.0, f64::max);
        edge >= 2.0 * self.min_edge * self.scope.grade(node.centre, node.radius)
    }

    /// The children of surface node `n`, splitting its element first if it has none.
    pub fn split(&mut self, mesh: &mut Mesh, scene: &radray_scene::Scene, n: u32, splits: &mut Vec<u32>) -> [u32; 4] {
        if self.nodes[n as usize].child_count == 0 {
            let e = self.nodes[n as usize].element;
            let first = mesh.subdivide(scene, e);
            splits.push(e);
            let mut kids = [NONE; 4];
            for (k, c) in (first..first + 4).enumerate() {
                kids[k] = self.add_surface(mesh, c, n);
            }
            let node = &mut self.nodes[n as usize];
            node.children = kids;
            node.child_count = 4;
        }
        self.nodes[n as usize].children
    }

    /// The corners of surface node `n`'s element as a polygon.
    pub fn polygon(&self, mesh: &Mesh, n: u32) -> Vec<DVec3> {
        let el = &mesh.elements[self.nodes[n as usize].element as usize];
        crate::quadrature::patch_polygon(&mesh.rect_corners(el.polygon, el.rect))
    }
}

/// The six axis directions of [`Facing`]: +x, -x, +y, -y, +z, -z.
const AXES: [DVec3; 6] = [DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z];

/// Each cluster's radiosity by the way its faces turn: per axis direction a, the sums over its
/// surface children (and its clusters' sums) of w max(0, n . a) B and of w max(0, n . a), w
/// the child's weight ([`Tree::weight`]). What a cluster sends towards a point is then these
/// sums mixed by the direction's squared components (each axis of the side the direction
/// lies on), so a face turned away from the point gives nothing of its radiosity: the two
/// faces of a sheet (a ceiling under a roof lit by the sky) are one cluster, and the mean of
/// both, taken for what the room sees, let the sky's light through the sheet.
pub(crate) struct Facing {
    /// Per node, its index in `sums`, or [`NONE`] for a surface node.
    slot: Vec<u32>,
    sums: Vec<([DVec3; 6], [f64; 6])>,
}

impl Facing {
    /// The sums for per-node radiosity `b`, in one pass in node order (a cluster is built
    /// after its children, so its id is larger).
    pub fn new(tree: &Tree, b: &[DVec3]) -> Facing {
        let mut slot = vec![NONE; tree.nodes.len()];
        let mut sums: Vec<([DVec3; 6], [f64; 6])> = Vec::new();
        for (k, node) in tree.nodes.iter().enumerate() {
            if !node.is_cluster() {
                continue;
            }
            let (mut s, mut w) = ([DVec3::ZERO; 6], [0.0f64; 6]);
            for &c in node.children() {
                let child = &tree.nodes[c as usize];
                if child.is_cluster() {
                    let (cs, cw) = &sums[slot[c as usize] as usize];
                    for a in 0..6 {
                        s[a] += cs[a];
                        w[a] += cw[a];
                    }
                } else {
                    let weight = tree.weight(c);
                    let value = b.get(c as usize).copied().unwrap_or(DVec3::ZERO);
                    for (a, axis) in AXES.iter().enumerate() {
                        let along = weight * child.normal.dot(*axis).max(0.0);
                        s[a] += value * along;
                        w[a] += along;
                    }
                }
            }
            slot[k] = sums.len() as u32;
            sums.push((s, w));
        }
        Facing { slot, sums }
    }

    /// What node `n` sends towards point `at`: a surface node's radiosity `b`, a cluster's
    /// from its faces turned towards `at` (zero where none is; its mean where `at` is its
    /// centre).
    pub fn towards(&self, tree: &Tree, n: u32, b: &[DVec3], at: DVec3) -> DVec3 {
        let k = self.slot.get(n as usize).copied().unwrap_or(NONE);
        if k == NONE {
            return b[n as usize];
        }
        let d = (at - tree.nodes[n as usize].centre).normalize_or_zero();
        if d == DVec3::ZERO {
            return b[n as usize];
        }
        let (s, w) = &self.sums[k as usize];
        let pick = |c: f64, plus: usize| if c >= 0.0 { plus } else { plus + 1 };
        let (mut value, mut weight) = (DVec3::ZERO, 0.0);
        for (c, plus) in [(d.x, 0), (d.y, 2), (d.z, 4)] {
            let a = pick(c, plus);
            value += s[a] * (c * c);
            weight += w[a] * (c * c);
        }
        if weight > 0.0 {
            value / weight
        } else {
            DVec3::ZERO
        }
    }
}
