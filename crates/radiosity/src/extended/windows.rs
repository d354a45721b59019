//! Window form factors (after Wallace, Cohen & Greenberg 1987): thin panes pass light straight
//! through with the slab transmittance T'(theta) = (1-R)/(1+R), in every visibility ray of pass
//! one ([`crate::visibility::segment_pass`]); their reflection R'(theta) is a mirror image. This
//! file decides which triangles are such panes.

use radray_scene::{MaterialKind, Scene};

use super::ExtendedSettings;
use crate::visibility::Panes;

/// The panes of `scene` that visibility passes through: every triangle of a thin-window
/// material, unless windows are forced off (then panes block light in pass one).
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

/// The plan's line for windows, given how many pane surfaces the scene has.
pub(super) fn plan_line(pane_surfaces: usize, settings: &ExtendedSettings) -> String {
    match (pane_surfaces, settings.windows) {
        (0, _) => "window form factors: off (no thin window)".into(),
        (n, true) => format!("window form factors: on ({n} pane surface(s): visibility through them scaled by T'(theta) = (1-R)/(1+R); their reflection R' by mirror images)"),
        (n, false) => format!("window form factors: off (forced; {n} pane(s) block light in pass one)"),
    }
}
