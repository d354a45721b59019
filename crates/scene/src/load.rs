//! Reading a glTF/GLB file into a validated [`Scene`].

use std::path::Path;

use glam::{Mat3, Mat4, Vec2, Vec3};
use gltf::mesh::Mode;

use crate::accessor::read_floats;
use crate::texture::srgb_to_linear;
use crate::{AlphaMode, Camera, Error, ErrorKind, Material, MaterialKind, Scene, Surface, Texture, Triangle, UvTransform};

/// The most triangles radray loads: beyond this the form factors and the BVH would not fit in
/// the memory of the machines it runs on, so the file is refused before anything is allocated.
pub const MAX_TRIANGLES: u64 = 20_000_000;

/// Extensions a file may list in `extensionsRequired`.
const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_materials_emissive_strength",
    "KHR_lights_punctual",
    "KHR_materials_ior",
    "KHR_materials_transmission",
    "KHR_materials_volume",
    "KHR_materials_diffuse_transmission",
    "KHR_materials_unlit",
    "KHR_texture_transform",
    "KHR_mesh_quantization",
];

/// Extensions whose data radray cannot decode: required, the file is refused; optional, the
/// uncompressed fallback the file must then carry is read, with a warning.
const COMPRESSION_EXTENSIONS: &[&str] = &["KHR_draco_mesh_compression", "EXT_meshopt_compression"];

/// Loads a `.gltf` (with its buffers and images beside it) or `.glb` file.
pub fn load(path: &Path) -> Result<Scene, Error> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| Error::new(ErrorKind::Io, &file, format!("cannot read the scene: {e}")))?;
    load_slice(&bytes, &file, path.parent())
}

/// Loads a scene from the bytes of a `.gltf` or `.glb` file; `source` names it in messages and
/// `base_dir` is where external buffers and images are looked for.
pub fn load_slice(bytes: &[u8], source: &str, base_dir: Option<&Path>) -> Result<Scene, Error> {
    let err = |kind, what: &str, msg: String| Error::new(kind, format!("{source}: {what}"), msg);
    let located = |what: &str| format!("{source}: {what}");

    if bytes.starts_with(b"glTF") {
        check_glb_container(bytes, source)?;
    }
    precheck_json(bytes, source)?;
    let gltf = parse(bytes, source)?;
    let doc = &gltf.document;
    check_views(doc, gltf.blob.as_deref(), source)?;
    check_images(doc, source)?;
    check_external_files(doc, base_dir, source)?;
    let buffers = gltf::import_buffers(doc, base_dir, gltf.blob.clone()).map_err(|e| Error::new(import_kind(&e), source, describe_gltf_error(&e)))?;
    check_buffer_lengths(doc, &buffers, source)?;

    let mut scene = Scene { source: source.to_string(), generator: doc.as_json().asset.generator.clone(), ..Scene::default() };
    let warnings = &mut scene.warnings;

    // Materials first; primitives refer to them by index.
    for (i, m) in doc.materials().enumerate() {
        let what = match m.name() {
            Some(n) => format!("materials[{i}] '{n}'"),
            None => format!("materials[{i}]"),
        };
        scene.materials.push(read_material(&m, &located(&what), warnings)?);
    }
    let textures = read_textures(doc, base_dir, &buffers, &scene.materials, source)?;
    scene.textures = textures;

    if doc.skins().next().is_some() {
        warnings.push("skins are ignored; skinned meshes are rendered in their bind pose".into());
    }
    for e in doc.extensions_used().filter(|e| COMPRESSION_EXTENSIONS.contains(e)) {
        warnings.push(format!("{e} is used but not required: radray cannot decode it and reads the file's uncompressed fallback"));
    }
    let quantized = doc.extensions_used().any(|e| e == "KHR_mesh_quantization");

    let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s.nodes().collect(),
        None => {
            warnings.push("the file has no scene; every root node is placed".into());
            let mut child = vec![false; doc.nodes().len()];
            for n in doc.nodes() {
                for c in n.children() {
                    child[c.index()] = true;
                }
            }
            doc.nodes().filter(|n| !child[n.index()]).collect()
        }
    };

    let mut total_triangles: u64 = 0;
    let mut default_material: Option<u32> = None;
    let mut degenerate = 0usize;
    let mut morph_warned = false;
    let mut ortho_warned = false;
    let mut camera_nodes: Vec<usize> = Vec::new();
    let mut parents: Vec<Option<usize>> = vec![None; doc.nodes().len()];
    let mut stack: Vec<(gltf::Node, Mat4, usize)> = roots.into_iter().rev().map(|n| (n, Mat4::IDENTITY, 0)).collect();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > 256 {
            return Err(err(ErrorKind::Invalid, &format!("nodes[{}]", node.index()), "node hierarchy deeper than 256 (a cycle?)".into()));
        }
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        let world = parent * local;
        let node_what = format!("nodes[{}]", node.index());
        if !world.is_finite() {
            return Err(err(ErrorKind::Invalid, &node_what, "transform is not finite".into()));
        }
        if let Some(cam) = node.camera() {
            match cam.projection() {
                gltf::camera::Projection::Perspective(p) => {
                    let name = node.name().map(str::to_string).unwrap_or_else(|| node_what.clone());
                    let yfov = p.yfov();
                    if !(yfov.is_finite() && yfov > 0.0 && yfov < std::f32::consts::PI) {
                        return Err(err(ErrorKind::Invalid, &format!("cameras[{}]", cam.index()), format!("yfov {yfov} is not in (0, pi)")));
                    }
                    if let Some(a) = p.aspect_ratio().filter(|a| !(a.is_finite() && *a >= 1e-3 && *a <= 1e3)) {
                        return Err(err(ErrorKind::Invalid, &format!("cameras[{}]", cam.index()), format!("aspectRatio {a} must be a finite width over height between 0.001 and 1000")));
                    }
                    scene.cameras.push(Camera::from_world(name, world, yfov, p.aspect_ratio()));
                    camera_nodes.push(node.index());
                }
                gltf::camera::Projection::Orthographic(_) => {
                    if !ortho_warned {
                        warnings.push("orthographic cameras are ignored".into());
                        ortho_warned = true;
                    }
                }
            }
        }
        if let Some(light) = node.light() {
            let name = node.name().map(str::to_string).unwrap_or_else(|| node_what.clone());
            scene.lights.push(light_from(&light, name, world, &located(&format!("{node_what} (extensions.KHR_lights_punctual.lights[{}])", light.index())))?);
        }
        if let Some(mesh) = node.mesh() {
            let flip = Mat3::from_mat4(world).determinant() < 0.0;
            for prim in mesh.primitives() {
                let what = format!("meshes[{}].primitives[{}]", mesh.index(), prim.index());
                if prim.mode() != Mode::Triangles {
                    return Err(err(ErrorKind::Unsupported, &what, format!("primitive mode {:?} is not supported; only triangles (mode 4) are", prim.mode())));
                }
                if !morph_warned && prim.morph_targets().next().is_some() {
                    warnings.push("morph targets are ignored".into());
                    morph_warned = true;
                }
                let positions = prim.get(&gltf::Semantic::Positions).ok_or_else(|| err(ErrorKind::Invalid, &what, "has no POSITION attribute".into()))?;
                // The gltf crate's readers assume the spec's types (a float index accessor reaches
                // an `unreachable!`; found by fuzz/), so they are checked first.
                use gltf::accessor::{DataType, Dimensions};
                if let Some(indices) = prim.indices() {
                    check_accessor(&indices, &[DataType::U8, DataType::U16, DataType::U32], Dimensions::Scalar, &located(&format!("{what}.indices")))?;
                }
                for (semantic, acc) in prim.attributes() {
                    let name = semantic.to_string();
                    check_attribute(&semantic, &acc, quantized, &located(&format!("{what}.attributes.{name}")))?;
                }
                let count = prim.indices().map(|a| a.count()).unwrap_or(positions.count()) as u64;
                if count % 3 != 0 {
                    return Err(err(ErrorKind::Invalid, &what, format!("{count} vertices do not make whole triangles")));
                }
                total_triangles += count / 3;
                if total_triangles > MAX_TRIANGLES {
                    return Err(err(ErrorKind::TooLarge, &what, format!("the scene has more than {MAX_TRIANGLES} triangles, more than radray can hold in memory")));
                }
                let material_index = match prim.material().index() {
                    Some(i) => i as u32,
                    None => *default_material.get_or_insert_with(|| {
                        warnings.push(format!("{what} has no material; it is diffuse with reflectance 0.8"));
                        scene.materials.push(Material::default_diffuse());
                        (scene.materials.len() - 1) as u32
                    }),
                };
                let reader = prim.reader(|b| buffers.get(b.index()).map(|d| d.0.as_slice()));
                let attribute = |semantic: gltf::Semantic| prim.get(&semantic).map(|acc| (acc, located(&format!("{what}.attributes.{}", semantic.to_string()))));
                let local_positions: Vec<Vec3> = read_floats::<3>(&positions, &buffers, &located(&format!("{what}.attributes.POSITION")))?.into_iter().map(Vec3::from).collect();
                if let Some(bad) = local_positions.iter().position(|p| !p.is_finite()) {
                    return Err(err(ErrorKind::Invalid, &what, format!("POSITION[{bad}] is not finite ({:?})", local_positions[bad])));
                }
                let world_positions: Vec<Vec3> = local_positions.iter().map(|&p| world.transform_point3(p)).collect();
                let material = &scene.materials[material_index as usize];
                let [base_slot, emissive_slot] = texture_slots(doc, material_index as usize, &located(&format!("materials[{material_index}]")))?;
                // Each texture's coordinates: its own set, its own transform applied (an affine
                // map, so applying it at the vertices is exact).
                let mut uv_set = |slot: Option<TextureSlot>, used: bool| -> Result<Option<Vec<Vec2>>, Error> {
                    let Some(slot) = slot.filter(|_| used) else { return Ok(None) };
                    match attribute(gltf::Semantic::TexCoords(slot.set)) {
                        Some((acc, name)) => Ok(Some(read_floats::<2>(&acc, &buffers, &name)?.into_iter().map(|uv| slot.transform.apply(Vec2::from(uv))).collect())),
                        None => {
                            warnings.push(format!("{what} has a textured material but no TEXCOORD_{}; its texture is not applied", slot.set));
                            Ok(None)
                        }
                    }
                };
                let uvs = uv_set(base_slot, material.base_color_texture.is_some())?;
                let emissive_uvs = uv_set(emissive_slot, material.emissive_texture.is_some() && !material.unlit)?;
                let colors: Option<Vec<glam::Vec4>> = match attribute(gltf::Semantic::Colors(0)) {
                    Some((acc, name)) if acc.dimensions() == gltf::accessor::Dimensions::Vec3 => Some(read_floats::<3>(&acc, &buffers, &name)?.into_iter().map(|c| Vec3::from(c).extend(1.0)).collect()),
                    Some((acc, name)) => Some(read_floats::<4>(&acc, &buffers, &name)?.into_iter().map(glam::Vec4::from).collect()),
                    None => None,
                };
                if let Some(bad) = colors.as_ref().and_then(|c| c.iter().position(|c| !(c.is_finite() && c.min_element() >= 0.0))) {
                    return Err(err(ErrorKind::Invalid, &format!("{what}.attributes.COLOR_0"), format!("colour {bad} is negative or not finite")));
                }
                // Shading normals where they shade: on specular surfaces (SCENES.md); diffuse
                // surfaces are shaded by pass one's radiosity.
                let normals: Option<Vec<Vec3>> = match attribute(gltf::Semantic::Normals).filter(|_| material.kind.is_specular()) {
                    Some((acc, name)) => {
                        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
                        Some(read_floats::<3>(&acc, &buffers, &name)?.into_iter().map(|v| normal_matrix * Vec3::from(v)).collect())
                    }
                    None => None,
                };
                let indices: Vec<u32> = match reader.read_indices() {
                    Some(i) => i.into_u32().collect(),
                    None => (0..world_positions.len() as u32).collect(),
                };
                if let Some(bad) = indices.iter().find(|&&i| i as usize >= world_positions.len()) {
                    return Err(err(ErrorKind::Invalid, &what, format!("index {bad} is past the {} vertices", world_positions.len())));
                }
                let surface = scene.surfaces.len() as u32;
                scene.surfaces.push(Surface {
                    name: node.name().or(mesh.name()).map(str::to_string).unwrap_or_else(|| node_what.clone()),
                    location: format!("{node_what} ({what})"),
                    material: material_index,
                });
                let (mut bad_normals, mut against) = (0usize, 0usize);
                for tri in indices.chunks_exact(3) {
                    let mut idx = [tri[0] as usize, tri[1] as usize, tri[2] as usize];
                    if flip {
                        idx.swap(1, 2);
                    }
                    let positions = idx.map(|i| world_positions[i]);
                    let corners = |v: &Option<Vec<Vec2>>| v.as_ref().map(|uv| idx.map(|i| uv.get(i).copied().unwrap_or(Vec2::ZERO)));
                    let mut t = Triangle {
                        positions,
                        uvs: corners(&uvs),
                        emissive_uvs: corners(&emissive_uvs),
                        colors: colors.as_ref().map(|c| idx.map(|i| c.get(i).copied().unwrap_or(glam::Vec4::ONE))),
                        normals: None,
                        surface,
                        hidden: [false; 2],
                    };
                    if is_degenerate(&t) {
                        degenerate += 1;
                        continue;
                    }
                    if let Some(n) = &normals {
                        let corners = idx.map(|i| n.get(i).copied().unwrap_or(Vec3::ZERO));
                        let ng = t.cross();
                        if corners.iter().any(|c| !c.is_finite() || c.length_squared() < 1e-12) {
                            bad_normals += 1;
                        } else if corners.iter().any(|c| c.dot(ng) <= 0.0) {
                            against += 1;
                        } else {
                            t.normals = Some(corners.map(Vec3::normalize));
                        }
                    }
                    scene.triangles.push(t);
                }
                let name = node.name().or(mesh.name()).unwrap_or(&node_what);
                if bad_normals > 0 {
                    warnings.push(format!("surface '{name}' ({what}): {bad_normals} triangle(s) with a NORMAL of zero length or not finite are shaded by their geometric normal"));
                }
                if against > 0 {
                    warnings.push(format!("surface '{name}' ({what}): {against} triangle(s) whose NORMAL points against their winding (the back) are shaded by their geometric normal"));
                }
            }
        }
        for child in node.children() {
            parents[child.index()] = Some(node.index());
            stack.push((child, world, depth + 1));
        }
    }
    crate::animation::attach(doc, &buffers, &mut scene.cameras, &camera_nodes, &parents, source, &mut scene.warnings)?;
    if degenerate > 0 {
        scene.warnings.push(format!("{degenerate} degenerate triangle(s) (zero area or a repeated vertex) were dropped"));
    }
    let topology = crate::diagnose::diagnose(&scene);
    scene.warnings.extend(topology);
    let fixed = crate::geometry::apply(&mut scene);
    scene.warnings.extend(fixed);
    if scene.triangles.is_empty() {
        scene.warnings.push("the scene holds no triangles".into());
    } else if !scene.has_emitters() && scene.lights.is_empty() {
        scene.warnings.push("the scene has no emitter; it renders black".into());
    }
    Ok(scene)
}

/// A punctual light placed by world transform `world`, checked: intensity and colour finite and
/// not negative, a spot's cones ordered within pi/2, a direction where one is needed (a node
/// scaled to zero has none), so that no NaN reaches either pass. `what` names the file and node.
fn light_from(light: &gltf::khr_lights_punctual::Light, name: String, world: Mat4, what: &str) -> Result<crate::Light, Error> {
    use gltf::khr_lights_punctual::Kind;
    let bad = |m: String| Err(Error::new(ErrorKind::Invalid, what.to_string(), format!("light '{name}': {m}")));
    let colour = Vec3::from(light.color());
    let intensity = light.intensity();
    if !(intensity.is_finite() && intensity >= 0.0) {
        return bad(format!("intensity {intensity} must be finite and not negative"));
    }
    if !(colour.is_finite() && colour.min_element() >= 0.0) {
        return bad(format!("color {colour:?} must be finite and not negative"));
    }
    let kind = match light.kind() {
        Kind::Point => crate::LightKind::Point,
        Kind::Directional => crate::LightKind::Directional,
        Kind::Spot { inner_cone_angle, outer_cone_angle } => {
            let (inner, outer) = (inner_cone_angle, outer_cone_angle);
            if !(inner.is_finite() && outer.is_finite() && inner >= 0.0 && inner < outer && outer <= std::f32::consts::FRAC_PI_2) {
                return bad(format!("spot cone angles inner {inner}, outer {outer}: the specification asks 0 <= inner < outer <= pi/2"));
            }
            crate::LightKind::Spot { inner, outer }
        }
    };
    let range = light.range();
    if let Some(r) = range.filter(|r| !(r.is_finite() && *r > 0.0)) {
        return bad(format!("range {r} must be positive"));
    }
    let position = world.transform_point3(Vec3::ZERO);
    let axis = world.transform_vector3(-Vec3::Z);
    let direction = axis.normalize_or_zero();
    if kind != crate::LightKind::Point && !(axis.length() > 1e-12 && direction.is_finite() && direction != Vec3::ZERO) {
        return bad("its node's transform scales its direction to nothing (a zero scale)".into());
    }
    Ok(crate::Light { name, kind, intensity: colour * intensity, position, direction, range })
}

/// A triangle whose area is zero, or so small against its longest edge that its normal means
/// nothing (aspect ratio beyond 1e7).
fn is_degenerate(t: &Triangle) -> bool {
    let [a, b, c] = t.positions;
    let longest = (b - a).length_squared().max((c - b).length_squared()).max((a - c).length_squared());
    let twice_area = t.cross().length();
    !(twice_area > 1e-7 * longest) || !twice_area.is_finite()
}

/// An accessor must have one of `types` and the shape `dims`, as glTF requires of its use.
fn check_accessor(acc: &gltf::Accessor, types: &[gltf::accessor::DataType], dims: gltf::accessor::Dimensions, what: &str) -> Result<(), Error> {
    if types.contains(&acc.data_type()) && acc.dimensions() == dims {
        Ok(())
    } else {
        Err(Error::new(ErrorKind::Invalid, what, format!("accessors[{}] is {:?} {:?}; it must be {dims:?} of {types:?}", acc.index(), acc.dimensions(), acc.data_type())))
    }
}

/// Where a texture reads its coordinates: the set and the transform (`KHR_texture_transform`,
/// whose `texCoord` overrides the texture info's).
#[derive(Clone, Copy, Debug)]
struct TextureSlot {
    set: u32,
    transform: UvTransform,
}

/// The base-colour and emissive textures' slots of material `index`; `what` names it.
fn texture_slots(doc: &gltf::Document, index: usize, what: &str) -> Result<[Option<TextureSlot>; 2], Error> {
    let Some(m) = doc.materials().nth(index) else { return Ok([None, None]) };
    let slot = |info: Option<gltf::texture::Info>, field: &str| -> Result<Option<TextureSlot>, Error> {
        let Some(info) = info else { return Ok(None) };
        let mut slot = TextureSlot { set: info.tex_coord(), transform: UvTransform::IDENTITY };
        if let Some(ext) = info.extension_value("KHR_texture_transform") {
            let bad = |m: String| Error::new(ErrorKind::Invalid, format!("{what}.{field}.extensions.KHR_texture_transform"), m);
            let pair = |key: &str, default: Vec2| -> Result<Vec2, Error> {
                match ext.get(key) {
                    None => Ok(default),
                    Some(v) => match v.as_array().map(|a| a.iter().filter_map(|x| x.as_f64()).collect::<Vec<_>>()) {
                        Some(a) if a.len() == 2 && a.iter().all(|x| x.is_finite()) => Ok(Vec2::new(a[0] as f32, a[1] as f32)),
                        _ => Err(bad(format!("{key} {v} must be two finite numbers"))),
                    },
                }
            };
            let rotation = match ext.get("rotation") {
                None => 0.0,
                Some(v) => v.as_f64().filter(|r| r.is_finite()).ok_or_else(|| bad(format!("rotation {v} must be a finite number")))? as f32,
            };
            slot.transform = UvTransform { offset: pair("offset", Vec2::ZERO)?, rotation, scale: pair("scale", Vec2::ONE)? };
            if let Some(set) = ext.get("texCoord") {
                slot.set = set.as_u64().filter(|s| *s < 256).ok_or_else(|| bad(format!("texCoord {set} must be a small non-negative integer")))? as u32;
            }
        }
        Ok(Some(slot))
    };
    Ok([slot(m.pbr_metallic_roughness().base_color_texture(), "pbrMetallicRoughness.baseColorTexture")?, slot(m.emissive_texture(), "emissiveTexture")?])
}

/// An attribute's accessor must have a type glTF allows for its semantic: floats, the normalized
/// bytes and shorts core glTF allows (texture coordinates, colours), and where the file uses
/// `KHR_mesh_quantization` the integer positions, normals and coordinates it adds.
fn check_attribute(semantic: &gltf::Semantic, acc: &gltf::Accessor, quantized: bool, what: &str) -> Result<(), Error> {
    use gltf::accessor::{DataType as T, Dimensions as D};
    use gltf::Semantic as S;
    let (ty, dims, normalized) = (acc.data_type(), acc.dimensions(), acc.normalized());
    let (shape_ok, core, quantization): (bool, bool, bool) = match semantic {
        S::Positions => (dims == D::Vec3, ty == T::F32, matches!(ty, T::I8 | T::U8 | T::I16 | T::U16)),
        S::Normals => (dims == D::Vec3, ty == T::F32, matches!(ty, T::I8 | T::I16) && normalized),
        S::TexCoords(_) => (dims == D::Vec2, ty == T::F32 || (matches!(ty, T::U8 | T::U16) && normalized), matches!(ty, T::I8 | T::U8 | T::I16 | T::U16)),
        S::Colors(_) => (matches!(dims, D::Vec3 | D::Vec4), ty == T::F32 || (matches!(ty, T::U8 | T::U16) && normalized), false),
        _ => return Ok(()),
    };
    let described = format!("accessors[{}] is {dims:?} of {ty:?}{}", acc.index(), if normalized { " (normalized)" } else { "" });
    if !shape_ok {
        return Err(Error::new(ErrorKind::Invalid, what, format!("{described}, the wrong shape for {}", semantic.to_string())));
    }
    if core || (quantized && quantization) {
        return Ok(());
    }
    let hint = if quantization { "; integer types need KHR_mesh_quantization in extensionsUsed" } else { "" };
    Err(Error::new(ErrorKind::Invalid, what, format!("{described}, a type glTF does not allow for {}{hint}", semantic.to_string())))
}

/// The document, validated as the gltf crate validates it, except for `extensionsRequired`:
/// [`precheck_json`] decides which extensions radray honours (the crate knows fewer).
fn parse(bytes: &[u8], source: &str) -> Result<gltf::Gltf, Error> {
    use gltf::json::validation::Validate;
    let gltf = gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| Error::new(ErrorKind::Parse, source, describe_gltf_error(&e)))?;
    let root = gltf.document.as_json();
    let mut errors = Vec::new();
    root.validate(root, gltf::json::Path::new, &mut |path, error| {
        let path = path();
        if !path.as_str().starts_with("extensionsRequired") {
            errors.push((path, error));
        }
    });
    if errors.is_empty() {
        Ok(gltf)
    } else {
        Err(Error::new(ErrorKind::Parse, source, describe_gltf_error(&gltf::Error::Validation(errors))))
    }
}

fn read_material(m: &gltf::Material, what: &str, warnings: &mut Vec<String>) -> Result<Material, Error> {
    let invalid = |msg: String| Error::new(ErrorKind::Invalid, what, msg);
    let finite_nonneg = |name: &str, v: &[f32]| -> Result<(), Error> {
        if v.iter().all(|x| x.is_finite() && *x >= 0.0) {
            Ok(())
        } else {
            Err(invalid(format!("{name} {v:?} must be finite and non-negative")))
        }
    };
    let pbr = m.pbr_metallic_roughness();
    let base = pbr.base_color_factor();
    finite_nonneg("baseColorFactor", &base)?;
    let metallic = pbr.metallic_factor();
    let roughness = pbr.roughness_factor();
    finite_nonneg("metallicFactor", &[metallic])?;
    finite_nonneg("roughnessFactor", &[roughness])?;
    let emissive = m.emissive_factor();
    finite_nonneg("emissiveFactor", &emissive)?;
    let strength = m.emissive_strength().unwrap_or(1.0);
    finite_nonneg("emissiveStrength", &[strength])?;
    let ior = m.ior().unwrap_or(1.5);
    if !(ior.is_finite() && ior >= 1.0) {
        return Err(invalid(format!("ior {ior} must be finite and at least 1")));
    }

    let alpha_mode = match m.alpha_mode() {
        gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
        gltf::material::AlphaMode::Mask => {
            let cutoff = m.alpha_cutoff().unwrap_or(0.5);
            if !(cutoff.is_finite() && cutoff >= 0.0) {
                return Err(invalid(format!("alphaCutoff {cutoff} must be finite and non-negative")));
            }
            AlphaMode::Mask { cutoff }
        }
        gltf::material::AlphaMode::Blend => {
            warnings.push(format!("{what}: alphaMode BLEND is read as MASK with cutoff 0.5 (radray has no partial coverage)"));
            AlphaMode::Mask { cutoff: 0.5 }
        }
    };
    let unlit = m.extension_value("KHR_materials_unlit").is_some();
    if unlit && (emissive.iter().any(|&e| e > 0.0) || m.emissive_texture().is_some()) {
        warnings.push(format!("{what}: KHR_materials_unlit: the surface emits its base colour; its emissiveFactor and emissiveTexture are ignored"));
    }

    // Inputs radray does not use are named, never dropped silently.
    let mut ignored: Vec<&str> = Vec::new();
    if m.normal_texture().is_some() {
        ignored.push("normalTexture");
    }
    if m.occlusion_texture().is_some() {
        ignored.push("occlusionTexture");
    }
    if pbr.metallic_roughness_texture().is_some() {
        ignored.push("metallicRoughnessTexture (metallicFactor and roughnessFactor decide)");
    }
    if !ignored.is_empty() {
        warnings.push(format!("{what}: ignored: {}", ignored.join("; ")));
    }

    let diffuse_transmission = m.extension_value("KHR_materials_diffuse_transmission");
    let kind = if let Some(ext) = diffuse_transmission {
        let t = ext.get("diffuseTransmissionFactor").and_then(|v| v.as_f64()).unwrap_or(0.0) as f32;
        let c = match ext.get("diffuseTransmissionColorFactor").and_then(|v| v.as_array()) {
            Some(a) if a.len() == 3 => [0, 1, 2].map(|k| a[k].as_f64().unwrap_or(f64::NAN) as f32),
            Some(_) => return Err(invalid("diffuseTransmissionColorFactor must have 3 numbers".into())),
            None => [1.0; 3],
        };
        finite_nonneg("diffuseTransmissionFactor", &[t])?;
        finite_nonneg("diffuseTransmissionColorFactor", &c)?;
        if t > 1.0 {
            return Err(invalid(format!("diffuseTransmissionFactor {t} exceeds 1")));
        }
        MaterialKind::Translucent { transmission: t, color: Vec3::from(c) }
    } else if let Some(tr) = m.transmission().filter(|t| t.transmission_factor() > 0.0) {
        let _ = tr;
        let thick = m.volume().map(|v| v.thickness_factor()).unwrap_or(0.0);
        if thick > 0.0 {
            MaterialKind::Glass { ior }
        } else {
            MaterialKind::ThinWindow { ior }
        }
    } else if metallic >= 1.0 && roughness == 0.0 {
        MaterialKind::Mirror
    } else if metallic >= 1.0 && roughness < 0.5 {
        MaterialKind::GlossyMetal { roughness }
    } else {
        if metallic > 0.0 {
            warnings.push(format!("{what}: metallicFactor {metallic} is ignored; the material is diffuse"));
        }
        MaterialKind::Diffuse
    };

    let mut base_color = Vec3::new(base[0], base[1], base[2]);
    let name = m.name().map(str::to_string).unwrap_or_else(|| what.rsplit(": ").next().unwrap_or(what).to_string());
    let material = |kind: MaterialKind, base_color: Vec3| Material {
        name: name.clone(),
        kind,
        base_color,
        base_color_texture: pbr.base_color_texture().map(|t| t.texture().index() as u32),
        emissive_texture: m.emissive_texture().map(|t| t.texture().index() as u32),
        emission: Vec3::from(emissive) * strength,
        unlit: false,
        base_alpha: base[3],
        alpha_mode,
        double_sided: m.double_sided(),
    };
    if unlit {
        // An unlit surface shows its base colour whatever lights it: here, an emitter of that
        // radiance that reflects nothing (a specular kind stays what the other fields say).
        let kind = if kind.is_specular() { kind } else { MaterialKind::Diffuse };
        let reflectance = if kind.is_specular() { base_color.min(Vec3::ONE) } else { Vec3::ZERO };
        return Ok(Material { emissive_texture: None, emission: base_color, unlit: true, ..material(kind, reflectance) });
    }
    // Energy: reflected plus diffusely transmitted must not exceed 1 in any channel.
    let transmitted = match kind {
        MaterialKind::Translucent { transmission, color } => color * transmission,
        _ => Vec3::ZERO,
    };
    let reflected = match kind {
        MaterialKind::Translucent { transmission, .. } => base_color * (1.0 - transmission),
        _ => base_color,
    };
    if (reflected + transmitted).max_element() > 1.0 {
        warnings.push(format!("{what}: reflectance {:?} (reflected plus transmitted) exceeds 1 and is clamped", (reflected + transmitted).to_array()));
        base_color = base_color.min(Vec3::ONE);
        if let MaterialKind::Translucent { transmission, color } = kind {
            let total = base_color * (1.0 - transmission) + color * transmission;
            let scale = Vec3::ONE / total.max(Vec3::ONE);
            base_color *= scale;
            return Ok(material(MaterialKind::Translucent { transmission, color: color * scale }, base_color));
        }
    }
    Ok(material(kind, base_color))
}

/// Decodes the images when base-colour or emissive textures use them: colour sRGB to linear,
/// alpha as it is (glTF's alpha is linear).
fn read_textures(doc: &gltf::Document, base_dir: Option<&Path>, buffers: &[gltf::buffer::Data], materials: &[Material], source: &str) -> Result<Vec<Texture>, Error> {
    let used = materials.iter().any(|m| m.base_color_texture.is_some() || m.emissive_texture.is_some());
    if !used {
        return Ok(Vec::new());
    }
    let images = gltf::import_images(doc, base_dir, buffers).map_err(|e| Error::new(import_kind(&e), format!("{source}: images"), describe_gltf_error(&e)))?;
    let mut textures = Vec::new();
    for t in doc.textures() {
        let img = &images[t.source().index()];
        let channels = match img.format {
            gltf::image::Format::R8 => 1,
            gltf::image::Format::R8G8 => 2,
            gltf::image::Format::R8G8B8 => 3,
            gltf::image::Format::R8G8B8A8 => 4,
            other => {
                return Err(Error::new(ErrorKind::Unsupported, format!("{source}: textures[{}]", t.index()), format!("image format {other:?} is not supported (8-bit images only)")));
            }
        };
        let texels = img
            .pixels
            .chunks_exact(channels)
            .map(|px| {
                let c = |k: usize| srgb_to_linear(px[k.min(channels - 1).min(2)] as f32 / 255.0);
                if channels < 3 {
                    Vec3::splat(c(0))
                } else {
                    Vec3::new(c(0), c(1), c(2))
                }
            })
            .collect();
        let alpha = (channels == 2 || channels == 4).then(|| img.pixels.chunks_exact(channels).map(|px| px[channels - 1] as f32 / 255.0).collect());
        textures.push(Texture { width: img.width, height: img.height, texels, alpha });
    }
    Ok(textures)
}

/// The GLB container's structure, checked before any gltf code reads it: the gltf crate's GLB
/// parser subtracts unchecked lengths (a header length below 12 overflowed; found by fuzz/).
fn check_glb_container(bytes: &[u8], source: &str) -> Result<(), Error> {
    let bad = |msg: String| Err(Error::new(ErrorKind::Parse, source, format!("invalid GLB container: {msg}")));
    let word = |at: usize| bytes.get(at..at + 4).map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]) as usize);
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return bad(format!("the file is {} bytes, too short for a GLB header", bytes.len()));
    };
    if version != 2 {
        return bad(format!("version {version}; only glTF 2 is supported"));
    }
    if length < 20 || length > bytes.len() {
        return bad(format!("the header declares {length} bytes but the file holds {} (truncated?)", bytes.len()));
    }
    let mut at = 12;
    let mut first = true;
    while at < length {
        let (Some(chunk_len), Some(kind)) = (word(at), bytes.get(at + 4..at + 8)) else {
            return bad(format!("a chunk header at byte {at} runs past the end"));
        };
        if at + 8 + chunk_len > length {
            return bad(format!("the chunk at byte {at} declares {chunk_len} bytes, past the end of the file ({length})"));
        }
        if first && kind != b"JSON" {
            return bad("the first chunk is not JSON".into());
        }
        first = false;
        at += 8 + chunk_len;
    }
    Ok(())
}

/// Checks of the raw JSON before the gltf crate sees it: `extensionsRequired` entries radray
/// cannot honour (named, rather than the crate's less specific message), and POSITION accessor
/// indices out of range, on which gltf-json 1.4's own validation panics (found by
/// tests/fuzz_loader.rs).
fn precheck_json(bytes: &[u8], source: &str) -> Result<(), Error> {
    // Decoded lossily: gltf-json skips unknown fields without checking their UTF-8, so a file with
    // a bad byte in an ignored string still reaches its validation and must be checked here too.
    let text = if bytes.starts_with(b"glTF") {
        match gltf::Glb::from_slice(bytes) {
            Ok(glb) => String::from_utf8_lossy(&glb.json).into_owned(),
            Err(_) => return Ok(()),
        }
    } else {
        String::from_utf8_lossy(bytes).into_owned()
    };
    let Ok(json) = serde_json::from_str::<serde_json::Value>(&text) else { return Ok(()) };
    let accessors = json.get("accessors").and_then(|a| a.as_array()).map_or(0, |a| a.len());
    for (m, mesh) in json.get("meshes").and_then(|m| m.as_array()).into_iter().flatten().enumerate() {
        for (p, prim) in mesh.get("primitives").and_then(|p| p.as_array()).into_iter().flatten().enumerate() {
            if let Some(index) = prim.get("attributes").and_then(|a| a.get("POSITION")).and_then(|i| i.as_u64()) {
                if index as usize >= accessors {
                    return Err(Error::new(
                        ErrorKind::Invalid,
                        format!("{source}: meshes[{m}].primitives[{p}].attributes.POSITION"),
                        format!("accessor {index} does not exist (the file has {accessors})"),
                    ));
                }
            }
        }
    }
    let Some(required) = json.get("extensionsRequired").and_then(|r| r.as_array()) else {
        return Ok(());
    };
    for (i, e) in required.iter().enumerate() {
        let name = e.as_str().unwrap_or("?");
        if COMPRESSION_EXTENSIONS.contains(&name) {
            return Err(Error::new(
                ErrorKind::Unsupported,
                format!("{source}: extensionsRequired[{i}]"),
                format!("required extension {name} is not supported: radray cannot decode compressed geometry; export the file without {name}"),
            ));
        }
        if !SUPPORTED_EXTENSIONS.contains(&name) {
            return Err(Error::new(
                ErrorKind::Unsupported,
                format!("{source}: extensionsRequired[{i}]"),
                format!("required extension {name} is not supported (radray supports {})", SUPPORTED_EXTENSIONS.join(", ")),
            ));
        }
    }
    Ok(())
}

/// Buffer views and accessors must lie inside their buffers; the gltf crate's readers would
/// otherwise index out of range. Checked against declared lengths before anything is read.
fn check_views(doc: &gltf::Document, blob: Option<&[u8]>, source: &str) -> Result<(), Error> {
    for view in doc.views() {
        let end = view.offset() as u64 + view.length() as u64;
        if end > view.buffer().length() as u64 {
            return Err(Error::new(
                ErrorKind::Invalid,
                format!("{source}: bufferViews[{}]", view.index()),
                format!("ends at byte {end}, past the end of buffers[{}] ({} bytes)", view.buffer().index(), view.buffer().length()),
            ));
        }
    }
    if let (Some(blob), Some(first)) = (blob, doc.buffers().next()) {
        if matches!(first.source(), gltf::buffer::Source::Bin) && (blob.len() as u64) < first.length() as u64 {
            return Err(Error::new(ErrorKind::Invalid, format!("{source}: buffers[0]"), format!("declares {} bytes but the GLB's BIN chunk holds {} (truncated file?)", first.length(), blob.len())));
        }
    }
    for acc in doc.accessors() {
        let what = format!("{source}: accessors[{}]", acc.index());
        let count = acc.count() as u64;
        // glTF requires count >= 1; the gltf crate's reader computes count - 1 unchecked (fuzz/).
        if count == 0 {
            return Err(Error::new(ErrorKind::Invalid, what, "count is 0; glTF requires at least 1".to_string()));
        }
        // Sparse accessors (core glTF 2.0; the gltf crate's readers apply them): their index and
        // value arrays must lie inside their views, as the dense part must.
        if let Some(sparse) = acc.sparse() {
            let n = sparse.count() as u64;
            if n == 0 || n > count {
                return Err(Error::new(ErrorKind::Invalid, format!("{what}.sparse"), format!("count {n} must be between 1 and the accessor's count {count}")));
            }
            let index_size = match sparse.indices().index_type() {
                gltf::accessor::sparse::IndexType::U8 => 1,
                gltf::accessor::sparse::IndexType::U16 => 2,
                gltf::accessor::sparse::IndexType::U32 => 4,
            };
            for (part, view, offset, size) in [("indices", sparse.indices().view(), sparse.indices().offset() as u64, index_size), ("values", sparse.values().view(), sparse.values().offset() as u64, acc.size() as u64)] {
                let end = offset + n * size;
                if end > view.length() as u64 {
                    return Err(Error::new(ErrorKind::Invalid, format!("{what}.sparse.{part}"), format!("{n} elements end at byte {end}, past the end of bufferViews[{}] ({} bytes)", view.index(), view.length())));
                }
            }
        }
        // Checked before the view: a sparse accessor with no view is allocated at its count too
        // (a count of 4e9 asked for 32 GB; found by tests/fuzz_loader.rs).
        if count > 3 * MAX_TRIANGLES {
            return Err(Error::new(ErrorKind::TooLarge, format!("{source}: accessors[{}]", acc.index()), format!("count {count} would need more memory than radray will allocate")));
        }
        let Some(view) = acc.view() else { continue };
        let elem = acc.size() as u64;
        let stride = view.stride().map(|s| s as u64).unwrap_or(elem);
        if stride < elem {
            return Err(Error::new(ErrorKind::Invalid, what, format!("bufferViews[{}] has byteStride {stride}, less than the element size {elem}", view.index())));
        }
        let end = acc.offset() as u64 + stride * (count - 1) + elem;
        if end > view.length() as u64 {
            return Err(Error::new(
                ErrorKind::Invalid,
                format!("{source}: accessors[{}]", acc.index()),
                format!("{count} elements end at byte {end}, past the end of bufferViews[{}] ({} bytes)", view.index(), view.length()),
            ));
        }
    }
    Ok(())
}

/// Buffers and images in files beside the scene must be there: a missing one is named (the
/// gltf crate's error names no file).
fn check_external_files(doc: &gltf::Document, base_dir: Option<&Path>, source: &str) -> Result<(), Error> {
    let Some(dir) = base_dir else { return Ok(()) };
    let buffers = doc.as_json().buffers.iter().map(|b| b.uri.as_deref()).enumerate().map(|(i, u)| (format!("buffers[{i}]"), u));
    let images = doc.as_json().images.iter().map(|m| m.uri.as_deref()).enumerate().map(|(i, u)| (format!("images[{i}]"), u));
    for (what, uri) in buffers.chain(images) {
        let Some(uri) = uri.filter(|u| !u.starts_with("data:") && !u.contains("://")) else { continue };
        let path = dir.join(percent_decoded(uri));
        if !path.is_file() {
            return Err(Error::new(ErrorKind::Io, format!("{source}: {what}"), format!("the file it refers to, {}, cannot be found", path.display())));
        }
    }
    Ok(())
}

/// A URI's percent-escapes (`%20`) decoded, as glTF's relative paths are written.
fn percent_decoded(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        match (bytes[i], bytes.get(i + 1).and_then(|&b| hex(b)), bytes.get(i + 2).and_then(|&b| hex(b))) {
            (b'%', Some(h), Some(l)) => {
                out.push((h * 16 + l) as u8);
                i += 3;
            }
            (b, _, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Every image must name its data once, as glTF requires: a `uri`, or a `bufferView` with its
/// `mimeType` (the gltf crate unwraps them unchecked; found by tests/fuzz_loader.rs).
fn check_images(doc: &gltf::Document, source: &str) -> Result<(), Error> {
    for (i, img) in doc.as_json().images.iter().enumerate() {
        let problem = match (&img.uri, &img.buffer_view, &img.mime_type) {
            (Some(_), None, _) | (None, Some(_), Some(_)) => continue,
            (None, None, _) => "has neither a uri nor a bufferView",
            (Some(_), Some(_), _) => "has both a uri and a bufferView",
            (None, Some(_), None) => "has a bufferView but no mimeType",
        };
        return Err(Error::new(ErrorKind::Invalid, format!("{source}: images[{i}]"), problem.to_string()));
    }
    Ok(())
}

fn check_buffer_lengths(doc: &gltf::Document, buffers: &[gltf::buffer::Data], source: &str) -> Result<(), Error> {
    for (b, data) in doc.buffers().zip(buffers) {
        if (data.0.len() as u64) < b.length() as u64 {
            return Err(Error::new(ErrorKind::Invalid, format!("{source}: buffers[{}]", b.index()), format!("declares {} bytes but holds {}", b.length(), data.0.len())));
        }
    }
    Ok(())
}

fn import_kind(e: &gltf::Error) -> ErrorKind {
    match e {
        gltf::Error::Io(_) | gltf::Error::ExternalReferenceInSliceImport => ErrorKind::Io,
        gltf::Error::UnsupportedScheme | gltf::Error::UnsupportedImageEncoding => ErrorKind::Unsupported,
        gltf::Error::Deserialize(_) | gltf::Error::Binary(_) => ErrorKind::Parse,
        _ => ErrorKind::Invalid,
    }
}

fn describe_gltf_error(e: &gltf::Error) -> String {
    match e {
        gltf::Error::Deserialize(j) => format!("invalid glTF JSON: {j}"),
        gltf::Error::Binary(b) => format!("invalid GLB container: {b:?}"),
        gltf::Error::Validation(list) => {
            let items: Vec<String> = list.iter().take(5).map(|(path, err)| format!("{}: {err}", path)).collect();
            format!("invalid glTF: {}", items.join("; "))
        }
        gltf::Error::Io(io) => format!("cannot read a referenced file: {io}"),
        gltf::Error::BufferLength { buffer, expected, actual } => format!("buffers[{buffer}] should hold {expected} bytes but holds {actual}"),
        gltf::Error::MissingBlob => "buffers[0] refers to the GLB's BIN chunk, which is missing".into(),
        other => other.to_string(),
    }
}
