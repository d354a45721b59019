//! radray-scene: glTF 2.0 in, a validated [`Scene`] out.
//!
//! This is the only crate that reads scene files. Input is read in two stages, as pbrt does:
//! the raw glTF document (the `gltf` crate), then a validated [`Scene`] of world-space
//! [`Triangle`]s, named [`Surface`]s, typed [`Material`]s and an optional [`Camera`], built by
//! [`load`] / [`load_slice`], which report what they ignored as [`Scene::warnings`]. Every error
//! is an [`Error`] that names the file and the glTF object at fault. The meanings of glTF fields
//! are those of the scene contract, `../shared/SCENES.md`.

mod accessor;
mod animation;
mod camera;
mod diagnose;
mod error;
mod geometry;
mod inputs;
mod light;
mod load;
mod material;
mod texture;

pub use animation::{CameraAnimation, Interpolation};
pub use camera::Camera;
pub use error::{Error, ErrorKind};
pub use geometry::SHEET_TOLERANCE;
pub use inputs::Cutouts;
pub use light::{Light, LightKind, LightUnits};
pub use load::{load, load_slice};
pub use material::{AlphaMode, Material, MaterialKind};
pub use texture::{Texture, UvTransform};

use glam::{Vec2, Vec3, Vec4};

/// Which face of a surface: the front is the one its counter-clockwise winding faces
/// (../shared/SCENES.md, "sides").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Face {
    Front,
    Back,
}

/// One world-space triangle of the scene, counter-clockwise seen from its front face.
#[derive(Clone, Copy, Debug)]
pub struct Triangle {
    pub positions: [Vec3; 3],
    /// Texture coordinates of the base-colour texture (its `texCoord` set, its transform applied),
    /// where the material has one.
    pub uvs: Option<[Vec2; 3]>,
    /// Texture coordinates of the emissive texture, likewise.
    pub emissive_uvs: Option<[Vec2; 3]>,
    /// Linear vertex colours (`COLOR_0`; alpha 1 for a VEC3 accessor), where the primitive has
    /// them: they multiply the base colour and its alpha.
    pub colors: Option<[Vec4; 3]>,
    /// World-space unit shading normals at the corners (glTF NORMAL), on specular surfaces
    /// whose file gives them; each on the front's side of the triangle.
    pub normals: Option<[Vec3; 3]>,
    /// Index into [`Scene::surfaces`].
    pub surface: u32,
    /// Whether its front (0) and back (1) face are hidden: the other face of a sheet of
    /// coincident triangles shows there (../shared/SCENES.md, "sides"). A ray from a hidden side
    /// passes the triangle, and pass one gives that face no polygon.
    pub hidden: [bool; 2],
}

impl Triangle {
    /// Whether face `face` takes part in the scene: not hidden by a coincident face.
    pub fn shows(&self, face: Face) -> bool {
        !self.hidden[(face == Face::Back) as usize]
    }

    /// The unnormalised geometric normal (its length is twice the area).
    pub fn cross(&self) -> Vec3 {
        let [a, b, c] = self.positions;
        (b - a).cross(c - a)
    }

    /// The unit shading normal at barycentric (b1, b2), turned to the side of `facing` (the
    /// geometric normal of the face a ray met); `facing` itself where the triangle has none.
    pub fn shading_normal(&self, barycentric: Vec2, facing: Vec3) -> Vec3 {
        let Some([n0, n1, n2]) = self.normals else { return facing };
        let n = (n0 * (1.0 - barycentric.x - barycentric.y) + n1 * barycentric.x + n2 * barycentric.y).normalize_or_zero();
        if n == Vec3::ZERO {
            return facing;
        }
        if n.dot(self.cross()) * facing.dot(self.cross()) < 0.0 {
            -n
        } else {
            n
        }
    }
}

/// A named piece of geometry with one material: one primitive of one mesh placed by one node.
#[derive(Clone, Debug)]
pub struct Surface {
    /// The glTF node's name, else the mesh's, else a path such as `nodes[4]`.
    pub name: String,
    /// Where it came from, for messages: `nodes[4] (meshes[2].primitives[0])`.
    pub location: String,
    /// Index into [`Scene::materials`].
    pub material: u32,
}

/// A validated scene: what every later stage reads.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// The file it came from (or a name given to [`load_slice`]).
    pub source: String,
    pub triangles: Vec<Triangle>,
    pub surfaces: Vec<Surface>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    /// Every perspective camera of the default scene, in traversal order; the first is the view.
    pub cameras: Vec<Camera>,
    /// The punctual lights (`KHR_lights_punctual`) placed by the default scene's nodes.
    pub lights: Vec<Light>,
    /// What was ignored or changed while loading, one line each, in the order found.
    pub warnings: Vec<String>,
    /// The file's `asset.generator`, where it names one.
    pub generator: Option<String>,
    /// The triangles' edges ([`edge_key`]s) along the lines where faces were cut: where they
    /// pierce others (a table leg at the floor) or others stand on them (a floor under the foot
    /// of a wall). What lies on either side is lit apart, so pass one never merges across them
    /// and the display never averages across them.
    pub cut_edges: std::collections::HashSet<[[i64; 3]; 2]>,
}

/// An undirected edge's key: its ends' [`VertexKeys`] keys, in order.
pub fn edge_key(a: [i64; 3], b: [i64; 3]) -> [[i64; 3]; 2] {
    if a <= b { [a, b] } else { [b, a] }
}

impl Scene {
    /// The axis-aligned bounds of all triangles, `(min, max)`; a zero box at the origin if empty.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for t in &self.triangles {
            for p in t.positions {
                min = min.min(p);
                max = max.max(p);
            }
        }
        if self.triangles.is_empty() {
            (Vec3::ZERO, Vec3::ZERO)
        } else {
            (min, max)
        }
    }

    /// The length of the bounding box's diagonal: the unit that every relative size refers to.
    pub fn diagonal(&self) -> f32 {
        let (min, max) = self.bounds();
        (max - min).length()
    }

    /// The one rule for when two positions are the same vertex (see [`VertexKeys`]).
    pub fn vertex_keys(&self) -> VertexKeys {
        VertexKeys::new(self.diagonal() as f64)
    }

    /// The material of a triangle.
    pub fn material_of(&self, triangle: &Triangle) -> &Material {
        &self.materials[self.surfaces[triangle.surface as usize].material as usize]
    }

    /// Whether any surface is specular (mirror, glossy metal, window, glass): what pass two
    /// traces beyond the first hit and pass one's extended form factors carry.
    pub fn has_specular(&self) -> bool {
        self.surfaces.iter().any(|s| self.materials[s.material as usize].kind.is_specular())
    }

    /// Whether Blender's glTF exporter wrote the file (its lamps are then in the exporter's
    /// lighting units: [`LightUnits`]).
    pub fn from_blender(&self) -> bool {
        self.generator.as_deref().is_some_and(|g| g.contains("Blender"))
    }

    /// Takes the punctual lights from `units` to radray's (../shared/SCENES.md).
    pub fn convert_lights(&mut self, units: LightUnits) {
        for l in &mut self.lights {
            l.intensity *= units.factor(l.kind);
        }
    }

    /// Whether any surface emits light.
    pub fn has_emitters(&self) -> bool {
        self.triangles.iter().any(|t| self.emits(t))
    }

    /// Whether triangle `t` emits: an emitter's material, its front face shown.
    pub fn emits(&self, t: &Triangle) -> bool {
        t.shows(Face::Front) && self.material_of(t).is_emitter()
    }
}

/// Positions within this share of the scene's bounding-box diagonal of each other are one
/// vertex, wherever radray asks whether surfaces touch: closed rooms, merged quads, shared
/// display vertices and the loader's diagnostics all use it, so they agree.
pub const VERTEX_TOLERANCE: f64 = 1e-7;

/// Keys that are equal for coincident vertices: positions rounded to a lattice of
/// [`VERTEX_TOLERANCE`] times the scene's diagonal.
#[derive(Clone, Copy, Debug)]
pub struct VertexKeys {
    quantum: f64,
}

impl VertexKeys {
    /// Keys for a scene of bounding-box `diagonal`.
    pub fn new(diagonal: f64) -> VertexKeys {
        VertexKeys { quantum: diagonal.max(1e-30) * VERTEX_TOLERANCE }
    }

    /// The key of position `p`.
    pub fn key(&self, p: glam::DVec3) -> [i64; 3] {
        [(p.x / self.quantum).round() as i64, (p.y / self.quantum).round() as i64, (p.z / self.quantum).round() as i64]
    }

    /// The position a key stands for (to within the quantum).
    pub fn position(&self, key: [i64; 3]) -> glam::DVec3 {
        glam::DVec3::new(key[0] as f64, key[1] as f64, key[2] as f64) * self.quantum
    }
}
