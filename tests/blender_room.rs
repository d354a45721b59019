//! A room made in Blender and exported by Blender's own glTF exporter (issue 16):
//! `scenes/blender-room.glb`, made by `scenes/blender/make_room.py` (a window with a pane, a
//! sun, a point lamp, a spot, an emissive panel, a mirror, a glass ball, a textured floor).
//! radray reads it with nothing unexpected said, its lamps at one scale with its emissive
//! surfaces under `--light-units blender-standard`, and renders it.

mod common;

use glam::Vec3;
use radray_scene::{LightKind, LightUnits, MaterialKind};

fn room() -> radray_scene::Scene {
    radray_scene::load(&common::repo_path("scenes/blender-room.glb")).expect("the Blender room loads")
}

#[test]
fn the_blender_room_loads_with_every_input_read_and_nothing_unexpected_said() {
    let scene = room();
    assert!(scene.from_blender(), "{:?}", scene.generator);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    assert!(radray_radiosity::unsupported_material_warnings(&scene).is_empty());
    let kind = |name: &str| scene.materials.iter().find(|m| m.name == name).unwrap_or_else(|| panic!("no material {name}")).kind;
    assert_eq!(kind("window_glass"), MaterialKind::ThinWindow { ior: 1.5 });
    assert_eq!(kind("glass_ball"), MaterialKind::Glass { ior: 1.5 });
    assert_eq!(kind("mirror"), MaterialKind::Mirror);
    let floor = scene.materials.iter().find(|m| m.name == "wood_floor").unwrap();
    assert!(floor.base_color_texture.is_some() && scene.triangles.iter().filter(|t| scene.material_of(t).name == "wood_floor").all(|t| t.uvs.is_some()));
    let ball = scene.surfaces.iter().position(|s| s.name == "glass_ball").unwrap() as u32;
    assert!(scene.triangles.iter().filter(|t| t.surface == ball).all(|t| t.normals.is_some()), "the ball is smooth-shaded");
    assert_eq!(scene.lights.len(), 3);
    assert_eq!(scene.cameras.len(), 1);
}

/// Blender's exporter wrote the 60 W point lamp as 683 * 60 / (4 pi) "cd" and the sun of
/// strength 8 as 683 * 8 "lux", the panel's strength 4 as emissive radiance 4 (its lighting
/// mode leaves surfaces alone). Read in the exporter's units, the lamps are Cycles' own: 60 /
/// (4 pi) W/sr and 8 W/m^2, the scale of the panel.
#[test]
fn blender_lamps_are_read_at_the_scale_of_its_emissive_surfaces() {
    let mut scene = room();
    let find = |s: &radray_scene::Scene, kind: fn(&LightKind) -> bool| s.lights.iter().find(|l| kind(&l.kind)).unwrap().intensity;
    let point = find(&scene, |k| *k == LightKind::Point);
    assert!((point.x / (683.0 * 60.0 / (4.0 * std::f32::consts::PI)) - 1.0).abs() < 1e-5, "as written: {point}");
    scene.convert_lights(LightUnits::BlenderStandard);
    let (point, sun, spot) = (find(&scene, |k| *k == LightKind::Point), find(&scene, |k| *k == LightKind::Directional), find(&scene, |k| matches!(k, LightKind::Spot { .. })));
    let watts = |p: f32| p / (4.0 * std::f32::consts::PI);
    let close = |a: Vec3, b: Vec3| (a - b).abs().max_element() < 1e-5 * b.max_element();
    assert!(close(point, Vec3::new(1.0, 0.8, 0.6) * watts(60.0)), "{point}");
    assert!(close(spot, Vec3::ONE * watts(120.0)), "{spot}");
    assert!(close(sun, Vec3::new(1.0, 0.93, 0.8) * 8.0), "{sun}");
    let panel = scene.materials.iter().find(|m| m.name == "light_panel").unwrap();
    assert!(close(panel.emission, Vec3::splat(4.0)), "{}", panel.emission);
}

/// The room renders: finite, the sun's patch through the window brighter than the floor beside
/// it, the glass ball's caustic shot from the lamps.
#[test]
fn the_blender_room_renders() {
    let mut scene = room();
    scene.convert_lights(LightUnits::BlenderStandard);
    let settings = radray_radiosity::Settings::draft();
    let (frame, solution) = common::render(&scene, &settings, 96, 96, &radray_trace::RenderSettings::preset(radray_radiosity::Quality::Draft));
    radray_image::png::write(&common::scratch("blender_room").join("room.png"), &frame.combined, 1.0).unwrap();
    assert!(frame.combined.pixels.iter().all(|p| p.is_finite()));
    assert!(solution.stats.caustic_landed > 0, "light through the ball is shot");
    // Floor points in the sun (under the window, towards the room) and out of it, by the
    // solution's direct irradiance: the sun's 8 W/m^2 at 50 degrees through the pane, above the
    // lamps' light elsewhere.
    let floor = scene.surfaces.iter().position(|s| s.name == "floor").unwrap() as u32;
    let tri = scene.triangles.iter().position(|t| t.surface == floor).unwrap() as u32;
    let at = |x: f32, z: f32| solution.surface(tri, Vec3::new(x, 0.0, z), radray_scene::Face::Front, false).map(|p| solution.direct_irradiance()[p.element as usize].x).unwrap();
    let (sun, shade) = (at(0.0, -0.9), at(-1.6, -0.9));
    println!("floor's direct irradiance in the sun {sun:.3}, beside it {shade:.3}");
    assert!(sun > shade + 0.8 * 8.0 * 0.64 * 0.8, "{sun} vs {shade}");
}

/// The committed file is what the committed script makes: Blender (Debian's 3.4, with
/// python3-numpy for its exporter) runs it again, and the two files give radray the same scene
/// (the exporter's PNG bytes and the order and split of a mesh's faces vary between runs; the
/// decoded texels, the vertices and the areas do not).
#[test]
#[cfg_attr(not(has_blender), ignore = "needs Blender: apt-get install blender python3-numpy")]
fn the_script_makes_the_committed_room() {
    let blender = common::tool("blender");
    let out = common::scratch("blender_script").join("room.glb");
    let run = std::process::Command::new(blender).args(["-b", "--factory-startup", "--python"]).arg(common::repo_path("scenes/blender/make_room.py")).arg("--").arg(&out).output().unwrap();
    assert!(out.exists(), "blender did not export the room:\n{}\n{}", String::from_utf8_lossy(&run.stdout), String::from_utf8_lossy(&run.stderr));
    let (made, committed) = (radray_scene::load(&out).unwrap(), room());
    // The same surfaces of the same vertices and area, however the exporter ordered and split
    // their faces (that varies between runs).
    let shape = |s: &radray_scene::Scene| -> Vec<(String, usize, String, String)> {
        s.surfaces
            .iter()
            .enumerate()
            .map(|(i, surface)| {
                let tris: Vec<_> = s.triangles.iter().filter(|t| t.surface == i as u32).collect();
                let mut corners: Vec<String> = tris.iter().flat_map(|t| t.positions.map(|p| format!("{:.5?}", p.to_array()))).collect();
                corners.sort();
                corners.dedup();
                let area: f64 = tris.iter().map(|t| 0.5 * t.cross().length() as f64).sum();
                (surface.name.clone(), tris.len(), corners.join(" "), format!("{area:.5}"))
            })
            .collect()
    };
    assert!(shape(&made) == shape(&committed), "the script's room differs from scenes/blender-room.glb");
    assert_eq!(format!("{:?}", made.materials), format!("{:?}", committed.materials));
    assert_eq!(format!("{:?}", made.lights), format!("{:?}", committed.lights));
    assert_eq!(made.textures.len(), committed.textures.len());
    for (a, b) in made.textures.iter().zip(&committed.textures) {
        assert!(a.texels == b.texels && a.alpha == b.alpha);
    }
}
