//! `radray info`: what a scene holds and what would be simulated.

use anyhow::Result;
use radray_radiosity::{Prepared, Settings};
use radray_scene::Scene;

pub fn info(scene: &Scene) -> Result<()> {
    out!("scene: {}", scene.source);
    let (min, max) = scene.bounds();
    out!("bounds: {:?} to {:?} (diagonal {:.4} m)", min.to_array(), max.to_array(), scene.diagonal());
    out!("surfaces: {}, triangles: {}", scene.surfaces.len(), scene.triangles.len());
    let mut counts = std::collections::BTreeMap::new();
    for s in &scene.surfaces {
        *counts.entry(scene.materials[s.material as usize].kind.label()).or_insert(0) += 1;
    }
    out!("surfaces by material kind: {}", counts.iter().map(|(k, v)| format!("{k} {v}")).collect::<Vec<_>>().join(", "));
    for m in &scene.materials {
        let mut inputs = Vec::new();
        if m.base_color_texture.is_some() {
            inputs.push("base-colour texture".to_string());
        }
        if m.emissive_texture.is_some() {
            inputs.push("emissive texture".to_string());
        }
        if let radray_scene::AlphaMode::Mask { cutoff } = m.alpha_mode {
            inputs.push(format!("alpha mask at {cutoff}"));
        }
        if m.unlit {
            inputs.push("unlit (emits its base colour)".to_string());
        }
        out!(
            "  material '{}': {}, base colour {:?}{}{}{}",
            m.name,
            m.kind.label(),
            m.base_color.to_array(),
            if m.is_emitter() { format!(", emits radiance {:?}", m.emission.to_array()) } else { String::new() },
            if m.double_sided { ", double-sided" } else { "" },
            if inputs.is_empty() { String::new() } else { format!(", {}", inputs.join(", ")) }
        );
    }
    let emitters: Vec<&str> = scene.surfaces.iter().filter(|s| scene.materials[s.material as usize].is_emitter()).map(|s| s.name.as_str()).collect();
    let none = if scene.lights.is_empty() { "none (the scene renders black)" } else { "none (the punctual lights below light it)" };
    out!("emitters: {}", if emitters.is_empty() { none.to_string() } else { emitters.join(", ") });
    if !scene.lights.is_empty() {
        out!("punctual lights: {}", scene.lights.len());
    }
    for l in &scene.lights {
        let i = l.intensity.to_array();
        let range = l.range.map_or(String::new(), |r| format!(", range {r} m"));
        match l.kind {
            radray_scene::LightKind::Point => out!("  light '{}': point at {:?}, intensity {i:?} W/sr{range}", l.name, l.position.to_array()),
            radray_scene::LightKind::Spot { inner, outer } => out!("  light '{}': spot at {:?} along {:?}, cones {:.1} to {:.1} deg, intensity {i:?} W/sr{range}", l.name, l.position.to_array(), l.direction.to_array(), inner.to_degrees(), outer.to_degrees()),
            radray_scene::LightKind::Directional => out!("  light '{}': directional along {:?}, irradiance {i:?} W/m^2", l.name, l.direction.to_array()),
        }
    }
    match scene.cameras.first() {
        Some(c) => out!("camera: '{}' at {:?} looking {:?}, yfov {:.2} deg", c.name, c.position.to_array(), c.forward.to_array(), c.yfov.to_degrees()),
        None => out!("camera: none (the view frames the bounding box)"),
    }
    if scene.cameras.len() > 1 {
        let names: Vec<&str> = scene.cameras.iter().map(|c| c.name.as_str()).collect();
        out!("cameras: {} (--camera NAME)", names.join(", "));
    }
    for c in &scene.cameras {
        if let Some(a) = &c.animation {
            let fps = crate::farm::DEFAULT_FPS;
            out!("camera '{}' is animated by '{}' from {} to {} s: {} frames at {fps} fps (--camera {} --fps {fps} -o walk.####.exr)", c.name, a.name, a.start, a.end, a.last_frame(fps) + 1, c.name);
        }
    }
    out!("closed enclosure: {}", if radray_radiosity::is_closed(scene) { "yes" } else { "no" });
    let settings = Settings::default();
    out!("{}", Prepared::new(scene, &settings)?.plan_text(scene, &settings));
    for w in scene.warnings.iter().cloned().chain(radray_radiosity::unsupported_material_warnings(scene)).chain(radray_radiosity::scale_warning(scene, &settings)) {
        out!("warning: {w}");
    }
    Ok(())
}
