//! A base-colour texture, decoded to linear RGB.

use glam::{Vec2, Vec3};

/// A linear-RGB texture with repeat wrapping and bilinear filtering.
#[derive(Clone, Debug)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    /// Row-major texels, top row first (glTF's uv origin is the image's top-left corner).
    pub texels: Vec<Vec3>,
}

impl Texture {
    /// The texel value at `uv`, bilinearly filtered, wrapping (glTF's default sampler).
    pub fn sample(&self, uv: Vec2) -> Vec3 {
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let texel = |i: i64, j: i64| {
            let i = i.rem_euclid(self.width as i64) as usize;
            let j = j.rem_euclid(self.height as i64) as usize;
            self.texels[j * self.width as usize + i]
        };
        let (i, j) = (x0 as i64, y0 as i64);
        let top = texel(i, j).lerp(texel(i + 1, j), fx);
        let bottom = texel(i, j + 1).lerp(texel(i + 1, j + 1), fx);
        top.lerp(bottom, fy)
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
