//! Textures decoded to linear values, and the per-point surface inputs they feed (base colour,
//! alpha, emission), read by both passes through [`crate::Scene`]'s `*_at` methods.

use glam::{Vec2, Vec3};

/// A linear-RGB texture (with its alpha channel where the image has one), repeat wrapping and
/// bilinear filtering.
#[derive(Clone, Debug)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    /// Row-major texels, top row first (glTF's uv origin is the image's top-left corner).
    pub texels: Vec<Vec3>,
    /// The alpha channel (linear, as glTF says), where the image has one.
    pub alpha: Option<Vec<f32>>,
}

impl Texture {
    /// The texel value at `uv`, bilinearly filtered, wrapping (glTF's default sampler).
    pub fn sample(&self, uv: Vec2) -> Vec3 {
        let ([i00, i10, i01, i11], fx, fy) = self.footprint(uv);
        let t = &self.texels;
        t[i00].lerp(t[i10], fx).lerp(t[i01].lerp(t[i11], fx), fy)
    }

    /// The alpha at `uv`, filtered as [`Texture::sample`]; 1 where the image has no alpha.
    pub fn sample_alpha(&self, uv: Vec2) -> f32 {
        let Some(a) = &self.alpha else { return 1.0 };
        let ([i00, i10, i01, i11], fx, fy) = self.footprint(uv);
        let lerp = |p: f32, q: f32, f: f32| p + (q - p) * f;
        lerp(lerp(a[i00], a[i10], fx), lerp(a[i01], a[i11], fx), fy)
    }

    /// The four texels bilinear filtering reads at `uv` (top-left, top-right, bottom-left,
    /// bottom-right) and the weights along x and y.
    fn footprint(&self, uv: Vec2) -> ([usize; 4], f32, f32) {
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let index = |i: i64, j: i64| {
            let i = i.rem_euclid(self.width as i64) as usize;
            let j = j.rem_euclid(self.height as i64) as usize;
            j * self.width as usize + i
        };
        // A non-finite uv (which validated input never gives) reads texel 0, not a panic.
        let (i, j) = if x0.is_finite() && y0.is_finite() { (x0 as i64, y0 as i64) } else { (0, 0) };
        ([index(i, j), index(i + 1, j), index(i, j + 1), index(i + 1, j + 1)], fx, fy)
    }
}

/// An affine map of texture coordinates (`KHR_texture_transform`): `uv' = offset +
/// R(rotation) (scale * uv)`, with R the rotation the extension's sample model and its
/// implementations use (counter-clockwise in glTF's v-down uv space: glTF issue #1563).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    pub offset: Vec2,
    pub rotation: f32,
    pub scale: Vec2,
}

impl UvTransform {
    pub const IDENTITY: UvTransform = UvTransform { offset: Vec2::ZERO, rotation: 0.0, scale: Vec2::ONE };

    pub fn apply(&self, uv: Vec2) -> Vec2 {
        let (s, c) = self.rotation.sin_cos();
        let p = uv * self.scale;
        self.offset + Vec2::new(c * p.x + s * p.y, -s * p.x + c * p.y)
    }
}

/// The sRGB electro-optical transfer function: an 8-bit-style encoded value to linear.
pub(crate) fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}
