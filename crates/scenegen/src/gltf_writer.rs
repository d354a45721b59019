//! A minimal glTF 2.0 / GLB writer: named meshes of triangles, materials and one camera.
//!
//! It writes exactly the subset of glTF that ../shared/SCENES.md reads, so the scenes in
//! `scenes/` and the scenes tests build on the fly come from one piece of code.

use serde_json::{json, Map, Value};

/// A material as SCENES.md describes it, written as glTF core fields plus Khronos extensions.
#[derive(Clone, Debug)]
pub struct MaterialDef {
    pub name: String,
    pub base_color: [f32; 3],
    /// Emitted radiance (W/m^2/sr per channel); written as `emissiveFactor` times
    /// `KHR_materials_emissive_strength` so that the factor stays within [0, 1].
    pub emission: [f32; 3],
    pub double_sided: bool,
    pub metallic: f32,
    pub roughness: f32,
    /// Extra JSON placed into the material's `extensions` object.
    pub extensions: Map<String, Value>,
    /// A base-colour texture (sRGB 8-bit RGB pixels, row-major, top row first), written as an
    /// embedded PNG and read through TEXCOORD_0.
    pub texture: Option<TextureDef>,
    /// An emissive texture (sRGB, as glTF says), read through TEXCOORD_0: it multiplies the
    /// emission.
    pub emissive_texture: Option<TextureDef>,
    /// `alphaMode: MASK` with this `alphaCutoff`: the base-colour texture's alpha cuts holes.
    pub alpha_cutoff: Option<f32>,
}

/// An sRGB RGB8 image to embed as a PNG texture; with four bytes a pixel, RGBA8 (alpha linear,
/// as glTF says).
#[derive(Clone, Debug)]
pub struct TextureDef {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl MaterialDef {
    /// A one-sided Lambertian material.
    pub fn diffuse(name: &str, base_color: [f32; 3]) -> Self {
        MaterialDef {
            name: name.to_string(),
            base_color,
            emission: [0.0; 3],
            double_sided: false,
            metallic: 0.0,
            roughness: 1.0,
            extensions: Map::new(),
            texture: None,
            emissive_texture: None,
            alpha_cutoff: None,
        }
    }

    /// A one-sided diffuse emitter of radiance `emission`.
    pub fn emitter(name: &str, base_color: [f32; 3], emission: [f32; 3]) -> Self {
        MaterialDef { emission, ..Self::diffuse(name, base_color) }
    }

    /// A perfect mirror of reflectance `base_color` (metallic 1, roughness 0).
    pub fn mirror(name: &str, base_color: [f32; 3]) -> Self {
        MaterialDef { metallic: 1.0, roughness: 0.0, ..Self::diffuse(name, base_color) }
    }

    /// A glossy metal: GGX lobe of roughness `roughness` (alpha = roughness^2).
    pub fn glossy_metal(name: &str, base_color: [f32; 3], roughness: f32) -> Self {
        MaterialDef { metallic: 1.0, roughness, ..Self::diffuse(name, base_color) }
    }

    /// A lossless thin window of index `ior` (`KHR_materials_transmission`, no volume).
    pub fn thin_window(name: &str, ior: f32) -> Self {
        let mut ext = Map::new();
        ext.insert("KHR_materials_transmission".into(), json!({"transmissionFactor": 1.0}));
        ext.insert("KHR_materials_ior".into(), json!({"ior": ior}));
        MaterialDef { extensions: ext, roughness: 0.0, ..Self::diffuse(name, [1.0; 3]) }
    }

    /// Solid glass of index `ior` (`KHR_materials_transmission` with a volume); the mesh must
    /// be closed.
    pub fn glass(name: &str, ior: f32) -> Self {
        let mut m = Self::thin_window(name, ior);
        m.extensions.insert("KHR_materials_volume".into(), json!({"thicknessFactor": 0.1}));
        m
    }

    /// A translucent diffuse material (`KHR_materials_diffuse_transmission`).
    pub fn translucent(name: &str, base_color: [f32; 3], transmission: f32, color: [f32; 3]) -> Self {
        let mut ext = Map::new();
        ext.insert("KHR_materials_diffuse_transmission".into(), json!({"diffuseTransmissionFactor": transmission, "diffuseTransmissionColorFactor": color}));
        MaterialDef { extensions: ext, ..Self::diffuse(name, base_color) }
    }

    pub fn double_sided(mut self) -> Self {
        self.double_sided = true;
        self
    }
}

/// A perspective camera placed at `position`, looking along `forward` with `up` roughly up.
#[derive(Clone, Debug)]
pub struct CameraDef {
    pub name: String,
    pub position: [f32; 3],
    pub forward: [f32; 3],
    pub up: [f32; 3],
    pub yfov: f32,
    pub aspect_ratio: f32,
}

/// A punctual light (`KHR_lights_punctual`): `kind` is `point`, `spot` or `directional`;
/// `direction` is where it shines (spots and directional lights; the node's -Z is turned to it).
#[derive(Clone, Debug)]
pub struct LightDef {
    pub name: String,
    pub kind: &'static str,
    pub color: [f32; 3],
    pub intensity: f32,
    pub position: [f32; 3],
    pub direction: [f32; 3],
    /// Spot cone half-angles (radians), inner and outer.
    pub cones: (f32, f32),
    pub range: Option<f32>,
}

/// A node an animation channel moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AnimTarget {
    /// The node of camera `i`.
    Camera(usize),
    /// The parent node camera `i` was given with [`GltfBuilder::rig_camera`].
    Rig(usize),
    /// The node of mesh `i`.
    Mesh(usize),
}

/// One channel of an animation: glTF's `path` (`translation`, `rotation`, `scale`),
/// `interpolation` (`STEP`, `LINEAR`, `CUBICSPLINE`), key times in seconds and the output
/// values flattened (3 or 4 floats a value; three values a key for a cubic spline: in-tangent,
/// value, out-tangent).
#[derive(Clone, Debug)]
pub struct ChannelDef {
    pub target: AnimTarget,
    pub path: &'static str,
    pub interpolation: &'static str,
    pub times: Vec<f32>,
    pub values: Vec<f32>,
}

#[derive(Clone, Debug)]
struct AnimationDef {
    name: String,
    channels: Vec<ChannelDef>,
}

/// A key of a camera walk ([`GltfBuilder::walk_camera`]): at `time` seconds the camera is at
/// `position` looking at `target`.
#[derive(Clone, Copy, Debug)]
pub struct WalkKey {
    pub time: f32,
    pub position: [f32; 3],
    pub target: [f32; 3],
}

struct MeshDef {
    name: String,
    positions: Vec<[f32; 3]>,
    uvs: Option<Vec<[f32; 2]>>,
    /// Per-vertex shading normals (NORMAL), unit length.
    normals: Option<Vec<[f32; 3]>>,
    indices: Vec<u32>,
    material: Option<usize>,
}

/// Appends a vertex attribute of `count` float elements of glTF `kind` (`VEC2`, `VEC3`) to the
/// buffer, with its buffer view and accessor; returns the accessor's index.
fn float_attribute<'a>(bin: &mut Vec<u8>, buffer_views: &mut Vec<Value>, accessors: &mut Vec<Value>, values: impl Iterator<Item = &'a f32>, count: usize, kind: &str) -> usize {
    let offset = bin.len();
    for c in values {
        bin.extend_from_slice(&c.to_le_bytes());
    }
    buffer_views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bin.len() - offset, "target": 34962}));
    accessors.push(json!({"bufferView": buffer_views.len() - 1, "componentType": 5126, "count": count, "type": kind}));
    accessors.len() - 1
}

/// Collects meshes, materials and a camera and serialises them as one GLB file.
#[derive(Default)]
pub struct GltfBuilder {
    materials: Vec<MaterialDef>,
    meshes: Vec<MeshDef>,
    cameras: Vec<CameraDef>,
    lights: Vec<LightDef>,
    /// Cameras placed under a parent node, and the parent's translation.
    rigs: Vec<(usize, [f32; 3])>,
    animations: Vec<AnimationDef>,
}

impl GltfBuilder {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a material and returns its index.
    pub fn material(&mut self, material: MaterialDef) -> usize {
        self.materials.push(material);
        self.materials.len() - 1
    }

    /// Makes material `index` double-sided.
    pub fn set_double_sided(&mut self, index: usize) {
        self.materials[index].double_sided = true;
    }

    /// Adds a named mesh (one node, one primitive) of indexed triangles.
    pub fn mesh(&mut self, name: &str, positions: Vec<[f32; 3]>, indices: Vec<u32>, material: Option<usize>) {
        self.meshes.push(MeshDef { name: name.to_string(), positions, uvs: None, normals: None, indices, material });
    }

    /// Adds a named mesh with per-vertex shading normals (NORMAL): a smooth surface such as a
    /// sphere.
    pub fn mesh_with_normals(&mut self, name: &str, positions: Vec<[f32; 3]>, normals: Vec<[f32; 3]>, indices: Vec<u32>, material: Option<usize>) {
        self.meshes.push(MeshDef { name: name.to_string(), positions, uvs: None, normals: Some(normals), indices, material });
    }

    /// Adds a named mesh with texture coordinates (TEXCOORD_0).
    pub fn mesh_with_uvs(&mut self, name: &str, positions: Vec<[f32; 3]>, uvs: Vec<[f32; 2]>, indices: Vec<u32>, material: Option<usize>) {
        self.meshes.push(MeshDef { name: name.to_string(), positions, uvs: Some(uvs), normals: None, indices, material });
    }

    /// Adds a named mesh with any of shading normals (NORMAL) and texture coordinates
    /// (TEXCOORD_0).
    pub fn mesh_with(&mut self, name: &str, positions: Vec<[f32; 3]>, normals: Option<Vec<[f32; 3]>>, uvs: Option<Vec<[f32; 2]>>, indices: Vec<u32>, material: Option<usize>) {
        self.meshes.push(MeshDef { name: name.to_string(), positions, uvs, normals, indices, material });
    }

    /// Adds a mesh of planar quads, each given counter-clockwise as seen from its front.
    pub fn quads(&mut self, name: &str, quads: &[[[f32; 3]; 4]], material: Option<usize>) {
        let mut positions = Vec::new();
        let mut indices = Vec::new();
        for quad in quads {
            let base = positions.len() as u32;
            positions.extend_from_slice(quad);
            indices.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
        }
        self.mesh(name, positions, indices, material);
    }

    pub fn light(&mut self, light: LightDef) {
        self.lights.push(light);
    }

    pub fn camera(&mut self, camera: CameraDef) {
        self.cameras.push(camera);
    }

    /// Places camera `camera` under a parent node (named `NAME rig`) at `translation`; the
    /// camera keeps its world pose, its own node holding the rest. An animation of the rig
    /// moves the camera as an ancestor's does.
    pub fn rig_camera(&mut self, camera: usize, translation: [f32; 3]) {
        self.rigs.push((camera, translation));
    }

    /// Adds an animation of `channels`.
    pub fn animate(&mut self, name: &str, channels: Vec<ChannelDef>) {
        self.animations.push(AnimationDef { name: name.to_string(), channels });
    }

    /// Animates camera `camera` along `keys`: linear translation, and rotation (slerped)
    /// turning its -Z to each key's target with +Y up.
    pub fn walk_camera(&mut self, name: &str, camera: usize, keys: &[WalkKey]) {
        let times: Vec<f32> = keys.iter().map(|k| k.time).collect();
        let positions = keys.iter().flat_map(|k| k.position).collect();
        let rotations = keys.iter().flat_map(|k| look_rotation(sub(k.target, k.position), [0.0, 1.0, 0.0])).collect();
        self.animate(
            name,
            vec![
                ChannelDef { target: AnimTarget::Camera(camera), path: "translation", interpolation: "LINEAR", times: times.clone(), values: positions },
                ChannelDef { target: AnimTarget::Camera(camera), path: "rotation", interpolation: "LINEAR", times, values: rotations },
            ],
        );
    }

    /// The glTF JSON document and its binary buffer.
    pub fn to_json_and_bin(&self) -> (Value, Vec<u8>) {
        let mut bin: Vec<u8> = Vec::new();
        let mut buffer_views = Vec::new();
        let mut accessors = Vec::new();
        let mut meshes = Vec::new();
        let mut nodes = Vec::new();
        for (i, mesh) in self.meshes.iter().enumerate() {
            let (min, max) = bounds(&mesh.positions);
            let pos_offset = bin.len();
            for p in &mesh.positions {
                for c in p {
                    bin.extend_from_slice(&c.to_le_bytes());
                }
            }
            buffer_views.push(json!({"buffer": 0, "byteOffset": pos_offset, "byteLength": bin.len() - pos_offset, "target": 34962}));
            accessors.push(json!({"bufferView": buffer_views.len() - 1, "componentType": 5126, "count": mesh.positions.len(), "type": "VEC3", "min": min, "max": max}));
            let idx_offset = bin.len();
            for index in &mesh.indices {
                bin.extend_from_slice(&index.to_le_bytes());
            }
            buffer_views.push(json!({"buffer": 0, "byteOffset": idx_offset, "byteLength": bin.len() - idx_offset, "target": 34963}));
            accessors.push(json!({"bufferView": buffer_views.len() - 1, "componentType": 5125, "count": mesh.indices.len(), "type": "SCALAR"}));
            let mut primitive = json!({"attributes": {"POSITION": accessors.len() - 2}, "indices": accessors.len() - 1, "mode": 4});
            if let Some(uvs) = &mesh.uvs {
                let index = float_attribute(&mut bin, &mut buffer_views, &mut accessors, uvs.iter().flatten(), uvs.len(), "VEC2");
                primitive["attributes"]["TEXCOORD_0"] = json!(index);
            }
            if let Some(normals) = &mesh.normals {
                let index = float_attribute(&mut bin, &mut buffer_views, &mut accessors, normals.iter().flatten(), normals.len(), "VEC3");
                primitive["attributes"]["NORMAL"] = json!(index);
            }
            if let Some(m) = mesh.material {
                primitive["material"] = json!(m);
            }
            meshes.push(json!({"name": mesh.name, "primitives": [primitive]}));
            nodes.push(json!({"name": mesh.name, "mesh": i}));
        }
        let mut cameras = Vec::new();
        let mut camera_nodes = Vec::new();
        for (i, cam) in self.cameras.iter().enumerate() {
            cameras.push(json!({"name": cam.name, "type": "perspective", "perspective": {"yfov": cam.yfov, "aspectRatio": cam.aspect_ratio, "znear": 0.001}}));
            let rig = self.rigs.iter().find(|(c, _)| *c == i).map_or([0.0; 3], |r| r.1);
            camera_nodes.push(nodes.len());
            nodes.push(json!({"name": cam.name, "camera": i, "translation": sub(cam.position, rig), "rotation": look_rotation(cam.forward, cam.up)}));
        }
        let mut rig_nodes = Vec::new();
        for (c, translation) in &self.rigs {
            rig_nodes.push((*c, nodes.len()));
            nodes.push(json!({"name": format!("{} rig", self.cameras[*c].name), "translation": translation, "children": [camera_nodes[*c]]}));
        }
        let mut lights = Vec::new();
        for (i, l) in self.lights.iter().enumerate() {
            let mut light = json!({"name": l.name, "type": l.kind, "color": l.color, "intensity": l.intensity});
            if l.kind == "spot" {
                light["spot"] = json!({"innerConeAngle": l.cones.0, "outerConeAngle": l.cones.1});
            }
            if let Some(r) = l.range {
                light["range"] = json!(r);
            }
            lights.push(light);
            // The node's -Z along the direction: a camera's look rotation does just that.
            let up = if l.direction[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
            nodes.push(json!({"name": l.name, "translation": l.position, "rotation": look_rotation(l.direction, up), "extensions": {"KHR_lights_punctual": {"light": i}}}));
        }
        let mut extensions_used: Vec<String> = if lights.is_empty() { Vec::new() } else { vec!["KHR_lights_punctual".to_string()] };
        let mut images = Vec::new();
        let materials: Vec<Value> = self
            .materials
            .iter()
            .map(|m| {
                let mut ext = m.extensions.clone();
                let strength = m.emission.iter().cloned().fold(0.0f32, f32::max);
                let mut value = json!({
                    "name": m.name,
                    "doubleSided": m.double_sided,
                    "pbrMetallicRoughness": {
                        "baseColorFactor": [m.base_color[0], m.base_color[1], m.base_color[2], 1.0],
                        "metallicFactor": m.metallic,
                        "roughnessFactor": m.roughness,
                    },
                });
                let mut embed = |tex: &TextureDef| {
                    let png = encode_png(tex);
                    while bin.len() % 4 != 0 {
                        bin.push(0);
                    }
                    let offset = bin.len();
                    bin.extend_from_slice(&png);
                    buffer_views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": png.len()}));
                    images.push(json!({"bufferView": buffer_views.len() - 1, "mimeType": "image/png"}));
                    images.len() - 1
                };
                if let Some(tex) = &m.texture {
                    value["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": embed(tex), "texCoord": 0});
                }
                if let Some(tex) = &m.emissive_texture {
                    value["emissiveTexture"] = json!({"index": embed(tex), "texCoord": 0});
                }
                if let Some(cutoff) = m.alpha_cutoff {
                    value["alphaMode"] = json!("MASK");
                    value["alphaCutoff"] = json!(cutoff);
                }
                if strength > 0.0 {
                    value["emissiveFactor"] = json!(m.emission.map(|c| c / strength));
                    if strength != 1.0 {
                        ext.insert("KHR_materials_emissive_strength".into(), json!({"emissiveStrength": strength}));
                    }
                }
                for key in ext.keys() {
                    if !extensions_used.contains(key) {
                        extensions_used.push(key.clone());
                    }
                }
                if !ext.is_empty() {
                    value["extensions"] = Value::Object(ext);
                }
                value
            })
            .collect();
        let mut animations = Vec::new();
        for a in &self.animations {
            let mut samplers = Vec::new();
            let mut channels = Vec::new();
            for ch in &a.channels {
                let (min, max) = ch.times.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &t| (lo.min(t), hi.max(t)));
                let input = float_attribute(&mut bin, &mut buffer_views, &mut accessors, ch.times.iter(), ch.times.len(), "SCALAR");
                accessors[input]["min"] = json!([min]);
                accessors[input]["max"] = json!([max]);
                let width = if ch.path == "rotation" { 4 } else { 3 };
                let output = float_attribute(&mut bin, &mut buffer_views, &mut accessors, ch.values.iter(), ch.values.len() / width, if width == 4 { "VEC4" } else { "VEC3" });
                // Animation data is no vertex buffer.
                for view in [input, output] {
                    let v = accessors[view]["bufferView"].as_u64().unwrap() as usize;
                    buffer_views[v].as_object_mut().unwrap().remove("target");
                }
                samplers.push(json!({"input": input, "output": output, "interpolation": ch.interpolation}));
                let node = match ch.target {
                    AnimTarget::Camera(c) => camera_nodes[c],
                    AnimTarget::Rig(c) => rig_nodes.iter().find(|(k, _)| *k == c).expect("the camera has a rig").1,
                    AnimTarget::Mesh(m) => m,
                };
                channels.push(json!({"sampler": samplers.len() - 1, "target": {"node": node, "path": ch.path}}));
            }
            animations.push(json!({"name": a.name, "samplers": samplers, "channels": channels}));
        }
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let rigged: Vec<usize> = self.rigs.iter().map(|(c, _)| camera_nodes[*c]).collect();
        let roots: Vec<usize> = (0..nodes.len()).filter(|n| !rigged.contains(n)).collect();
        let mut doc = json!({
            "asset": {"version": "2.0", "generator": "radray-scenegen"},
            "scene": 0,
            "scenes": [{"nodes": roots}],
            "nodes": nodes,
            "meshes": meshes,
            "materials": materials,
            "accessors": accessors,
            "bufferViews": buffer_views,
            "buffers": [{"byteLength": bin.len()}],
        });
        if !cameras.is_empty() {
            doc["cameras"] = json!(cameras);
        }
        if !animations.is_empty() {
            doc["animations"] = json!(animations);
        }
        if !images.is_empty() {
            doc["textures"] = json!((0..images.len()).map(|i| json!({"source": i})).collect::<Vec<_>>());
            doc["images"] = json!(images);
        }
        if !lights.is_empty() {
            doc["extensions"] = json!({"KHR_lights_punctual": {"lights": lights}});
        }
        if !extensions_used.is_empty() {
            doc["extensionsUsed"] = json!(extensions_used);
        }
        (doc, bin)
    }

    /// The scene as a binary glTF (GLB) file.
    pub fn to_glb(&self) -> Vec<u8> {
        let (doc, bin) = self.to_json_and_bin();
        glb_from_parts(&doc, &bin)
    }
}

/// Packs a glTF JSON document and its binary chunk into GLB container bytes.
pub fn glb_from_parts(doc: &Value, bin: &[u8]) -> Vec<u8> {
    glb_from_json_bytes(&serde_json::to_vec(doc).expect("a JSON value always serialises"), bin)
}

/// Packs JSON bytes (not necessarily valid, for tests of bad input) and a binary chunk into GLB
/// container bytes.
pub fn glb_from_json_bytes(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let mut json_bytes = json.to_vec();
    while json_bytes.len() % 4 != 0 {
        json_bytes.push(b' ');
    }
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}

fn bounds(points: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            min[k] = min[k].min(p[k]);
            max[k] = max[k].max(p[k]);
        }
    }
    (min, max)
}

/// The unit quaternion [x, y, z, w] that turns glTF's camera frame (looking down -Z, +Y up) to
/// look along `forward` with `up` as near as possible to up.
fn look_rotation(forward: [f32; 3], up: [f32; 3]) -> [f32; 4] {
    let f = normalize(forward);
    let z = [-f[0], -f[1], -f[2]];
    let x = normalize(cross(up, z));
    let y = cross(z, x);
    // Rotation matrix with columns x, y, z to quaternion (Shepperd's method).
    let (m00, m11, m22) = (x[0], y[1], z[2]);
    let trace = m00 + m11 + m22;
    let q = if trace > 0.0 {
        let s = (trace + 1.0).sqrt() * 2.0;
        [(y[2] - z[1]) / s, (z[0] - x[2]) / s, (x[1] - y[0]) / s, 0.25 * s]
    } else if m00 > m11 && m00 > m22 {
        let s = (1.0 + m00 - m11 - m22).sqrt() * 2.0;
        [0.25 * s, (y[0] + x[1]) / s, (z[0] + x[2]) / s, (y[2] - z[1]) / s]
    } else if m11 > m22 {
        let s = (1.0 + m11 - m00 - m22).sqrt() * 2.0;
        [(y[0] + x[1]) / s, 0.25 * s, (z[1] + y[2]) / s, (z[0] - x[2]) / s]
    } else {
        let s = (1.0 + m22 - m00 - m11).sqrt() * 2.0;
        [(z[0] + x[2]) / s, (z[1] + y[2]) / s, 0.25 * s, (x[1] - y[0]) / s]
    };
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    q.map(|c| c / n)
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn normalize(a: [f32; 3]) -> [f32; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    a.map(|c| c / n)
}

fn encode_png(tex: &TextureDef) -> Vec<u8> {
    let mut out = Vec::new();
    let rgba = tex.rgb.len() == 4 * tex.width as usize * tex.height as usize;
    let colour = if rgba { image::ExtendedColorType::Rgba8 } else { image::ExtendedColorType::Rgb8 };
    image::ImageEncoder::write_image(image::codecs::png::PngEncoder::new(&mut out), &tex.rgb, tex.width, tex.height, colour).expect("an RGB8 or RGBA8 image of the stated size encodes");
    out
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
