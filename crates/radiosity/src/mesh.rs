//! The radiosity mesh: input triangles merged into planar polygons, each polygon split into a
//! grid of patches, each patch into a grid of elements, and elements refined as a quadtree.
//!
//! This is the two-level patch/element scheme of Cohen, Greenberg, Immel and Brock (1986,
//! "An efficient radiosity approach for realistic image synthesis"): light is gathered by
//! elements from patches, so form factors cost O(elements x patches), not O(elements^2).
//!
//! Every polygon has a bilinear parametrisation p(u, v) over the unit square with corners
//! c0 = p(0,0), c1 = p(1,0), c2 = p(1,1), c3 = p(0,1), counter-clockwise seen from its front.
//! A triangle (a, b, c) is the quad with c2 = c3 = c. Patches and elements are axis-aligned
//! rectangles of (u, v), held as integers on a lattice fine enough for [`MAX_LEVEL`] levels of
//! refinement, so neighbours and shared vertices are found exactly.

use std::collections::HashMap;

use glam::{DVec2, DVec3, Vec2, Vec3};
use radray_scene::{MaterialKind, Scene};

/// The most quadtree levels an element may be refined below its starting size.
pub const MAX_LEVEL: u32 = 8;

pub use radray_scene::Face;

/// One face of one planar polygon of the input: the unit that carries patches and elements.
#[derive(Clone, Debug)]
pub struct Polygon {
    /// Bilinear corners (see the module docs); identical for the front and back polygon of a face.
    pub corners: [DVec3; 4],
    /// Unit normal of the face this polygon is (the front's normal negated for the back).
    pub normal: DVec3,
    pub face: Face,
    pub surface: u32,
    /// The input triangles it was made of (the second is `u32::MAX` for a lone triangle).
    pub triangles: [u32; 2],
    /// Mean diffuse reflectance of this face (base colour, textures averaged per element later).
    pub reflectance: Vec3,
    /// Diffuse transmittance to the other face (`color * transmission` of a translucent
    /// material; zero for every other kind).
    pub transmittance: Vec3,
    /// Emitted radiosity E = pi * L_e (front faces of emitters only).
    pub emission: Vec3,
    /// A specular surface (mirror, glossy metal, window, glass): no diffuse reflectance; its
    /// light is carried by extended form factors (`crate::extended`) and pass two.
    pub specular: bool,
    pub area: f64,
    /// Patches along u and v.
    pub patches_uv: [u32; 2],
    /// Starting elements per patch along u and v.
    pub elements_per_patch: [u32; 2],
    pub first_patch: u32,
    /// Index of the first of this polygon's starting elements (row-major over the element grid).
    pub first_element: u32,
}

impl Polygon {
    /// Elements along u and v at level 0.
    pub fn element_grid(&self) -> [u32; 2] {
        [self.patches_uv[0] * self.elements_per_patch[0], self.patches_uv[1] * self.elements_per_patch[1]]
    }

    /// Lattice units along u and v: `element_grid << MAX_LEVEL`.
    pub fn lattice(&self) -> [u32; 2] {
        let g = self.element_grid();
        [g[0] << MAX_LEVEL, g[1] << MAX_LEVEL]
    }

    /// The point at parameters (u, v).
    pub fn point(&self, u: f64, v: f64) -> DVec3 {
        let [c0, c1, c2, c3] = self.corners;
        (c0 * (1.0 - u) + c1 * u) * (1.0 - v) + (c3 * (1.0 - u) + c2 * u) * v
    }

    /// |dp/du x dp/dv| at (u, v): the area density of the parametrisation.
    pub fn jacobian(&self, u: f64, v: f64) -> f64 {
        let [c0, c1, c2, c3] = self.corners;
        let du = (c1 - c0) * (1.0 - v) + (c2 - c3) * v;
        let dv = (c3 - c0) * (1.0 - u) + (c2 - c1) * u;
        du.cross(dv).length()
    }

    /// The area of the parameter rectangle [u0, u1] x [v0, v1]. For a planar polygon the signed
    /// Jacobian is bilinear, so its mean over the rectangle is its value at the centre: exact.
    pub fn rect_area(&self, u0: f64, v0: f64, u1: f64, v1: f64) -> f64 {
        self.jacobian(0.5 * (u0 + u1), 0.5 * (v0 + v1)) * (u1 - u0) * (v1 - v0)
    }

    /// The parameters (u, v) of a point on (or near) the polygon's plane.
    pub fn uv_of(&self, p: DVec3) -> DVec2 {
        let [c0, c1, c2, c3] = self.corners;
        if (c2 - c3).length_squared() == 0.0 {
            // Triangle (a, b, c): barycentric weights give v = w_c and u = w_b / (1 - v).
            let (e1, e2, d) = (c1 - c0, c2 - c0, p - c0);
            let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
            let (d1, d2) = (d.dot(e1), d.dot(e2));
            let det = d11 * d22 - d12 * d12;
            let wb = (d22 * d1 - d12 * d2) / det;
            let wc = (d11 * d2 - d12 * d1) / det;
            let v = wc.clamp(0.0, 1.0);
            let u = if v < 1.0 { (wb / (1.0 - v)).clamp(0.0, 1.0) } else { 0.5 };
            return DVec2::new(u, v);
        }
        let (du, dv) = (c1 - c0, c3 - c0);
        if (c2 - c1 - dv).length_squared() <= 1e-24 * dv.length_squared().max(du.length_squared()) {
            // A parallelogram (every merged rectangle): the map is affine, one solve is exact.
            let d = p - c0;
            let (a, b, c) = (du.dot(du), du.dot(dv), dv.dot(dv));
            let (ru, rv) = (du.dot(d), dv.dot(d));
            let det = a * c - b * b;
            if det.abs() >= 1e-300 {
                return DVec2::new((c * ru - b * rv) / det, (a * rv - b * ru) / det).clamp(DVec2::ZERO, DVec2::ONE);
            }
        }
        // Quad: Newton's method on the bilinear map, projected into the plane.
        let mut uv = DVec2::splat(0.5);
        for _ in 0..12 {
            let (u, v) = (uv.x, uv.y);
            let r = self.point(u, v) - p;
            let du = (c1 - c0) * (1.0 - v) + (c2 - c3) * v;
            let dv = (c3 - c0) * (1.0 - u) + (c2 - c1) * u;
            // Solve [du dv] * delta = -r in the least-squares sense (normal equations).
            let (a, b, c) = (du.dot(du), du.dot(dv), dv.dot(dv));
            let (ru, rv) = (du.dot(r), dv.dot(r));
            let det = a * c - b * b;
            if det.abs() < 1e-300 {
                break;
            }
            let step = DVec2::new((c * ru - b * rv) / det, (a * rv - b * ru) / det);
            uv = (uv - step).clamp(DVec2::ZERO, DVec2::ONE);
            if step.length_squared() < 1e-24 {
                break;
            }
        }
        uv
    }
}

/// A patch: a rectangle of a polygon's element grid that shoots or is gathered from as a whole.
#[derive(Clone, Debug)]
pub struct Patch {
    pub polygon: u32,
    /// Its rectangle in lattice units: `[u0, v0, u1, v1]`.
    pub rect: [u32; 4],
    pub area: f64,
    /// The patch's four corners (c2 = c3 where it touches a triangle's apex).
    pub corners: [DVec3; 4],
    pub center: DVec3,
}

/// An element: a node of a patch's quadtree; the leaves receive light and are displayed.
#[derive(Clone, Debug)]
pub struct Element {
    pub polygon: u32,
    pub patch: u32,
    /// Its rectangle in lattice units: `[u0, v0, u1, v1]`.
    pub rect: [u32; 4],
    pub level: u32,
    /// The first of its four children (u-low v-low, u-high v-low, u-low v-high, u-high v-high),
    /// or `None` for a leaf.
    pub children: Option<u32>,
    pub area: f64,
    pub reflectance: Vec3,
    pub emission: Vec3,
}

/// The whole mesh with lookups from input triangles.
#[derive(Clone, Debug)]
pub struct Mesh {
    pub polygons: Vec<Polygon>,
    pub patches: Vec<Patch>,
    pub elements: Vec<Element>,
    /// For each input triangle: its front polygon and its back polygon (`u32::MAX` if the back
    /// face is black and receives nothing).
    pub triangle_polygons: Vec<[u32; 2]>,
    /// For each input triangle: the input triangles of the same geometric polygon (itself and its
    /// merged partner), which never occlude rays between that polygon's own points.
    pub triangle_partner: Vec<u32>,
    /// Each geometric polygon as `[front polygon, back polygon]`, `u32::MAX` where the face has
    /// none (a black back face, or a face a coincident one hides).
    pub geometry: Vec<[u32; 2]>,
    /// Each geometric polygon's hidden faces (front, back): rays from that side pass it.
    pub geometry_hidden: Vec<[bool; 2]>,
    /// Each geometric polygon's corners and front normal.
    pub geometry_shape: Vec<([DVec3; 4], DVec3)>,
    /// The scene's bounding-box diagonal (m): every relative size of patch and element refers
    /// to it.
    pub diagonal: f64,
    /// Where the scene's detail is, when small in it: the hierarchy's sizes and threshold
    /// refer to it ([`crate::scope`]).
    pub scope: crate::scope::Scope,
    /// Triangle pairs merged into quads.
    pub merged_quads: usize,
    /// The solve's seed ([`crate::Settings::seed`]), mixed into every element's random numbers.
    pub seed: u64,
    /// Geometric polygons a directional light reaches somewhere, given patches as fine as
    /// their elements ([`sunlit`]).
    pub sunlit_polygons: usize,
    /// Where faces were cut ([`Scene::cut_edges`]): the display shares no vertex along them.
    pub cut_edges: std::collections::HashSet<[[i64; 3]; 2]>,
}

/// Sizes of the mesh, relative to the scene's bounding-box diagonal.
#[derive(Clone, Copy, Debug)]
pub struct MeshSizes {
    pub patch: f64,
    pub element: f64,
}

impl MeshSizes {
    /// One patch and one element per polygon: the hierarchy's starting mesh, which links
    /// subdivide as they need.
    pub const COARSEST: MeshSizes = MeshSizes { patch: 1.0, element: 1.0 };
}

impl Mesh {
    /// Builds polygons, patches and level-0 elements for `scene`.
    pub fn build(scene: &Scene, sizes: MeshSizes) -> Mesh {
        let diagonal = (scene.diagonal() as f64).max(1e-30);
        let patch_len = sizes.patch * diagonal;
        let element_len = sizes.element.min(sizes.patch) * diagonal;
        let geometric = merge_triangles(scene);
        let merged_quads = geometric.iter().filter(|g| g.triangles[1] != u32::MAX).count();
        let mut mesh = Mesh {
            polygons: Vec::new(),
            patches: Vec::new(),
            elements: Vec::new(),
            triangle_polygons: vec![[u32::MAX; 2]; scene.triangles.len()],
            triangle_partner: (0..scene.triangles.len() as u32).collect(),
            geometry: Vec::with_capacity(geometric.len()),
            geometry_hidden: Vec::with_capacity(geometric.len()),
            geometry_shape: Vec::with_capacity(geometric.len()),
            diagonal,
            scope: crate::scope::Scope::of(scene),
            merged_quads,
            seed: 0,
            sunlit_polygons: 0,
            cut_edges: scene.cut_edges.clone(),
        };
        // Only where patches are coarser than elements (patch and element) do sunlit polygons
        // need finer ones; the hierarchy starts from one patch a polygon and links as it needs.
        let sunlit = if patch_len > element_len { sunlit(scene, &geometric, element_len) } else { vec![false; geometric.len()] };
        mesh.sunlit_polygons = sunlit.iter().filter(|&&s| s).count();
        for (gi, g) in geometric.iter().enumerate() {
            let tri = &scene.triangles[g.triangles[0] as usize];
            let surface = tri.surface;
            let material = scene.material_of(tri);
            let (reflectance, transmittance) = match material.kind {
                MaterialKind::Translucent { transmission, color } => (material.base_color * (1.0 - transmission), color * transmission),
                k if k.is_specular() => (Vec3::ZERO, Vec3::ZERO),
                _ => (material.base_color, Vec3::ZERO),
            };
            let [c0, c1, c2, c3] = g.corners;
            let front_normal = (c1 - c0).cross(c2 - c0).normalize();
            let lu = (c1 - c0).length().max((c2 - c3).length());
            let lv = (c3 - c0).length().max((c2 - c1).length());
            let patch_len = if sunlit[gi] { element_len } else { patch_len };
            let nu = ((lu / patch_len).ceil() as u32).clamp(1, 4096);
            let nv = ((lv / patch_len).ceil() as u32).clamp(1, 4096);
            let mu = ((lu / nu as f64 / element_len).ceil() as u32).clamp(1, 4096);
            let mv = ((lv / nv as f64 / element_len).ceil() as u32).clamp(1, 4096);
            // The faces that take light: the front, and the back of a two-faced material; of
            // those, the ones a coincident face does not hide (merged triangles agree on it).
            let faces: Vec<Face> = [Face::Front, Face::Back].into_iter().filter(|&f| (f == Face::Front || material.two_faced()) && tri.shows(f)).collect();
            let first = mesh.polygons.len() as u32;
            mesh.geometry.push(match faces.as_slice() {
                [Face::Front, Face::Back] => [first, first + 1],
                [Face::Front] => [first, u32::MAX],
                [Face::Back] => [u32::MAX, first],
                _ => [u32::MAX, u32::MAX],
            });
            mesh.geometry_hidden.push(tri.hidden);
            mesh.geometry_shape.push((g.corners, front_normal));
            for &face in &faces {
                let emission = if face == Face::Front { material.emission * std::f32::consts::PI } else { Vec3::ZERO };
                let normal = if face == Face::Front { front_normal } else { -front_normal };
                let poly_index = mesh.polygons.len() as u32;
                let mut poly = Polygon {
                    corners: g.corners,
                    normal,
                    face,
                    surface,
                    triangles: g.triangles,
                    reflectance,
                    transmittance,
                    emission,
                    specular: material.kind.is_specular(),
                    area: 0.0,
                    patches_uv: [nu, nv],
                    elements_per_patch: [mu, mv],
                    first_patch: mesh.patches.len() as u32,
                    first_element: mesh.elements.len() as u32,
                };
                poly.area = poly.rect_area(0.0, 0.0, 1.0, 1.0);
                mesh.add_patches_and_elements(scene, &poly, poly_index);
                for &t in g.triangles.iter().filter(|&&t| t != u32::MAX) {
                    mesh.triangle_polygons[t as usize][(face == Face::Back) as usize] = poly_index;
                }
                mesh.polygons.push(poly);
            }
            if g.triangles[1] != u32::MAX {
                mesh.triangle_partner[g.triangles[0] as usize] = g.triangles[1];
                mesh.triangle_partner[g.triangles[1] as usize] = g.triangles[0];
            }
        }
        mesh
    }

    fn add_patches_and_elements(&mut self, scene: &Scene, poly: &Polygon, poly_index: u32) {
        let [nu, nv] = poly.patches_uv;
        let [mu, mv] = poly.elements_per_patch;
        let [gu, gv] = poly.element_grid();
        let [lu, lv] = poly.lattice();
        let step = 1u32 << MAX_LEVEL;
        for pv in 0..nv {
            for pu in 0..nu {
                let rect = [pu * mu * step, pv * mv * step, (pu + 1) * mu * step, (pv + 1) * mv * step];
                let (u0, v0, u1, v1) = (rect[0] as f64 / lu as f64, rect[1] as f64 / lv as f64, rect[2] as f64 / lu as f64, rect[3] as f64 / lv as f64);
                let corners = [poly.point(u0, v0), poly.point(u1, v0), poly.point(u1, v1), poly.point(u0, v1)];
                self.patches.push(Patch {
                    polygon: poly_index,
                    rect,
                    area: poly.rect_area(u0, v0, u1, v1),
                    corners,
                    center: poly.point(0.5 * (u0 + u1), 0.5 * (v0 + v1)),
                });
            }
        }
        for ev in 0..gv {
            for eu in 0..gu {
                let patch = poly.first_patch + (ev / mv) * nu + eu / mu;
                let rect = [eu * step, ev * step, (eu + 1) * step, (ev + 1) * step];
                let (reflectance, emission) = element_inputs(scene, poly, rect);
                self.elements.push(Element { polygon: poly_index, patch, rect, level: 0, children: None, area: rect_area(poly, rect), reflectance, emission });
            }
        }
    }

    /// Splits leaf `e` into four children and returns the index of the first.
    pub fn subdivide(&mut self, scene: &Scene, e: u32) -> u32 {
        let parent = self.elements[e as usize].clone();
        debug_assert!(parent.children.is_none() && parent.level < MAX_LEVEL);
        let [u0, v0, u1, v1] = parent.rect;
        let (um, vm) = ((u0 + u1) / 2, (v0 + v1) / 2);
        let first = self.elements.len() as u32;
        let poly = &self.polygons[parent.polygon as usize];
        let children: Vec<Element> = [[u0, v0, um, vm], [um, v0, u1, vm], [u0, vm, um, v1], [um, vm, u1, v1]]
            .into_iter()
            .map(|rect| {
                let (reflectance, emission) = element_inputs(scene, poly, rect);
                Element { rect, level: parent.level + 1, children: None, area: rect_area(poly, rect), reflectance, emission, ..parent.clone() }
            })
            .collect();
        self.elements.extend(children);
        self.elements[e as usize].children = Some(first);
        first
    }

    /// The polygon of the other face of `polygon`'s surface, where both faces receive light.
    pub fn other_face(&self, polygon: u32) -> Option<u32> {
        let p = &self.polygons[polygon as usize];
        let [a, b] = self.triangle_polygons[p.triangles[0] as usize];
        let other = if a == polygon { b } else { a };
        (other != u32::MAX).then_some(other)
    }

    /// The element of `polygon` over lattice rectangle `rect`: the one with that rectangle, or
    /// the leaf that holds it where the quadtree stops short (a twin face split less far).
    pub fn element_over(&self, polygon: u32, rect: [u32; 4]) -> u32 {
        let poly = &self.polygons[polygon as usize];
        let [gu, gv] = poly.element_grid();
        let (iu, iv) = ((rect[0] + rect[2]) / 2, (rect[1] + rect[3]) / 2);
        let top = (iv >> MAX_LEVEL).min(gv - 1) * gu + (iu >> MAX_LEVEL).min(gu - 1);
        let mut e = poly.first_element + top;
        while self.elements[e as usize].rect != rect {
            let Some(first) = self.elements[e as usize].children else { break };
            let [u0, v0, u1, v1] = self.elements[e as usize].rect;
            e = first + (iu >= (u0 + u1) / 2) as u32 + 2 * (iv >= (v0 + v1) / 2) as u32;
        }
        e
    }

    /// The leaf elements, in index order.
    pub fn leaves(&self) -> Vec<u32> {
        (0..self.elements.len() as u32).filter(|&e| self.elements[e as usize].children.is_none()).collect()
    }

    /// The polygon that input triangle `triangle` belongs to on the side of `face`, or `None`
    /// where that side has none (a black back face).
    pub fn polygon_of(&self, triangle: u32, face: Face) -> Option<u32> {
        let poly = self.triangle_polygons[triangle as usize][(face == Face::Back) as usize];
        (poly != u32::MAX).then_some(poly)
    }

    /// The rectangle of an element or patch in (u, v) parameters.
    pub fn uv_rect(&self, polygon: u32, rect: [u32; 4]) -> [f64; 4] {
        let [lu, lv] = self.polygons[polygon as usize].lattice();
        [rect[0] as f64 / lu as f64, rect[1] as f64 / lv as f64, rect[2] as f64 / lu as f64, rect[3] as f64 / lv as f64]
    }

    /// The leaf element of `polygon` containing parameters `uv`.
    pub fn leaf_at(&self, polygon: u32, uv: DVec2) -> u32 {
        let poly = &self.polygons[polygon as usize];
        let [gu, gv] = poly.element_grid();
        let [lu, lv] = poly.lattice();
        let iu = ((uv.x * lu as f64) as i64).clamp(0, lu as i64 - 1) as u32;
        let iv = ((uv.y * lv as f64) as i64).clamp(0, lv as i64 - 1) as u32;
        let top = (iv >> MAX_LEVEL).min(gv - 1) * gu + (iu >> MAX_LEVEL).min(gu - 1);
        let mut e = poly.first_element + top;
        while let Some(first) = self.elements[e as usize].children {
            let [u0, v0, u1, v1] = self.elements[e as usize].rect;
            let quadrant = (iu >= (u0 + u1) / 2) as u32 + 2 * (iv >= (v0 + v1) / 2) as u32;
            e = first + quadrant;
        }
        e
    }

    /// The leaf containing the lattice point (iu, iv) of `polygon`, if it lies inside.
    pub fn leaf_at_lattice(&self, polygon: u32, iu: i64, iv: i64) -> Option<u32> {
        let [lu, lv] = self.polygons[polygon as usize].lattice();
        if iu < 0 || iv < 0 || iu >= lu as i64 || iv >= lv as i64 {
            return None;
        }
        Some(self.leaf_at(polygon, DVec2::new((iu as f64 + 0.5) / lu as f64, (iv as f64 + 0.5) / lv as f64)))
    }

    /// The world-space point of lattice coordinates (iu, iv) of `polygon`.
    pub fn lattice_point(&self, polygon: u32, iu: u32, iv: u32) -> DVec3 {
        let poly = &self.polygons[polygon as usize];
        let [lu, lv] = poly.lattice();
        poly.point(iu as f64 / lu as f64, iv as f64 / lv as f64)
    }

    /// The corners of a lattice rectangle of `polygon`.
    pub fn rect_corners(&self, polygon: u32, rect: [u32; 4]) -> [DVec3; 4] {
        let [u0, v0, u1, v1] = rect;
        [self.lattice_point(polygon, u0, v0), self.lattice_point(polygon, u1, v0), self.lattice_point(polygon, u1, v1), self.lattice_point(polygon, u0, v1)]
    }
}

/// Per geometric polygon, whether a directional light reaches a face of it that takes light
/// (the front, or the back of a two-faced material) somewhere: at the centres of a grid of its
/// starting elements' size (at most 64 x 64), a ray to the sun gets through (panes pass it).
/// Those polygons' patches are as fine as their elements. A sun's patch through a window is
/// large and sharp-edged, and a source patch coarser than its edge spreads its light as if
/// uniform (measured on scenes/sunlit-room.glb: 9.9% on 4x4 blocks against Mitsuba with the
/// preset's 0.1 patches, the wall beside the patch 2.5 times too bright; 4.2% with patches as
/// fine as the elements). Polygons that only face the sun, in the shade of the room, need
/// none: refining every one of them (every face of a double-sided room faces it) made a
/// 2,300-triangle room's form factors take 271 s. Points and spots are not refined so: their
/// light varies smoothly but for shadows (the Cornell box with both: 2.4% at the preset's
/// patches).
fn sunlit(scene: &Scene, geometric: &[GeometricPolygon], element_len: f64) -> Vec<bool> {
    let suns: Vec<DVec3> = scene.lights.iter().filter(|l| l.kind == radray_scene::LightKind::Directional).map(|l| -l.direction.as_dvec3().normalize()).collect();
    if suns.is_empty() {
        return vec![false; geometric.len()];
    }
    let accel = crate::accel_for(scene);
    let panes = crate::extended::windows::panes(scene, &crate::extended::ExtendedSettings::default());
    let far = 4.0 * scene.diagonal() as f64;
    let eps = 1e-6 * scene.diagonal() as f64;
    use rayon::prelude::*;
    geometric
        .par_iter()
        .map(|g| {
            let tri = &scene.triangles[g.triangles[0] as usize];
            let material = scene.material_of(tri);
            if material.kind.is_specular() {
                return false;
            }
            let [c0, c1, c2, c3] = g.corners;
            let normal = (c1 - c0).cross(c2 - c0).normalize_or_zero();
            let (lu, lv) = ((c1 - c0).length().max((c2 - c3).length()), (c3 - c0).length().max((c2 - c1).length()));
            let (nu, nv) = (((lu / element_len).ceil() as usize).clamp(1, 64), ((lv / element_len).ceil() as usize).clamp(1, 64));
            let own = g.triangles;
            suns.iter().any(|&towards| {
                let c = normal.dot(towards);
                let side = if c > 0.0 && tri.shows(Face::Front) {
                    normal
                } else if c < 0.0 && material.two_faced() && tri.shows(Face::Back) {
                    -normal
                } else {
                    return false;
                };
                (0..nu * nv).any(|k| {
                    let (u, v) = (((k % nu) as f64 + 0.5) / nu as f64, ((k / nu) as f64 + 0.5) / nv as f64);
                    let p = (c0 * (1.0 - u) + c1 * u) * (1.0 - v) + (c3 * (1.0 - u) + c2 * u) * v + side * eps;
                    let through = accel.transmittance_off_surface(p.as_vec3(), (p + towards * far).as_vec3(), |t, d| if own.contains(&t) { 1.0 } else { crate::visibility::pane_pass(&accel, &panes, t, d) });
                    through > 0.0
                })
            })
        })
        .collect()
}

/// The input triangle of a polygon made of `triangles` that holds point `p` (the one `p` is
/// most inside of), and `p`'s barycentric weights of its vertices 1 and 2.
pub fn locate(scene: &Scene, triangles: [u32; 2], p: DVec3) -> Option<(u32, Vec2)> {
    let mut best: Option<(f64, u32, Vec2)> = None;
    for &t in triangles.iter().filter(|&&t| t != u32::MAX) {
        let [a, b, c] = scene.triangles[t as usize].positions.map(|q| q.as_dvec3());
        let (e1, e2, d) = (b - a, c - a, p - a);
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let det = d11 * d22 - d12 * d12;
        if det <= 0.0 {
            continue;
        }
        let wb = (d22 * d.dot(e1) - d12 * d.dot(e2)) / det;
        let wc = (d11 * d.dot(e2) - d12 * d.dot(e1)) / det;
        let inside = (1.0 - wb - wc).min(wb).min(wc);
        if best.is_none_or(|(score, _, _)| inside > score) {
            best = Some((inside, t, Vec2::new(wb as f32, wc as f32)));
        }
    }
    best.map(|(_, t, b)| (t, b))
}

/// The mean diffuse reflectance and emitted radiosity of a lattice rectangle: the face's, times
/// the mean over a grid of points of what varies over the surface (base-colour and emissive
/// textures, vertex colours), with the points an alpha mask cuts away counted as black, so that
/// the element's radiosity is its mean over its whole area, holes included. A grid of 4x4
/// points, 8x8 where a mask cuts.
fn element_inputs(scene: &Scene, poly: &Polygon, rect: [u32; 4]) -> (Vec3, Vec3) {
    let tris = poly.triangles.map(|t| scene.triangles.get(t as usize));
    if !tris.iter().flatten().any(|t| scene.varies_over(t)) {
        return (poly.reflectance, poly.emission);
    }
    let masked = tris.iter().flatten().any(|t| scene.material_of(t).is_masked());
    let n = if masked { 8 } else { 4 };
    let [lu, lv] = poly.lattice();
    let (u0, v0) = (rect[0] as f64 / lu as f64, rect[1] as f64 / lv as f64);
    let (du, dv) = ((rect[2] - rect[0]) as f64 / lu as f64, (rect[3] - rect[1]) as f64 / lv as f64);
    let (mut reflected, mut emitted, mut weight) = (Vec3::ZERO, Vec3::ZERO, 0.0f64);
    for j in 0..n {
        for i in 0..n {
            let (u, v) = (u0 + du * (i as f64 + 0.5) / n as f64, v0 + dv * (j as f64 + 0.5) / n as f64);
            let Some((t, b)) = locate(scene, poly.triangles, poly.point(u, v)) else { continue };
            let w = poly.jacobian(u, v);
            weight += w;
            let tri = &scene.triangles[t as usize];
            if scene.present_at(tri, b) {
                reflected += scene.base_color_detail(tri, b) * w as f32;
                emitted += scene.emission_detail(tri, b) * w as f32;
            }
        }
    }
    if weight > 0.0 {
        let w = weight as f32;
        ((poly.reflectance * reflected / w).min(Vec3::ONE), poly.emission * emitted / w)
    } else {
        (poly.reflectance, poly.emission)
    }
}

fn rect_area(poly: &Polygon, rect: [u32; 4]) -> f64 {
    let [lu, lv] = poly.lattice();
    poly.rect_area(rect[0] as f64 / lu as f64, rect[1] as f64 / lv as f64, rect[2] as f64 / lu as f64, rect[3] as f64 / lv as f64)
}

/// A planar polygon of the input before faces are split: corners and source triangles.
struct GeometricPolygon {
    corners: [DVec3; 4],
    triangles: [u32; 2],
}

/// Merges pairs of triangles of one surface that share their longest edge, lie in one plane and
/// form a convex quad (as exporters split quads); every other triangle stays a triangle.
fn merge_triangles(scene: &Scene) -> Vec<GeometricPolygon> {
    let tris: Vec<[DVec3; 3]> = scene.triangles.iter().map(|t| t.positions.map(|p| p.as_dvec3())).collect();
    let keys = scene.vertex_keys();
    let key = |p: DVec3| keys.key(p);
    let longest_edge = |t: &[DVec3; 3]| (0..3).max_by(|&a, &b| (t[(a + 1) % 3] - t[a]).length_squared().total_cmp(&(t[(b + 1) % 3] - t[b]).length_squared())).unwrap();
    // Directed longest edge -> triangle.
    let mut by_edge: HashMap<([i64; 3], [i64; 3]), u32> = HashMap::new();
    for (i, t) in tris.iter().enumerate() {
        let e = longest_edge(t);
        by_edge.insert((key(t[e]), key(t[(e + 1) % 3])), i as u32);
    }
    let mut used = vec![false; tris.len()];
    let mut out = Vec::with_capacity(tris.len());
    for (i, t) in tris.iter().enumerate() {
        if used[i] {
            continue;
        }
        used[i] = true;
        let e = longest_edge(t);
        let (a, b) = (t[e], t[(e + 1) % 3]);
        let c = t[(e + 2) % 3];
        let partner = by_edge.get(&(key(b), key(a))).copied().filter(|&j| {
            let j = j as usize;
            // Never across a cut (a pierced face's, or a floor's along a wall's foot): the
            // two sides are lit apart.
            let cut = scene.cut_edges.contains(&radray_scene::edge_key(key(a), key(b)));
            !cut && !used[j] && scene.triangles[j].surface == scene.triangles[i].surface && scene.triangles[j].hidden == scene.triangles[i].hidden
        });
        if let Some(j) = partner {
            let u = &tris[j as usize];
            let ej = longest_edge(u);
            let d = u[(ej + 2) % 3];
            // Quad b, c, a, d counter-clockwise: the shared edge a-b is its diagonal.
            let quad = [b, c, a, d];
            if is_planar_convex(&quad) {
                used[j as usize] = true;
                out.push(GeometricPolygon { corners: quad, triangles: [i as u32, j] });
                continue;
            }
        }
        out.push(GeometricPolygon { corners: [t[0], t[1], t[2], t[2]], triangles: [i as u32, u32::MAX] });
    }
    out
}

fn is_planar_convex(q: &[DVec3; 4]) -> bool {
    let n = (q[2] - q[0]).cross(q[3] - q[1]);
    let scale = (q[2] - q[0]).length() * (q[3] - q[1]).length();
    if !(n.length() > 1e-12 * scale) {
        return false;
    }
    let n = n.normalize();
    let size = (q[2] - q[0]).length().max((q[3] - q[1]).length());
    for k in 0..4 {
        let edge = q[(k + 1) % 4] - q[k];
        let next = q[(k + 2) % 4] - q[(k + 1) % 4];
        if edge.cross(next).dot(n) <= 1e-9 * edge.length() * next.length() {
            return false;
        }
        if (q[k] - q[0]).dot(n).abs() > 1e-6 * size {
            return false;
        }
    }
    true
}
