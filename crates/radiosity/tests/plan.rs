//! The plan simulates only what a scene calls for, and says so: each effect on or off, why.

use radray_radiosity::extended::{ExtendedSettings, MirrorMethod, Plan};
use radray_radiosity::mesh::Mesh;
use radray_radiosity::Settings;
use radray_scenegen::{scenes, GltfBuilder, MaterialDef};

fn plan_of(builder: &GltfBuilder, extended: ExtendedSettings) -> Plan {
    let scene = radray_scene::load_slice(&builder.to_glb(), "plan.glb", None).unwrap();
    let mesh = Mesh::build(&scene, Settings::default().sizes);
    Plan::new(&scene, &mesh, &extended)
}

fn line<'a>(plan: &'a Plan, effect: &str) -> &'a str {
    plan.lines.iter().find(|l| l.starts_with(effect)).map(String::as_str).unwrap_or_else(|| panic!("no line for {effect}: {:?}", plan.lines))
}

#[test]
fn a_diffuse_scene_gets_the_classical_path() {
    let plan = plan_of(&scenes::cornell(), ExtendedSettings::default());
    assert!(!plan.has_extended() && !plan.has_windows() && !plan.any_specular);
    assert_eq!(line(&plan, "diffuse transmission"), "diffuse transmission: off (no translucent material)");
    assert_eq!(line(&plan, "window form factors"), "window form factors: off (no thin window)");
    assert_eq!(line(&plan, "mirror images"), "mirror images: off (no planar mirror or pane)");
    assert_eq!(line(&plan, "ray-cast"), "ray-cast extended form factors: off (no glass, glossy metal or curved mirror)");
}

#[test]
fn each_specular_surface_gets_exactly_one_method() {
    let plan = plan_of(&scenes::cornell_mirror_glass(), ExtendedSettings::default());
    assert_eq!(plan.reflectors.len(), 1, "the mirror, by image");
    let real: Vec<&str> = plan.objects.iter().filter(|o| !o.relay).map(|o| o.name.as_str()).collect();
    let relays: Vec<&str> = plan.objects.iter().filter(|o| o.relay).map(|o| o.name.as_str()).collect();
    assert_eq!(real, ["glass_sphere"], "the sphere, by ray casting");
    // The mirror relays ray-cast paths on their way to the sphere, aimed at the sphere's image.
    assert_eq!(relays, ["mirror"]);
    assert_eq!(plan.objects[1].targets.len(), 1);
    assert!((plan.objects[1].targets[0].0.x - (0.002 - plan.objects[0].centre.x)).abs() < 1e-4, "the sphere mirrored in the plane x = 1 mm");
    assert!(line(&plan, "mirror images").starts_with("mirror images: on (mirror: 1 reflector face(s); 1 chain(s)"), "{}", line(&plan, "mirror images"));
    // Forcing the mirror to ray casting moves it there, and out of the images.
    let plan = plan_of(&scenes::cornell_mirror_glass(), ExtendedSettings { mirror_method: MirrorMethod::RayCast, ..ExtendedSettings::default() });
    assert!(plan.reflectors.is_empty());
    assert_eq!(plan.objects.iter().filter(|o| !o.relay).count(), 2);
    assert!(plan.objects.iter().all(|o| !o.relay));
    // And every effect can be forced off.
    let off = ExtendedSettings { mirror_images: false, ray_cast: false, windows: false, translucency: false, ..ExtendedSettings::default() };
    let plan = plan_of(&scenes::window_room(), off);
    assert!(!plan.has_extended() && !plan.has_windows());
    assert!(line(&plan, "window form factors").contains("forced"));
    assert!(line(&plan, "mirror images").contains("forced"));
}

#[test]
fn a_mirror_facing_nothing_is_skipped() {
    // A mirror outside the furnace, facing away from it.
    let mut b = scenes::furnace(0.5, 1.0);
    let mirror = b.material(MaterialDef::mirror("mirror", [0.9; 3]));
    b.quads("lonely_mirror", &[scenes::facing([[2.0, -0.2, -0.2], [2.0, 0.2, -0.2], [2.0, 0.2, 0.2], [2.0, -0.2, 0.2]], [5.0, 0.0, 0.0])], Some(mirror));
    let plan = plan_of(&b, ExtendedSettings::default());
    assert!(plan.reflectors.is_empty() && plan.chains.is_empty());
    assert!(line(&plan, "mirror images").contains("skipped lonely_mirror"), "{:?}", plan.lines);
}

#[test]
fn panes_are_windows_and_reflectors() {
    let plan = plan_of(&scenes::window_room(), ExtendedSettings::default());
    assert!(plan.has_windows());
    assert_eq!(plan.reflectors.len(), 2, "both faces of the pane reflect R'");
    assert!(plan.reflectors.iter().all(|r| r.pane_ior == Some(1.5)));
    assert!(line(&plan, "window form factors").starts_with("window form factors: on (1 pane surface(s)"));
}
