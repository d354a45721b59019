//! Window form factors (after Wallace, Cohen & Greenberg 1987): thin panes pass light straight
//! through with the slab transmittance T'(theta) = (1-R)/(1+R), in every visibility ray of pass
//! one ([`crate::visibility::segment_pass`]); their reflection R'(theta) is a mirror image where
//! the pane is flat, and ray-cast where it is curved. This file decides which triangles are
//! panes.

use glam::DVec3;
use radray_scene::{MaterialKind, Scene};

use super::plan::{FLAT_SHADING_COS, MAX_MIRROR_PLANES};
use super::ExtendedSettings;
use crate::visibility::Panes;

/// The panes of `scene` that visibility passes through: every triangle of a thin-window
/// material, unless windows are forced off (then panes block light in pass one). A slab's
/// transmission keeps a ray's direction whatever the pane's shape, so a curved surface of panes
/// (a bay window, a ball, a vase) passes light as a flat one does; only its reflection is
/// ray-cast, as glass is (the ray-cast rows leave out paths that only went straight through
/// panes: [`super::ray_cast::follow`]). Pass two's shadow rays pass the same panes, so that the
/// final gather's direct light and pass one's direct share agree.
pub fn panes(scene: &Scene, settings: &ExtendedSettings) -> Panes {
    let mut panes = Panes::none(scene.triangles.len());
    if settings.windows {
        for (t, tri) in scene.triangles.iter().enumerate() {
            if let MaterialKind::ThinWindow { ior } = scene.material_of(tri).kind {
                panes.ior[t] = ior;
            }
        }
    }
    panes.any = panes.ior.iter().any(|&i| i > 0.0);
    panes
}

/// Per surface: the number of planes its triangles lie in, where it is flat: at most
/// [`MAX_MIRROR_PLANES`] planes, every shading normal within a degree of its face's
/// ([`FLAT_SHADING_COS`]). `None` for a curved surface (more planes, or bent normals), which
/// pass one ray-casts whatever its kind, and for a surface without triangles.
pub fn flat_planes(scene: &Scene) -> Vec<Option<usize>> {
    let tolerance = scene.diagonal() as f64 * 1e-7;
    let mut planes: Vec<Option<Vec<(DVec3, f64)>>> = vec![Some(Vec::new()); scene.surfaces.len()];
    for t in &scene.triangles {
        let Some(found) = planes[t.surface as usize].as_mut() else { continue };
        let n = t.cross().as_dvec3().normalize_or_zero();
        let bent = t.normals.is_some_and(|ns| ns.iter().any(|c| c.as_dvec3().dot(n) <= FLAT_SHADING_COS));
        if bent || n == DVec3::ZERO {
            planes[t.surface as usize] = None;
            continue;
        }
        let corners = t.positions.map(|p| p.as_dvec3());
        let same = |(m, d): &(DVec3, f64)| n.dot(*m) > 1.0 - 1e-9 && corners.iter().all(|c| (m.dot(*c) - d).abs() <= tolerance);
        if !found.iter().any(same) {
            found.push((n, n.dot(corners[0])));
            if found.len() > MAX_MIRROR_PLANES {
                planes[t.surface as usize] = None;
            }
        }
    }
    planes.into_iter().map(|p| p.filter(|f| !f.is_empty()).map(|f| f.len())).collect()
}

/// The plan's line for windows, given how many pane surfaces the scene has.
pub(super) fn plan_line(pane_surfaces: usize, settings: &ExtendedSettings) -> String {
    match (pane_surfaces, settings.windows) {
        (0, _) => "window form factors: off (no thin window)".into(),
        (n, true) => format!("window form factors: on ({n} pane surface(s): visibility through them scaled by T'(theta) = (1-R)/(1+R); their reflection R' by mirror images)"),
        (n, false) => format!("window form factors: off (forced; {n} pane(s) block light in pass one)"),
    }
}
