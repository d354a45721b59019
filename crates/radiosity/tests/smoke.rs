use radray_radiosity::*;
#[test]
fn smoke() {
    for (name, b) in [("par", radray_scenegen::scenes::parallel_plates()), ("perp", radray_scenegen::scenes::perpendicular_plates()), ("cornell", radray_scenegen::scenes::cornell()), ("furnace", radray_scenegen::scenes::furnace(0.5, 1.0))] {
        let scene = radray_scene::load_slice(&b.to_glb(), name, None).unwrap();
        let tris: Vec<_> = scene.triangles.iter().map(|t| t.positions).collect();
        let accel = radray_accel::Accel::new(&tris);
        for m in formfactor::Method::ALL {
            let mut s = Settings::default();
            s.formfactor.method = m;
            let t = std::time::Instant::now();
            let sol = solve(&scene, &accel, &s, &NoProgress).unwrap();
            let rep = report::Report::new(&scene, &sol);
            let f: Vec<String> = rep.surfaces.iter().map(|s| format!("{}:{:.5}/{:.5}", s.name, s.radiosity[0], s.irradiance[0] / std::f64::consts::PI)).collect();
            println!("{name} {:?} {:.2}s elems {} patches {} rays {} it {} err {:.2e} | {}", m, t.elapsed().as_secs_f64(), sol.stats.elements, sol.stats.patches, sol.stats.rays, sol.stats.iterations, sol.stats.error_estimate, if name == "cornell" { String::new() } else { f.join(" ") });
        }
    }
}
