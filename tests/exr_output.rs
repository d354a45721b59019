//! The EXR as compositors and pipelines read it: the beauty as plain `R`, `G`, `B`, `A`
//! (premultiplied, alpha the pixel's coverage), the layers after it, the header's
//! chromaticities, software, settings and camera matrices (a known world point lands on its
//! pixel), planar depth, the compression and half options, the same bytes at any thread count;
//! and the file as OpenImageIO and Blender read it.
//!
//! OpenImageIO (`openimageio-tools`) and Blender are not part of the Rust toolchain: where one
//! is missing its tests are built ignored, with a reason `cargo test` prints (build.rs), unless
//! `RADRAY_REQUIRE_TOOLS=1` (which `.ci/run` sets after installing them) makes them run, and
//! a missing tool a failure.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{Vec3, Vec4};
use radray_scenegen::{CameraDef, GltfBuilder, MaterialDef};

/// Where the marker's centre is, in world space.
const MARKER: [f32; 3] = [0.5, 0.4, -0.5];
const SIZE: usize = 96;

fn radray() -> Command {
    Command::new(env!("CARGO_BIN_EXE_radray"))
}

fn run(cmd: &mut Command) -> (i32, String) {
    let out = cmd.output().expect("radray runs");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// An open scene: a grey floor and, above it off the view's axis, a small bright square facing
/// the camera; the camera is rolled and looks down at the floor, and sees the sky past its far
/// edge.
fn marker_scene(dir: &Path) -> PathBuf {
    let mut b = GltfBuilder::new();
    let grey = b.material(MaterialDef::diffuse("floor", [0.5; 3]));
    let light = b.material(MaterialDef::emitter("marker", [0.0; 3], [40.0; 3]));
    b.quads("floor", &[radray_scenegen::scenes::facing([[-1.5, 0.0, -1.5], [1.5, 0.0, -1.5], [1.5, 0.0, 1.5], [-1.5, 0.0, 1.5]], [0.0, 1.0, 0.0])], Some(grey));
    let camera = Vec3::new(0.0, 1.2, 2.5);
    let m = Vec3::from_array(MARKER);
    // A square of 6 cm across the line of sight.
    let towards = (camera - m).normalize();
    let u = towards.cross(Vec3::Y).normalize() * 0.03;
    let v = u.cross(towards).normalize() * 0.03;
    let quad = [m - u - v, m + u - v, m + u + v, m - u + v].map(|p| p.to_array());
    b.quads("marker", &[radray_scenegen::scenes::facing(quad, camera.to_array())], Some(light));
    b.camera(CameraDef { name: "rolled".into(), position: camera.to_array(), forward: [0.0, -0.9, -2.5], up: [0.25, 1.0, 0.0], yfov: 0.8, aspect_ratio: 1.0 });
    let path = dir.join("marker.glb");
    std::fs::write(&path, b.to_glb()).unwrap();
    path
}

fn render(scene: &Path, out: &Path, extra: &[&str]) {
    let (code, err) = run(radray().arg("render").arg(scene).args(["--width", &SIZE.to_string(), "--quality", "draft", "-o"]).arg(out).args(extra));
    assert_eq!(code, 0, "{err}");
}

fn channel<'a>(channels: &'a [(String, Vec<f32>)], name: &str) -> &'a [f32] {
    &channels.iter().find(|(n, _)| n == name).unwrap_or_else(|| panic!("no channel {name}")).1
}

/// `p · M` for OpenEXR's row-major matrices of row vectors.
fn times(p: Vec3, m: &[f32; 16]) -> Vec4 {
    let v = [p.x, p.y, p.z, 1.0];
    Vec4::from_array(std::array::from_fn(|j| (0..4).map(|i| v[i] * m[i * 4 + j]).sum()))
}

#[test]
fn the_beauty_is_premultiplied_rgba_with_coverage_and_the_camera_matrices_place_a_known_point() {
    let dir = common::scratch("exr_marker");
    let scene = marker_scene(&dir);
    let exr = dir.join("marker.exr");
    render(&scene, &exr, &[]);
    let (w, h, channels) = radray_image::exr_io::read_channels(&exr).unwrap();
    assert_eq!((w, h), (SIZE, SIZE));
    let (r, g, b, a, depth) = (channel(&channels, "R"), channel(&channels, "G"), channel(&channels, "B"), channel(&channels, "A"), channel(&channels, "depth.Z"));
    assert!(!channels.iter().any(|(n, _)| n.starts_with("combined.")), "the combined image is the beauty, not a layer too");

    // Coverage: the sky is transparent and black, with the documented finite depth; the floor
    // is opaque; its far edge is partly covered, and there colour is premultiplied (at most
    // alpha times the brightest opaque floor pixel near it).
    let (mut sky, mut opaque, mut partial) = (0, 0, 0);
    for i in 0..w * h {
        assert!(a[i].is_finite() && (0.0..=1.0).contains(&a[i]), "alpha {} at {i}", a[i]);
        if a[i] == 0.0 {
            sky += 1;
            assert_eq!((r[i], g[i], b[i]), (0.0, 0.0, 0.0), "nothing seen, no colour");
            assert_eq!(depth[i], radray_trace::BACKGROUND_DEPTH);
        } else if a[i] == 1.0 {
            opaque += 1;
            assert!(depth[i] < 10.0);
        } else if r[i] < 1.0 {
            // Partly covered floor (the marker's edge pixels, far brighter, are left out).
            partial += 1;
            let (x, y) = (i % w, i / w);
            let below = (y + 1..(y + 4).min(h)).map(|yy| r[yy * w + x]).fold(0.0f32, f32::max);
            assert!(r[i] <= a[i] * below * 1.5 + 1e-6, "pixel ({x}, {y}): red {} with alpha {} beside opaque {below}", r[i], a[i]);
        }
    }
    println!("{sky} sky pixels, {opaque} opaque, {partial} partly covered");
    assert!(sky > w * 3 && opaque > w * h / 2 && partial >= w / 2, "{sky} / {opaque} / {partial}");
    assert!(depth.iter().all(|d| d.is_finite()));

    // The header.
    let meta = exr::meta::MetaData::read_from_file(&exr, false).unwrap();
    let header = &meta.headers[0];
    let chroma = header.shared_attributes.chromaticities.expect("chromaticities");
    assert_eq!((chroma.red.0, chroma.red.1, chroma.green.0, chroma.blue.1, chroma.white.0, chroma.white.1), (0.64, 0.33, 0.30, 0.06, 0.3127, 0.3290), "Rec. 709 primaries, D65");
    let software = header.own_attributes.software_name.as_ref().expect("software").to_string();
    assert!(software.starts_with("radray ") && software.contains(env!("CARGO_PKG_VERSION")), "{software}");
    let settings = header.own_attributes.other.get(&exr::meta::attribute::Text::from("renderSettings")).expect("renderSettings");
    let settings = format!("{settings:?}");
    assert!(settings.contains("marker.glb") && settings.contains("rolled") && settings.contains("96x96"), "{settings}");
    let to_camera = header.own_attributes.world_to_camera.expect("worldToCamera");
    let to_ndc = header.own_attributes.world_to_normalized_device.expect("worldToNDC");

    // The marker's centre, through worldToNDC, lands on the bright pixels' centroid; through
    // worldToCamera, its z is the planar depth there (+z looks into the scene).
    let p = times(Vec3::from_array(MARKER), &to_ndc);
    let (px, py) = (p.x / p.w * w as f32, p.y / p.w * h as f32);
    let (mut sx, mut sy, mut sw) = (0.0f32, 0.0f32, 0.0f32);
    for i in 0..w * h {
        if r[i] > 5.0 {
            sx += r[i] * ((i % w) as f32 + 0.5);
            sy += r[i] * ((i / w) as f32 + 0.5);
            sw += r[i];
        }
    }
    assert!(sw > 0.0, "the marker is seen");
    let (cx, cy) = (sx / sw, sy / sw);
    println!("marker: projected to ({px:.2}, {py:.2}), seen at ({cx:.2}, {cy:.2})");
    assert!((px - cx).abs() < 0.5 && (py - cy).abs() < 0.5, "projected ({px}, {py}), seen ({cx}, {cy})");
    let z = times(Vec3::from_array(MARKER), &to_camera);
    let at = (cy as usize) * w + cx as usize;
    assert!(z.z > 0.0 && (z.z - depth[at]).abs() < 0.02, "camera-space z {} against depth {}", z.z, depth[at]);
    // Depth is planar: a floor pixel's depth is the camera-space z of the floor point it sees.
    let floor_pixel = (h - 3) * w + 5;
    let view = radray_trace::View::new(&radray_scene::load(&scene).unwrap().cameras[0], w, h);
    let d = view.direction(5.5, (h - 3) as f32 + 0.5);
    let hit = view.position + d * (-view.position.y / d.y);
    let zc = times(hit, &to_camera).z;
    assert!((zc - depth[floor_pixel]).abs() < 1e-3 * zc, "floor: camera z {zc}, depth {}", depth[floor_pixel]);
}

#[test]
fn compression_half_and_the_same_bytes_at_any_thread_count() {
    let dir = common::scratch("exr_options");
    let scene = marker_scene(&dir);
    let sized = |name: &str, extra: &[&str]| -> (PathBuf, u64) {
        let path = dir.join(name);
        render(&scene, &path, extra);
        let size = std::fs::metadata(&path).unwrap().len();
        (path, size)
    };
    let (zip, zip_size) = sized("zip.exr", &["--threads", "2"]);
    let (zip1, _) = sized("zip1.exr", &["--threads", "1"]);
    assert!(std::fs::read(&zip).unwrap() == std::fs::read(&zip1).unwrap(), "one thread and two write the same bytes");
    let (again, _) = sized("again.exr", &["--threads", "2"]);
    assert!(std::fs::read(&zip).unwrap() == std::fs::read(&again).unwrap(), "two runs write the same bytes");
    let (none, none_size) = sized("none.exr", &["--exr-compression", "none"]);
    let (piz, piz_size) = sized("piz.exr", &["--exr-compression", "piz"]);
    let (dwaa, dwaa_size) = sized("dwaa.exr", &["--exr-compression", "dwaa"]);
    let (half, half_size) = sized("half.exr", &["--half"]);
    println!("bytes: none {none_size}, zip {zip_size}, piz {piz_size}, dwaa {dwaa_size}, zip + half {half_size}");
    assert!(zip_size < none_size && piz_size < none_size && dwaa_size < zip_size && half_size < zip_size);
    let (_, _, reference) = radray_image::exr_io::read_channels(&zip).unwrap();
    for (path, lossless) in [(&none, true), (&piz, true), (&dwaa, false), (&half, false)] {
        let (_, _, channels) = radray_image::exr_io::read_channels(path).unwrap();
        for (name, data) in &channels {
            let want = channel(&reference, name);
            // OpenEXR's DWA compresses lossily every channel named R, G, B or Y (luminance),
            // whatever its layer: so `normal.Y` too.
            let colour = name.len() == 1 || ["radiosity.", "direct.", "specular.", "albedo."].iter().any(|l| name.starts_with(l)) || (path == &dwaa && name == "normal.Y");
            if lossless || !colour {
                assert!(data.iter().zip(want).all(|(a, b)| a.to_bits() == b.to_bits()), "{}: {name} is not exact", path.display());
            } else {
                // Half keeps 11 bits; DWAA is lossy on colour only.
                let tolerance = if path == &half { 1e-3 } else { 0.1 };
                let worst = data.iter().zip(want).map(|(a, b)| (a - b).abs() / b.abs().max(0.05)).fold(0.0f32, f32::max);
                assert!(worst < tolerance, "{}: {name} off by {worst}", path.display());
            }
        }
    }
    // --half: colour channels are 16-bit, data channels 32-bit.
    let meta = exr::meta::MetaData::read_from_file(&half, false).unwrap();
    for c in &meta.headers[0].channels.list {
        let name = c.name.to_string();
        let data = name.starts_with("depth.") || name.starts_with("normal.") || name.starts_with("element.");
        let want = if data { exr::meta::attribute::SampleType::F32 } else { exr::meta::attribute::SampleType::F16 };
        assert_eq!(c.sample_type, want, "{name}");
    }
    let (code, err) = run(radray().arg("render").arg(&scene).args(["--exr-compression", "b44", "-o"]).arg(dir.join("x.exr")));
    assert_eq!(code, 1);
    assert!(err.contains("b44"), "{err}");
}

#[test]
#[cfg_attr(not(has_oiiotool), ignore = "needs OpenImageIO's tools: apt-get install openimageio-tools")]
fn openimageio_reads_the_beauty_as_rgba_and_the_layers_after_it() {
    let (iinfo, oiiotool) = (common::tool("iinfo"), common::tool("oiiotool"));
    let dir = common::scratch("exr_oiio");
    let exr = dir.join("marker.exr");
    render(&marker_scene(&dir), &exr, &[]);
    let info = Command::new(iinfo).arg("-v").arg(&exr).output().unwrap();
    let info = String::from_utf8_lossy(&info.stdout);
    println!("{info}");
    let list = info.lines().find_map(|l| l.trim().strip_prefix("channel list: ")).expect("a channel list");
    assert!(list.starts_with("R, G, B, A, "), "the beauty comes first: {list}");
    for layer in ["radiosity.R", "depth.Z", "normal.X", "albedo.R", "element.id"] {
        assert!(list.contains(layer), "{layer} in {list}");
    }
    for attribute in ["chromaticities: 0.64, 0.33, 0.3, 0.6, 0.15, 0.06, 0.3127, 0.329", "software: \"radray", "worldToCamera:", "worldToNDC:", "renderSettings:", "compression: \"zip\""] {
        assert!(info.contains(attribute), "{attribute} in {info}");
    }
    // Its pixels, as oiiotool reads the beauty, are the file's.
    let dump = Command::new(&oiiotool).arg("--dumpdata").arg(&exr).output().unwrap();
    assert!(dump.status.success());
    let dump = String::from_utf8_lossy(&dump.stdout);
    let (_, _, channels) = radray_image::exr_io::read_channels(&exr).unwrap();
    let mut checked = 0;
    for line in dump.lines().filter_map(|l| l.trim().strip_prefix("Pixel (")) {
        let (at, values) = line.split_once("):").unwrap();
        let (x, y) = at.split_once(", ").unwrap();
        let i = y.parse::<usize>().unwrap() * SIZE + x.parse::<usize>().unwrap();
        let values: Vec<f32> = values.split_whitespace().map(|v| v.parse().unwrap()).collect();
        for (c, name) in ["R", "G", "B", "A"].iter().enumerate() {
            let want = channel(&channels, name)[i];
            assert!((values[c] - want).abs() <= 1e-6 * want.abs().max(1.0), "pixel {i} {name}: oiiotool {} against {want}", values[c]);
        }
        checked += 1;
    }
    assert_eq!(checked, SIZE * SIZE);
}

#[test]
#[cfg_attr(not(has_blender), ignore = "needs Blender: apt-get install blender python3-numpy")]
fn blender_reads_the_beauty_as_combined_and_the_layers_as_passes() {
    let blender = common::tool("blender");
    let dir = common::scratch("exr_blender");
    let exr = dir.join("marker.exr");
    render(&marker_scene(&dir), &exr, &[]);
    let script = dir.join("passes.py");
    std::fs::write(
        &script,
        "import bpy, sys\n\
         image = bpy.data.images.load(sys.argv[sys.argv.index('--') + 1])\n\
         scene = bpy.context.scene\n\
         scene.use_nodes = True\n\
         node = scene.node_tree.nodes.new('CompositorNodeImage')\n\
         node.image = image\n\
         print('TYPE', image.type)\n\
         print('OUTPUTS', ','.join(o.name for o in node.outputs))\n",
    )
    .unwrap();
    let out = Command::new(blender).args(["-b", "--factory-startup", "--python"]).arg(&script).arg("--").arg(&exr).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    let outputs = text.lines().find_map(|l| l.strip_prefix("OUTPUTS ")).unwrap_or_else(|| panic!("no outputs: {text}"));
    println!("Blender's Image node: {outputs}");
    assert!(text.contains("TYPE MULTILAYER"), "{text}");
    let outputs: Vec<&str> = outputs.split(',').collect();
    assert_eq!(&outputs[..2], ["Combined", "Alpha"], "the beauty is Blender's Combined pass");
    for pass in ["radiosity", "direct", "depth", "normal", "albedo"] {
        assert!(outputs.contains(&pass), "pass {pass} in {outputs:?}");
    }
}
