//! The scale the hierarchy solves at: where a scene's detail lies, when that is small in it.
//!
//! A classroom on a 221 m ground under a sky box, a room on a 60 m sunlit quad: the scene's
//! bounding box is many times the rooms the camera looks into. Sizes and thresholds taken as
//! shares of the whole (the smallest element a share of its diagonal, the power a link may
//! carry wrongly a share of what every emitter gives off) then leave the room one node and its
//! links as coarse as the sky's: the public classroom's ceiling came out twice as bright as
//! Mitsuba's.
//!
//! Where the detail (98% of the triangles narrower than a quarter of the scene) lies within a
//! quarter of the scene's diagonal, the scope is *local*: the smallest element is a share of
//! the detail's diagonal L, and the threshold a share of the power that reaches the detail.
//! Away from it both grow with the distance d: light leaving a surface d away reaches the
//! detail weakened by about (L / (L + d))^2 (the inverse square law), so an error there
//! may be (1 + d/L)^2 times larger for the same error in the detail, and its smallest
//! element 1 + d/L times larger. Elsewhere the scope is the *whole* scene and nothing changes.

use glam::{DVec3, Vec3};
use radray_accel::Accel;
use radray_optics::{sampling::cosine_hemisphere, Rng};
use radray_scene::{MaterialKind, Scene};

use crate::luminance;
use crate::mesh::{Face, Mesh};

/// Detail within this share of the scene's diagonal makes the scope local.
pub const LOCAL_SHARE: f64 = 0.25;

/// The detail box is grown by this share of its diagonal on every side: the 1st and 99th
/// percentiles of the centroids cut off the outermost walls' own triangles.
const MARGIN: f64 = 0.1;

/// Rays shot from the emitters to measure the power that reaches the detail.
const POWER_RAYS: usize = 1 << 16;

#[derive(Clone, Copy, Debug)]
pub struct Scope {
    /// The detail's box, grown by [`MARGIN`], where the scope is local.
    region: Option<(DVec3, DVec3)>,
    /// The length sizes refer to (m): the detail's diagonal, or the whole scene's.
    pub length: f64,
    /// The whole scene's diagonal (m).
    pub diagonal: f64,
}

impl Scope {
    /// The whole scene: sizes and thresholds refer to all of it.
    pub fn whole(diagonal: f64) -> Scope {
        Scope { region: None, length: diagonal, diagonal }
    }

    /// The scope of `scene`: local where its detail is small in it (see the module docs).
    pub fn of(scene: &Scene) -> Scope {
        let whole = scene.diagonal() as f64;
        match detail_box(scene) {
            Some((lo, hi)) if ((hi - lo).length() as f64) < LOCAL_SHARE * whole => {
                let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
                let length = (hi - lo).length().max(1e-30);
                let grow = DVec3::splat(MARGIN * length);
                Scope { region: Some((lo - grow, hi + grow)), length, diagonal: whole }
            }
            _ => Scope::whole(whole),
        }
    }

    pub fn is_local(&self) -> bool {
        self.region.is_some()
    }

    /// The detail's box (grown by the margin), where the scope is local.
    pub fn region(&self) -> Option<(DVec3, DVec3)> {
        self.region
    }

    /// How far a sphere at `centre` of `radius` is from the detail (0 within it or for the
    /// whole scene).
    pub fn distance(&self, centre: DVec3, radius: f64) -> f64 {
        self.region.map_or(0.0, |(lo, hi)| ((centre.clamp(lo, hi) - centre).length() - radius).max(0.0))
    }

    /// How many times the threshold a receiver there may carry wrongly: (1 + d/L)^2.
    pub fn tolerance(&self, centre: DVec3, radius: f64) -> f64 {
        let g = self.grade(centre, radius);
        g * g
    }

    /// How many times the smallest element a surface there may be split to: 1 + d/L.
    pub fn grade(&self, centre: DVec3, radius: f64) -> f64 {
        1.0 + self.distance(centre, radius) / self.length
    }

    pub fn contains(&self, p: DVec3) -> bool {
        self.region.is_none_or(|(lo, hi)| p.cmpge(lo).all() && p.cmple(hi).all())
    }

    /// The power (luminance, W) the mesh's emitters give off onto surfaces that scatter it
    /// (reflect, transmit or pass it on specularly) within the scope, estimated by
    /// [`POWER_RAYS`] cosine-distributed rays spread over them by power. A ray ends at the first
    /// surface it meets, a pane included: what passes a window in the detail reaches the
    /// detail anyway. What escapes the scene, or lands on a black face (a sky box's, an
    /// emitter's own), is lost: of a sky box around a room, most.
    pub fn emitted_onto_scatterers(&self, scene: &Scene, mesh: &Mesh, accel: &Accel) -> f64 {
        let power: Vec<f64> = mesh.polygons.iter().map(|p| if p.face == Face::Front { luminance(p.emission.as_dvec3()) * p.area } else { 0.0 }).collect();
        let total: f64 = power.iter().sum();
        if total <= 0.0 {
            return 0.0;
        }
        let scatters = |t: u32, dir: Vec3| {
            let tri = &scene.triangles[t as usize];
            let m = scene.material_of(tri);
            let front = (tri.positions[1] - tri.positions[0]).cross(tri.positions[2] - tri.positions[0]).dot(dir) < 0.0;
            (front || m.two_faced()) && (m.kind.is_specular() || m.base_color.max_element() > 0.0 || matches!(m.kind, MaterialKind::Translucent { .. }))
        };
        let eps = 1e-6 * self.diagonal;
        let far = 4.0 * self.diagonal;
        let mut reached = 0.0;
        for (k, poly) in mesh.polygons.iter().enumerate().filter(|(k, _)| power[*k] > 0.0) {
            let rays = ((POWER_RAYS as f64 * power[k] / total).ceil() as usize).max(4);
            let mut rng = Rng::new(k as u64, mesh.seed, 0x5C0E);
            let own = poly.triangles;
            let (mut hit, mut weight) = (0.0, 0.0);
            for _ in 0..rays {
                let (u, v) = (rng.next_f64(), rng.next_f64());
                // Points uniform in (u, v), weighted by the area density there.
                let w = poly.jacobian(u, v);
                let from = poly.point(u, v) + poly.normal * eps;
                let dir = cosine_hemisphere(poly.normal, rng.next_f64(), rng.next_f64());
                weight += w;
                if let Some(h) = accel.intersect(from.as_vec3(), dir.as_vec3(), far as f32, |t| !own.contains(&t)) {
                    if scatters(h.triangle, dir.as_vec3()) && self.contains(from + dir * h.t as f64) {
                        hit += w;
                    }
                }
            }
            if weight > 0.0 {
                reached += power[k] * hit / weight;
            }
        }
        reached
    }
}

/// The box of the scene's detail: the 1st to 99th percentile, along each axis, of the
/// centroids of the triangles narrower than a quarter of the scene (a ground, a sky box's
/// faces are not the detail). `None` for fewer than 20 such triangles.
pub fn detail_box(scene: &Scene) -> Option<(Vec3, Vec3)> {
    let whole = scene.diagonal();
    let centroids: Vec<Vec3> = scene
        .triangles
        .iter()
        .filter(|t| (t.positions[0].max(t.positions[1]).max(t.positions[2]) - t.positions[0].min(t.positions[1]).min(t.positions[2])).length() < 0.25 * whole)
        .map(|t| (t.positions[0] + t.positions[1] + t.positions[2]) / 3.0)
        .collect();
    let n = centroids.len();
    if n < 20 {
        return None;
    }
    let (mut lo, mut hi) = (Vec3::ZERO, Vec3::ZERO);
    for axis in 0..3 {
        let mut v: Vec<f32> = centroids.iter().map(|c| c[axis]).collect();
        v.sort_by(f32::total_cmp);
        (lo[axis], hi[axis]) = (v[n / 100], v[n - 1 - n / 100]);
    }
    Some((lo, hi))
}
