//! Punctual lights (`KHR_lights_punctual`): points, spots and directional lights, in the units
//! of ../shared/SCENES.md (`color * intensity` is W/sr for points and spots, W/m^2 for
//! directional lights). What one gives a receiving point ([`Light::irradiance_at`]) is the one
//! rule both passes use.

use glam::Vec3;

/// What kind of punctual light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// Equal intensity in every direction.
    Point,
    /// A point light along `direction`, within the cone of half-angle `outer` (radians), at
    /// full intensity within `inner`, with the specification's smooth falloff between.
    Spot { inner: f32, outer: f32 },
    /// Parallel light along `direction`: `intensity` is the irradiance on a surface facing it.
    Directional,
}

/// A punctual light placed in the world.
#[derive(Clone, Debug)]
pub struct Light {
    /// The node's name, or `nodes[i]`.
    pub name: String,
    pub kind: LightKind,
    /// `color * intensity`: W/sr (point, spot) or W/m^2 (directional), per channel.
    pub intensity: Vec3,
    /// World position (unused by directional lights).
    pub position: Vec3,
    /// Unit world direction the light shines along (the node's local -Z; unused by points).
    pub direction: Vec3,
    /// No light beyond this distance (points and spots), with the specification's window.
    pub range: Option<f32>,
}

impl Light {
    /// What the light gives a point `x` whose unit normal is `n`, before anything blocks it: the
    /// unit direction towards the light, the distance to it (infinite for a directional light)
    /// and the irradiance (W/m^2); `None` where it gives nothing (behind the surface, outside a
    /// spot's cone or the range, at the light itself).
    pub fn irradiance_at(&self, x: Vec3, n: Vec3) -> Option<(Vec3, f32, Vec3)> {
        if self.kind == LightKind::Directional {
            let towards = -self.direction;
            let cos = n.dot(towards);
            return (cos > 0.0).then(|| (towards, f32::INFINITY, self.intensity * cos));
        }
        let d = self.position - x;
        let r2 = d.length_squared();
        if !(r2 > 0.0) {
            return None;
        }
        let r = r2.sqrt();
        let towards = d / r;
        let cos = n.dot(towards);
        if cos <= 0.0 {
            return None;
        }
        let scale = self.falloff(-towards, r);
        (scale > 0.0).then(|| (towards, r, self.intensity * (scale * cos / r2)))
    }

    /// The share of `intensity` a point or spot light sends along unit direction `dir` (from
    /// the light) to distance `r`: the spot's smooth falloff times the range's window.
    pub fn falloff(&self, dir: Vec3, r: f32) -> f32 {
        let mut scale = 1.0;
        if let LightKind::Spot { inner, outer } = self.kind {
            let c = dir.dot(self.direction);
            let (ci, co) = (inner.cos(), outer.cos());
            let a = ((c - co) / (ci - co).max(0.001)).clamp(0.0, 1.0);
            scale *= a * a;
        }
        if let Some(range) = self.range {
            if r >= range {
                return 0.0;
            }
            let w = (1.0 - (r / range).powi(4)).clamp(0.0, 1.0);
            scale *= w * w;
        }
        scale
    }

    /// The light's image in the plane through `point` with unit normal `normal` (a planar
    /// mirror): position and direction reflected, the rest as it is.
    pub fn mirrored(&self, point: Vec3, normal: Vec3) -> Light {
        let position = self.position - 2.0 * normal.dot(self.position - point) * normal;
        let direction = self.direction - 2.0 * normal.dot(self.direction) * normal;
        Light { name: format!("{} (mirrored)", self.name), position, direction, ..self.clone() }
    }

    /// The most power (W, per channel) the light can give off: 4 pi I for a point, the cone's
    /// solid angle times I for a spot, and for a directional light its irradiance over a disc of
    /// radius `reach` (the scene's size).
    pub fn power(&self, reach: f32) -> Vec3 {
        let i = self.intensity;
        match self.kind {
            LightKind::Point => 4.0 * std::f32::consts::PI * i,
            LightKind::Spot { outer, .. } => 2.0 * std::f32::consts::PI * (1.0 - outer.cos()) * i,
            LightKind::Directional => std::f32::consts::PI * reach * reach * i,
        }
    }
}

/// The units a file's punctual lights are in. glTF's are radray's (../shared/SCENES.md: a candela
/// is 1 W/sr, a lux 1 W/m^2, as a nit of emission is 1 W/(sr m^2)), but Blender's glTF exporter
/// (3.4, `io_scene_gltf2/blender/exp/gltf2_blender_gather_lights.py`) converts lamps by the rule
/// of its "Lighting Mode" option and leaves emissive surfaces alone (their strength is Cycles'
/// radiance, W/(sr m^2)). A Blender point or spot lamp of power P watts is Cycles' radiant
/// intensity P / (4 pi) W/sr; a sun of strength S is S W/m^2. The exporter writes:
///
/// | mode (`convert_lighting_mode`) | point, spot | sun |
/// |---|---|---|
/// | Standard (`SPEC`, the default) | 683 P / (4 pi) "cd" | 683 S "lux" |
/// | Unitless (`COMPAT`) | P / (4 pi) | S |
/// | Raw (`RAW`, deprecated) | P | S |
///
/// so a file exported in the default mode has lamps 683 times brighter than its emissive
/// surfaces read as radray reads both. [`LightUnits`] undoes each mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightUnits {
    /// The file's numbers as they are: the glTF specification's (and SCENES.md's) units.
    File,
    /// Blender's "Standard" lighting mode: divided by 683 (lm per W).
    BlenderStandard,
    /// Blender's "Unitless" lighting mode: already Cycles' W/sr and W/m^2.
    BlenderUnitless,
    /// Blender's "Raw" mode: point and spot intensities are the lamp's watts, divided by 4 pi.
    BlenderRaw,
}

impl LightUnits {
    /// The factor that takes a light of `kind` from these units to radray's.
    pub fn factor(self, kind: LightKind) -> f32 {
        let point = kind != LightKind::Directional;
        match self {
            LightUnits::File | LightUnits::BlenderUnitless => 1.0,
            LightUnits::BlenderStandard => 1.0 / 683.0,
            LightUnits::BlenderRaw if point => 1.0 / (4.0 * std::f32::consts::PI),
            LightUnits::BlenderRaw => 1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn light(kind: LightKind) -> Light {
        Light { name: "l".into(), kind, intensity: Vec3::splat(2.0), position: Vec3::new(0.0, 2.0, 0.0), direction: -Vec3::Y, range: None }
    }

    #[test]
    fn a_point_light_gives_i_cos_over_r_squared() {
        let (towards, r, e) = light(LightKind::Point).irradiance_at(Vec3::new(1.0, 0.0, 0.0), Vec3::Y).unwrap();
        let r2: f32 = 5.0;
        assert!((r - r2.sqrt()).abs() < 1e-6 && (towards.length() - 1.0).abs() < 1e-6);
        assert!((e.x - 2.0 * (2.0 / r2.sqrt()) / r2).abs() < 1e-6);
        assert!(light(LightKind::Point).irradiance_at(Vec3::new(1.0, 0.0, 0.0), -Vec3::Y).is_none(), "behind the surface");
    }

    #[test]
    fn a_spot_falls_off_as_the_specification_says_and_range_cuts_off() {
        let spot = light(LightKind::Spot { inner: 0.2, outer: 0.5 });
        let at = |angle: f32| spot.irradiance_at(Vec3::new(2.0 * angle.tan(), 0.0, 0.0), Vec3::Y).map_or(0.0, |(_, _, e)| e.x);
        let point = |angle: f32| light(LightKind::Point).irradiance_at(Vec3::new(2.0 * angle.tan(), 0.0, 0.0), Vec3::Y).unwrap().2.x;
        assert!((at(0.1) - point(0.1)).abs() < 1e-6, "full within the inner cone");
        assert_eq!(at(0.6), 0.0, "nothing beyond the outer cone");
        let a = (0.35f32.cos() - 0.5f32.cos()) / (0.2f32.cos() - 0.5f32.cos());
        assert!((at(0.35) / point(0.35) - a * a).abs() < 1e-4);
        let ranged = Light { range: Some(3.0), ..light(LightKind::Point) };
        let e = ranged.irradiance_at(Vec3::ZERO, Vec3::Y).unwrap().2.x;
        assert!((e - 0.5 * (1.0 - (2.0f32 / 3.0).powi(4)).powi(2)).abs() < 1e-6);
        assert!(Light { range: Some(1.5), ..light(LightKind::Point) }.irradiance_at(Vec3::ZERO, Vec3::Y).is_none());
    }

    #[test]
    fn a_directional_light_gives_its_irradiance_times_the_cosine() {
        let sun = Light { direction: Vec3::new(1.0, -1.0, 0.0).normalize(), ..light(LightKind::Directional) };
        let (_, r, e) = sun.irradiance_at(Vec3::ZERO, Vec3::Y).unwrap();
        assert!(r.is_infinite() && (e.x - 2.0 * std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6);
    }
}
