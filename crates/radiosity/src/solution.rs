//! The view-independent result of pass one, [`RadiositySolution`], and the narrow query pass
//! two reads it by: [`RadiositySolution::surface`], what the solution holds where a ray meets a
//! surface. Saved solutions are encoded and rebuilt here (the format is [`crate::persist`]'s).

use glam::{DVec2, DVec3, Vec3};
use radray_scene::{Face, Scene};

use crate::mesh::{Mesh, MeshSizes};
use crate::patch_element::replay_splits;
use crate::{display, persist, Error, Stats};

/// The most elements a loaded solution may have (a damaged or hostile file must not exhaust
/// memory; a real one of a million-triangle scene has a few million).
const MAX_LOADED_ELEMENTS: usize = 100_000_000;

/// The view-independent result of pass one: what pass two and the reports read.
#[derive(Clone, Debug)]
pub struct RadiositySolution {
    pub(crate) mesh: Mesh,
    /// Leaf element ids.
    pub(crate) leaves: Vec<u32>,
    /// Radiosity (W/m^2) per element id; meaningful for leaves.
    pub(crate) radiosity: Vec<Vec3>,
    /// Irradiance (W/m^2) per element id; meaningful for leaves.
    pub(crate) irradiance: Vec<Vec3>,
    /// Display values at each leaf's corners `[c00, c10, c11, c01]`, per element id.
    pub(crate) corners: Vec<[Vec3; 4]>,
    /// The share of the irradiance straight from the emitters (through form factors or links
    /// alone), per element id; meaningful for leaves.
    pub(crate) direct: Vec<Vec3>,
    /// Display values of the rest, the indirect irradiance `irradiance - direct`, at each leaf's
    /// corners, per element id: what a final gather adds its per-pixel direct light to.
    pub(crate) indirect_corners: Vec<[Vec3; 4]>,
    /// The elements adaptive subdivision split, in order (with the sizes, they rebuild the mesh).
    pub(crate) splits: Vec<u32>,
    pub(crate) sizes: MeshSizes,
    /// What solving cost and found.
    pub stats: Stats,
}

/// What the solution holds at one point of a surface: what a ray hit needs.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    /// The leaf element there.
    pub element: u32,
    /// The planar polygon (one face of it) the point is on.
    pub polygon: u32,
    /// Its radiosity (W/m^2): interpolated from vertex values, or the element's own.
    pub radiosity: Vec3,
    /// The element's mean diffuse reflectance (a texture's mean over the element).
    pub reflectance: Vec3,
    /// The polygon's diffuse reflectance before textures (the material's base colour factor).
    pub base_reflectance: Vec3,
    /// The element's emitted radiosity (W/m^2).
    pub emission: Vec3,
    /// The irradiance (W/m^2) that did not come straight from an emitter (interpolated like
    /// `radiosity`), so that `emission + reflectance * (direct + indirect)` is the radiosity for
    /// a direct irradiance computed per pixel; `None` on translucent faces, whose radiosity also
    /// holds light transmitted from the other side.
    pub indirect: Option<Vec3>,
}

impl RadiositySolution {
    /// The solution at `point` on input triangle `triangle`, seen from the side of its `face`;
    /// `None` for a black back face. `smooth` interpolates vertex values, else the element's own.
    pub fn surface(&self, triangle: u32, point: Vec3, face: Face, smooth: bool) -> Option<SurfacePoint> {
        let poly = self.mesh.polygon_of(triangle, face)?;
        Some(self.at_uv(poly, self.mesh.polygons[poly as usize].uv_of(point.as_dvec3()), smooth))
    }

    /// The polygon that `face` of input triangle `triangle` belongs to, `None` for a black back
    /// face: two hits on one polygon see one smooth surface.
    pub fn polygon_of(&self, triangle: u32, face: Face) -> Option<u32> {
        self.mesh.polygon_of(triangle, face)
    }

    /// The solution at parameters `uv` of polygon `poly`.
    pub fn at_uv(&self, poly: u32, uv: DVec2, smooth: bool) -> SurfacePoint {
        let e = self.mesh.leaf_at(poly, uv);
        let el = &self.mesh.elements[e as usize];
        let polygon = &self.mesh.polygons[poly as usize];
        let translucent = polygon.transmittance.max_element() > 0.0;
        let indirect = (!translucent).then(|| (self.irradiance[e as usize] - self.direct[e as usize]).max(Vec3::ZERO));
        let base = SurfacePoint { element: e, polygon: poly, radiosity: self.radiosity[e as usize], reflectance: el.reflectance, base_reflectance: polygon.reflectance, emission: el.emission, indirect };
        if !smooth {
            return base;
        }
        let [u0, v0, u1, v1] = self.mesh.uv_rect(poly, el.rect);
        let s = (((uv.x - u0) / (u1 - u0)) as f32).clamp(0.0, 1.0);
        let t = (((uv.y - v0) / (v1 - v0)) as f32).clamp(0.0, 1.0);
        let bilinear = |[c00, c10, c11, c01]: [Vec3; 4]| (c00 * (1.0 - s) + c10 * s) * (1.0 - t) + (c01 * (1.0 - s) + c11 * s) * t;
        SurfacePoint { radiosity: bilinear(self.corners[e as usize]), indirect: indirect.map(|_| bilinear(self.indirect_corners[e as usize])), ..base }
    }

    /// The mesh the solution lives on (for reports, tests and benchmarks; pass two reads the
    /// solution only through [`RadiositySolution::surface`]).
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Leaf element ids, in the order of saved per-leaf values.
    pub fn leaves(&self) -> &[u32] {
        &self.leaves
    }

    /// Radiosity per element id (meaningful for leaves).
    pub fn radiosity(&self) -> &[Vec3] {
        &self.radiosity
    }

    /// Irradiance per element id (meaningful for leaves).
    pub fn irradiance(&self) -> &[Vec3] {
        &self.irradiance
    }

    /// Display values at each leaf's corners `[c00, c10, c11, c01]`, per element id.
    pub fn corners(&self) -> &[[Vec3; 4]] {
        &self.corners
    }

    /// Irradiance straight from the emitters per element id (meaningful for leaves).
    pub fn direct_irradiance(&self) -> &[Vec3] {
        &self.direct
    }

    /// The mesh sizes the solution was made with.
    pub fn sizes(&self) -> MeshSizes {
        self.sizes
    }

    /// Encodes the solution for `radray solve -o` (see [`persist`]).
    pub fn to_bytes(&self, scene: &Scene) -> Vec<u8> {
        self.encode(scene, 0)
    }

    /// Encodes the solution tied to the `settings` it was solved with: what a checkpoint holds
    /// once its solve has finished, so that a run stopped later (in pass two) renders it
    /// without solving again.
    pub fn to_bytes_with_settings(&self, scene: &Scene, settings: &crate::Settings) -> Vec<u8> {
        self.encode(scene, persist::settings_fingerprint(settings))
    }

    fn encode(&self, scene: &Scene, settings_fingerprint: u64) -> Vec<u8> {
        persist::encode(&persist::Saved {
            checkpoint: None,
            scene_fingerprint: persist::scene_fingerprint(scene),
            settings_fingerprint,
            patch_size: self.sizes.patch,
            element_size: self.sizes.element,
            splits: self.splits.clone(),
            radiosity: self.leaves.iter().map(|&e| self.radiosity[e as usize].as_dvec3()).collect(),
            irradiance: self.leaves.iter().map(|&e| self.irradiance[e as usize].as_dvec3()).collect(),
            direct: self.leaves.iter().map(|&e| self.direct[e as usize].as_dvec3()).collect(),
            strategy: self.stats.strategy.clone(),
        })
    }

    /// Rebuilds a saved solution for `scene`, without solving: the mesh is rebuilt from the saved
    /// sizes and splits, and the values placed on its leaves.
    pub fn from_bytes(scene: &Scene, bytes: &[u8]) -> Result<RadiositySolution, Error> {
        let saved = persist::decode(bytes)?;
        if saved.checkpoint.is_some() {
            return Err(Error::BadFile("this is a solver checkpoint, not a finished solution; resume it with --checkpoint".into()));
        }
        if saved.scene_fingerprint != persist::scene_fingerprint(scene) {
            return Err(Error::BadFile("the solution was made for a different scene (or the scene changed since)".into()));
        }
        let sizes = MeshSizes { patch: saved.patch_size, element: saved.element_size };
        // Loading computes no form factors, so the dense matrix's bound does not apply (a
        // hierarchical solution of a large scene exceeds it); the split count is still bounded
        // by the file, and each split is checked.
        let mut mesh = Mesh::build(scene, sizes);
        if mesh.elements.len() + 4 * saved.splits.len() > MAX_LOADED_ELEMENTS {
            return Err(Error::TooLarge(format!("the solution's mesh would have over {MAX_LOADED_ELEMENTS} elements")));
        }
        replay_splits(scene, &mut mesh, &saved.splits, false)?;
        let leaves = mesh.leaves();
        if saved.radiosity.len() != leaves.len() {
            return Err(Error::BadFile(format!("the solution holds {} elements but the rebuilt mesh has {}", saved.radiosity.len(), leaves.len())));
        }
        // Finite f64 values beyond f32's range would become infinities in the solution.
        if saved.radiosity.iter().chain(&saved.irradiance).chain(&saved.direct).any(|v| v.min_element() < 0.0 || v.max_element() > f32::MAX as f64) {
            return Err(Error::BadFile("radiosity in the file is negative or out of range".into()));
        }
        let stats = Stats { polygons: mesh.polygons.len(), patches: mesh.patches.len(), elements: leaves.len(), merged_quads: mesh.merged_quads, converged: true, strategy: saved.strategy, ..Stats::default() };
        Ok(assemble(mesh, leaves, Values { radiosity: &saved.radiosity, irradiance: &saved.irradiance, direct: &saved.direct }, saved.splits, sizes, stats))
    }
}

/// Per-leaf values, in leaf order.
pub(crate) struct Values<'a> {
    pub radiosity: &'a [DVec3],
    pub irradiance: &'a [DVec3],
    pub direct: &'a [DVec3],
}

/// A solution from per-leaf values: display corners computed, values placed by element id.
pub(crate) fn assemble(mesh: Mesh, leaves: Vec<u32>, values: Values, splits: Vec<u32>, sizes: MeshSizes, stats: Stats) -> RadiositySolution {
    // Display values come from the f32 values the solution keeps, so a solution saved and loaded
    // again displays bit-identically.
    let kept = |v: &[DVec3]| -> Vec<DVec3> { v.iter().map(|v| v.as_vec3().as_dvec3()).collect() };
    let corners_leaf = display::corner_values(&mesh, &leaves, &kept(values.radiosity));
    let indirect: Vec<DVec3> = values.irradiance.iter().zip(values.direct).map(|(h, d)| (h.as_vec3() - d.as_vec3()).max(Vec3::ZERO).as_dvec3()).collect();
    let indirect_leaf = display::corner_values(&mesh, &leaves, &indirect);
    let n = mesh.elements.len();
    let mut b = vec![Vec3::ZERO; n];
    let mut h = vec![Vec3::ZERO; n];
    let mut direct = vec![Vec3::ZERO; n];
    let mut corners = vec![[Vec3::ZERO; 4]; n];
    let mut indirect_corners = vec![[Vec3::ZERO; 4]; n];
    for (k, &e) in leaves.iter().enumerate() {
        b[e as usize] = values.radiosity[k].as_vec3();
        h[e as usize] = values.irradiance[k].as_vec3();
        direct[e as usize] = values.direct[k].as_vec3();
        corners[e as usize] = corners_leaf[k];
        indirect_corners[e as usize] = indirect_leaf[k];
    }
    RadiositySolution { mesh, leaves, radiosity: b, irradiance: h, corners, direct, indirect_corners, splits, sizes, stats }
}
