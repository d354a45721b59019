//! Defective meshes render without NaN or cracks, each with a warning naming what is wrong:
//! T-junctions, coincident coplanar faces, non-manifold edges.

mod common;

use radray_scenegen::{scenes, CameraDef, GltfBuilder, MaterialDef};
use radray_trace::RenderSettings;

/// A closed lit room whose floor has a T-junction: one half a single quad, the other two quads.
fn room_with(extra: impl FnOnce(&mut GltfBuilder, usize)) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let wall = b.material(MaterialDef::diffuse("wall", [0.6; 3]));
    let lamp = b.material(MaterialDef::emitter("lamp", [0.6; 3], [2.0; 3]));
    let f = scenes::inward_cube_faces(0.5);
    b.quads("walls", &[f[0], f[1], f[4], f[5]], Some(wall));
    b.quads("lamp", &[f[3]], Some(lamp));
    extra(&mut b, wall);
    b.camera(CameraDef { name: "cam".into(), position: [0.0, 0.3, 0.45], forward: [0.0, -0.8, -1.0], up: [0.0, 1.0, 0.0], yfov: 1.2, aspect_ratio: 1.0 });
    b
}

fn t_junction_floor(b: &mut GltfBuilder, m: usize) {
    let y = -0.5;
    b.quads(
        "floor",
        &[
            [[-0.5, y, -0.5], [-0.5, y, 0.5], [0.0, y, 0.5], [0.0, y, -0.5]],
            [[0.0, y, -0.5], [0.0, y, 0.0], [0.5, y, 0.0], [0.5, y, -0.5]],
            [[0.0, y, 0.0], [0.0, y, 0.5], [0.5, y, 0.5], [0.5, y, 0.0]],
        ],
        Some(m),
    );
}

fn check_render(b: &GltfBuilder, expect_warning: &str) {
    let scene = common::scene_from(b, "defect.glb");
    let all = scene.warnings.join("\n");
    assert!(all.contains(expect_warning), "expected a warning about '{expect_warning}', got:\n{all}");
    let (frame, _) = common::render(&scene, &radray_radiosity::Settings::default(), 96, 96, &RenderSettings { samples: 2, edge_samples: 4, smooth: true, ..RenderSettings::default() });
    assert!(frame.combined.pixels.iter().all(|p| p.is_finite()), "a NaN or infinity in the image");
    let misses = frame.element.iter().filter(|&&e| e < 0.0).count();
    assert_eq!(misses, 0, "{misses} pixels looked through a crack of the closed room");
}

#[test]
fn t_junctions_are_named_and_leave_no_crack() {
    check_render(&room_with(t_junction_floor), "T-junction");
}

#[test]
fn coincident_faces_are_named() {
    let b = room_with(|b, m| {
        t_junction_floor(b, m);
        let red = b.material(MaterialDef::diffuse("red", [0.8, 0.1, 0.1]));
        b.quads("rug", &[[[-0.3, -0.5, -0.3], [-0.3, -0.5, 0.1], [0.1, -0.5, 0.1], [0.1, -0.5, -0.3]]], Some(red));
    });
    check_render(&b, "coincident coplanar");
    let scene = common::scene_from(&b, "defect.glb");
    assert!(scene.warnings.iter().any(|w| w.contains("'floor'") && w.contains("'rug'") || w.contains("'rug'") && w.contains("'floor'")), "{:?}", scene.warnings);
}

#[test]
fn non_manifold_edges_are_named() {
    let b = room_with(|b, m| {
        t_junction_floor(b, m);
        // A fin of two quads standing on one edge: with the floor's... own edge shared thrice.
        b.quads("fin", &[[[-0.2, -0.5, 0.0], [-0.2, 0.0, 0.0], [0.2, 0.0, 0.0], [0.2, -0.5, 0.0]], [[0.2, -0.5, 0.0], [0.2, 0.0, 0.0], [-0.2, 0.0, 0.0], [-0.2, -0.5, 0.0]], [[-0.2, 0.0, 0.0], [-0.2, 0.0, 0.3], [0.2, 0.0, 0.3], [0.2, 0.0, 0.0]]], Some(m));
    });
    check_render(&b, "non-manifold");
}
