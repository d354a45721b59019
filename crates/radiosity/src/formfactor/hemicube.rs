//! The hemicube (Cohen & Greenberg 1985): around each receiver point, five faces of a cube are
//! rendered as item buffers of patch ids with a z-buffer, and each pixel adds its delta form
//! factor to the patch it shows. Delta form factors here are exact (each pixel's square
//! integrated by the contour integral, so they sum to 1), and aliasing is fought by rendering
//! one hemicube per receiver quadrature point, each turned by a random angle about the normal.

use glam::{DVec2, DVec3};

use super::{patch_polygon, point_polygon_form_factor, receiver_points, sparse, Context, Row, SALT_RECEIVER};
use radray_optics::Rng;

/// Exact delta form factors of a hemicube's pixels at one resolution.
pub struct HemicubeTables {
    pub resolution: u32,
    /// `resolution^2` values for the top face, row-major.
    top: Vec<f64>,
    /// `resolution * resolution / 2` values for one side face (rows from the horizon up).
    side: Vec<f64>,
}

impl HemicubeTables {
    pub fn new(resolution: u32) -> HemicubeTables {
        let r = resolution.max(2) & !1;
        let half = r / 2;
        let n = DVec3::Z;
        let step = 2.0 / r as f64;
        let mut top = Vec::with_capacity((r * r) as usize);
        for j in 0..r {
            for i in 0..r {
                let (a0, c0) = (-1.0 + i as f64 * step, -1.0 + j as f64 * step);
                let (a1, c1) = (a0 + step, c0 + step);
                let sq = [DVec3::new(a0, c0, 1.0), DVec3::new(a1, c0, 1.0), DVec3::new(a1, c1, 1.0), DVec3::new(a0, c1, 1.0)];
                top.push(point_polygon_form_factor(DVec3::ZERO, n, &sq));
            }
        }
        // A side face: the plane x = 1, a along y in [-1, 1], c along z (the normal) in [0, 1].
        let cstep = 1.0 / half as f64;
        let mut side = Vec::with_capacity((r * half) as usize);
        for j in 0..half {
            for i in 0..r {
                let (a0, c0) = (-1.0 + i as f64 * step, j as f64 * cstep);
                let (a1, c1) = (a0 + step, c0 + cstep);
                let sq = [DVec3::new(1.0, a0, c0), DVec3::new(1.0, a1, c0), DVec3::new(1.0, a1, c1), DVec3::new(1.0, a0, c1)];
                side.push(point_polygon_form_factor(DVec3::ZERO, n, &sq));
            }
        }
        HemicubeTables { resolution: r, top, side }
    }

    /// The sum of all delta form factors: 1 up to rounding.
    pub fn total(&self) -> f64 {
        self.top.iter().sum::<f64>() + 4.0 * self.side.iter().sum::<f64>()
    }
}

/// One face being rendered: its camera frame and buffers.
struct FaceBuffer {
    right: DVec3,
    up: DVec3,
    forward: DVec3,
    /// The face's image region in (a, c): a in [-1, 1], c in [c_min, 1].
    c_min: f64,
    width: usize,
    height: usize,
    depth: Vec<f64>,
    item: Vec<u32>,
}

const NO_ITEM: u32 = u32::MAX;

impl FaceBuffer {
    fn new(right: DVec3, up: DVec3, forward: DVec3, c_min: f64, width: usize, height: usize) -> Self {
        FaceBuffer { right, up, forward, c_min, width, height, depth: vec![f64::INFINITY; width * height], item: vec![NO_ITEM; width * height] }
    }

    /// Rasterises the convex planar polygon `poly` (world space) seen from `x` as `item`.
    fn draw(&mut self, x: DVec3, poly: &[DVec3], item: u32, near: f64) {
        let cam: Vec<DVec3> = poly.iter().map(|p| {
            let d = *p - x;
            DVec3::new(self.right.dot(d), self.up.dot(d), self.forward.dot(d))
        }).collect();
        if cam.iter().all(|q| q.z <= near) {
            return;
        }
        // Clip to z >= near.
        let mut clipped: Vec<DVec3> = Vec::with_capacity(cam.len() + 2);
        for i in 0..cam.len() {
            let (a, b) = (cam[i], cam[(i + 1) % cam.len()]);
            if a.z >= near {
                clipped.push(a);
            }
            if (a.z >= near) != (b.z >= near) {
                let s = (near - a.z) / (b.z - a.z);
                clipped.push(a + (b - a) * s);
            }
        }
        if clipped.len() < 3 {
            return;
        }
        let proj: Vec<DVec2> = clipped.iter().map(|q| DVec2::new(q.x / q.z, q.y / q.z)).collect();
        // Plane of the polygon in camera space, for per-pixel depth along (a, c, 1).
        let m = (clipped[1] - clipped[0]).cross(clipped[2] - clipped[0]);
        let m = if m.length_squared() > 0.0 { m } else { return };
        let md = m.dot(clipped[0]);
        let area2: f64 = (0..proj.len()).map(|i| proj[i].perp_dot(proj[(i + 1) % proj.len()])).sum();
        if area2 == 0.0 {
            return;
        }
        let sign = area2.signum();
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for p in &proj {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let sx = self.width as f64 / 2.0;
        let sy = self.height as f64 / (1.0 - self.c_min);
        let i0 = (((lo.x + 1.0) * sx).floor().max(0.0)) as usize;
        let i1 = (((hi.x + 1.0) * sx).ceil().min(self.width as f64)) as usize;
        let j0 = (((lo.y - self.c_min) * sy).floor().max(0.0)) as usize;
        let j1 = (((hi.y - self.c_min) * sy).ceil().min(self.height as f64)) as usize;
        for j in j0..j1 {
            let c = self.c_min + (j as f64 + 0.5) / sy;
            for i in i0..i1 {
                let a = -1.0 + (i as f64 + 0.5) / sx;
                let p = DVec2::new(a, c);
                let inside = (0..proj.len()).all(|k| {
                    let (e0, e1) = (proj[k], proj[(k + 1) % proj.len()]);
                    (e1 - e0).perp_dot(p - e0) * sign >= 0.0
                });
                if !inside {
                    continue;
                }
                let denom = m.dot(DVec3::new(a, c, 1.0));
                if denom == 0.0 {
                    continue;
                }
                let t = md / denom;
                let idx = j * self.width + i;
                if t > 0.0 && t < self.depth[idx] {
                    self.depth[idx] = t;
                    self.item[idx] = item;
                }
            }
        }
    }
}

pub(super) fn row(ctx: &Context, e: u32) -> Row {
    let mesh = ctx.mesh;
    let tables = ctx.hemicube.expect("hemicube tables are built for the hemicube method");
    let el = &mesh.elements[e as usize];
    let own = &mesh.polygons[el.polygon as usize];
    let n = own.normal;
    let r = tables.resolution as usize;
    let near = mesh.diagonal * 1e-9;
    let mut acc: Vec<f64> = vec![0.0; mesh.patches.len()];
    let recv = receiver_points(mesh, e, ctx.settings.receiver_samples, SALT_RECEIVER);
    let mut rng = Rng::new(crate::quadrature::element_seed(mesh, e), 1, 0x5EED_0003);
    for &(x, w) in &recv {
        let phi = rng.next_f64() * std::f64::consts::TAU;
        let (t0, b0) = n.any_orthonormal_pair();
        let t = t0 * phi.cos() + b0 * phi.sin();
        let b = n.cross(t);
        let mut faces = [
            FaceBuffer::new(t, b, n, -1.0, r, r),
            FaceBuffer::new(b, n, t, 0.0, r, r / 2),
            FaceBuffer::new(-b, n, -t, 0.0, r, r / 2),
            FaceBuffer::new(-t, n, b, 0.0, r, r / 2),
            FaceBuffer::new(t, n, -b, 0.0, r, r / 2),
        ];
        for (g, &[front, back]) in mesh.geometry.iter().enumerate() {
            let (corners, normal) = mesh.geometry_shape[g];
            let some = if front != u32::MAX { front } else { back };
            if some == u32::MAX && mesh.geometry_hidden[g] == [true; 2] {
                continue;
            }
            if some != u32::MAX && mesh.polygons[some as usize].triangles == own.triangles {
                continue;
            }
            let s = normal.dot(x - corners[0]);
            if s.abs() <= near {
                continue;
            }
            // A hidden face is seen through: the sheet's other face shows there.
            if mesh.geometry_hidden[g][(s <= 0.0) as usize] {
                continue;
            }
            let side = if s > 0.0 { (front != u32::MAX).then_some(front) } else { (back != u32::MAX).then_some(back) };
            match side {
                Some(p) => {
                    let poly = &mesh.polygons[p as usize];
                    let first = poly.first_patch;
                    let count = poly.patches_uv[0] * poly.patches_uv[1];
                    for j in first..first + count {
                        let corners = patch_polygon(&mesh.patches[j as usize].corners);
                        for f in faces.iter_mut() {
                            f.draw(x, &corners, j, near);
                        }
                    }
                }
                None => {
                    // A black back face: it hides what lies behind it and shows nothing.
                    let corners = patch_polygon(&corners);
                    for f in faces.iter_mut() {
                        f.draw(x, &corners, NO_ITEM, near);
                    }
                }
            }
        }
        for (k, f) in faces.iter().enumerate() {
            let table = if k == 0 { &tables.top } else { &tables.side };
            for (idx, &item) in f.item.iter().enumerate() {
                if item != NO_ITEM {
                    acc[item as usize] += w * table[idx];
                }
            }
        }
    }
    let pairs: Vec<(u32, f64)> = acc.into_iter().enumerate().map(|(j, f)| (j as u32, f)).collect();
    sparse(&pairs)
}
