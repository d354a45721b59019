//! Scale does not matter: the Cornell box modelled in kilometres or in millimetres (the whole
//! scene, camera included, under one scaled parent node) renders the same image, because every
//! size, tolerance and ray offset is relative to the scene's diagonal.

mod common;

use serde_json::json;

fn scaled_cornell(s: f64) -> radray_scene::Scene {
    let (mut doc, bin) = radray_scenegen::scenes::cornell().to_json_and_bin();
    let roots = doc["scenes"][0]["nodes"].clone();
    doc["nodes"].as_array_mut().unwrap().push(json!({"name": "scale", "scale": [s, s, s], "children": roots}));
    let n = doc["nodes"].as_array().unwrap().len() - 1;
    doc["scenes"][0]["nodes"] = json!([n]);
    radray_scene::load_slice(&radray_scenegen::glb_from_parts(&doc, &bin), "scaled.glb", None).unwrap()
}

#[test]
fn same_image_at_a_thousandth_and_ten_thousand_times_the_size() {
    let settings = radray_radiosity::Settings::default();
    let render = radray_trace::RenderSettings::default();
    let base = common::render(&scaled_cornell(1.0), &settings, 64, 64, &render).0.radiosity;
    for s in [1e-3, 1e4] {
        let img = common::render(&scaled_cornell(s), &settings, 64, 64, &render).0.radiosity;
        let cmp = radray_image::metrics::compare(&img, &base, 1, None).unwrap();
        println!("scale {s:e}: mean ratio {:?}, relative RMSE {:.2e}", cmp.mean_ratio, cmp.relative_rmse_all);
        assert!((cmp.mean_ratio - glam::Vec3::ONE).abs().max_element() < 1e-3, "scale {s}: {:?}", cmp.mean_ratio);
        assert!(cmp.relative_rmse_all < 1e-3, "scale {s}: relative RMSE {}", cmp.relative_rmse_all);
    }
}
