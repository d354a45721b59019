//! Watertight ray/triangle intersection (Woop, Benthin & Wald, JCGT 2013).

use glam::{Vec2, Vec3A};

/// A ray prepared for the watertight test: its shear constants and permuted axes.
#[derive(Clone, Copy, Debug)]
pub struct WatertightRay {
    org: Vec3A,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl WatertightRay {
    pub fn new(org: Vec3A, dir: Vec3A) -> Self {
        let a = dir.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        WatertightRay { org, kx, ky, kz, sx: dir[kx] / dir[kz], sy: dir[ky] / dir[kz], sz: 1.0 / dir[kz] }
    }

    /// The distance `t` and the barycentric weights of vertices 1 and 2, or `None` on a miss.
    /// Edges shared by two triangles are hit by exactly one of them (or both), never neither.
    #[inline]
    pub fn intersect(&self, tri: &[Vec3A; 3]) -> Option<(f32, Vec2)> {
        let a = tri[0] - self.org;
        let b = tri[1] - self.org;
        let c = tri[2] - self.org;
        let (kx, ky, kz) = (self.kx, self.ky, self.kz);
        let ax = a[kx] - self.sx * a[kz];
        let ay = a[ky] - self.sy * a[kz];
        let bx = b[kx] - self.sx * b[kz];
        let by = b[ky] - self.sy * b[kz];
        let cx = c[kx] - self.sx * c[kz];
        let cy = c[ky] - self.sy * c[kz];
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == 0.0 || v == 0.0 || w == 0.0 {
            // Fall back to double precision on edges, as the paper does.
            u = (cx as f64 * by as f64 - cy as f64 * bx as f64) as f32;
            v = (ax as f64 * cy as f64 - ay as f64 * cx as f64) as f32;
            w = (bx as f64 * ay as f64 - by as f64 * ax as f64) as f32;
        }
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        let az = self.sz * a[kz];
        let bz = self.sz * b[kz];
        let cz = self.sz * c[kz];
        let t = (u * az + v * bz + w * cz) / det;
        if !t.is_finite() {
            return None;
        }
        Some((t, Vec2::new(v / det, w / det)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_inside_and_misses_outside() {
        let tri = [Vec3A::new(0.0, 0.0, 1.0), Vec3A::new(1.0, 0.0, 1.0), Vec3A::new(0.0, 1.0, 1.0)];
        let ray = WatertightRay::new(Vec3A::new(0.25, 0.25, 0.0), Vec3A::Z);
        let (t, bary) = ray.intersect(&tri).expect("hit");
        assert!((t - 1.0).abs() < 1e-6);
        assert!((bary - Vec2::new(0.25, 0.25)).length() < 1e-6);
        let miss = WatertightRay::new(Vec3A::new(0.75, 0.75, 0.0), Vec3A::Z);
        assert!(miss.intersect(&tri).is_none());
    }

    #[test]
    fn shared_edge_is_never_missed() {
        // Two triangles sharing the diagonal of a unit square; rays along the diagonal must hit one.
        let t1 = [Vec3A::new(0.0, 0.0, 1.0), Vec3A::new(1.0, 0.0, 1.0), Vec3A::new(1.0, 1.0, 1.0)];
        let t2 = [Vec3A::new(0.0, 0.0, 1.0), Vec3A::new(1.0, 1.0, 1.0), Vec3A::new(0.0, 1.0, 1.0)];
        for k in 1..1000 {
            let s = k as f32 / 1000.0;
            let ray = WatertightRay::new(Vec3A::new(s, s, 0.0), Vec3A::Z);
            assert!(ray.intersect(&t1).is_some() || ray.intersect(&t2).is_some(), "slipped through at {s}");
        }
    }
}
