//! Direct light for the `raytrace` layer: the emitting triangles, sampled by area, with shadow
//! rays that thin panes attenuate by T'(theta) and every other surface blocks.

use glam::Vec3;
use radray_accel::Accel;
use radray_optics::thin_slab;
use radray_scene::{MaterialKind, Scene};

use radray_optics::Rng;

/// The emitting triangles and their cumulative areas.
pub struct Emitters {
    triangles: Vec<u32>,
    cumulative: Vec<f32>,
    total: f32,
}

impl Emitters {
    pub fn new(scene: &Scene) -> Emitters {
        let mut triangles = Vec::new();
        let mut cumulative = Vec::new();
        let mut total = 0.0f32;
        for (i, t) in scene.triangles.iter().enumerate() {
            let area = 0.5 * t.cross().length();
            if scene.material_of(t).is_emitter() && area > 0.0 {
                total += area;
                triangles.push(i as u32);
                cumulative.push(total);
            }
        }
        Emitters { triangles, cumulative, total }
    }

    /// An estimate (one shadow ray) of the irradiance at `point` (normal `normal`) straight from
    /// the emitters' front faces.
    pub fn irradiance(&self, scene: &Scene, accel: &Accel, point: Vec3, normal: Vec3, skip: u32, rng: &mut Rng) -> Vec3 {
        if self.triangles.is_empty() {
            return Vec3::ZERO;
        }
        let pick = rng.next_f32() * self.total;
        let k = self.cumulative.partition_point(|&c| c < pick).min(self.triangles.len() - 1);
        let id = self.triangles[k];
        let tri = &scene.triangles[id as usize];
        let u = rng.next_2d();
        let su = u.x.sqrt();
        let [a, b, c] = tri.positions;
        let y = a * (1.0 - su) + b * (su * (1.0 - u.y)) + c * (su * u.y);
        let d = y - point;
        let r2 = d.length_squared();
        if r2 <= 0.0 {
            return Vec3::ZERO;
        }
        let dir = d / r2.sqrt();
        let cos_x = normal.dot(dir);
        let ny = tri.cross().normalize_or_zero();
        let cos_y = -ny.dot(dir);
        if cos_x <= 0.0 || cos_y <= 0.0 {
            return Vec3::ZERO;
        }
        let through = accel.transmittance(point, y, |t, d| {
            if t == skip || t == id {
                return 1.0;
            }
            match scene.material_of(&scene.triangles[t as usize]).kind {
                MaterialKind::ThinWindow { ior } => {
                    let n = scene.triangles[t as usize].cross().normalize_or_zero();
                    thin_slab(n.dot(d), ior).1
                }
                _ => 0.0,
            }
        });
        scene.material_of(tri).emission * (through * cos_x * cos_y / r2 * self.total)
    }
}
