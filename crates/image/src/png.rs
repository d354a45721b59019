//! Tone-mapped PNG previews: radiance times an exposure, clamped, sRGB-encoded.

use std::path::Path;

use crate::{atomic_write, Image};

/// The sRGB opto-electronic transfer function.
pub fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// 8-bit sRGB pixels of `image` scaled by `exposure` and clamped to [0, 1].
pub fn to_srgb8(image: &Image, exposure: f32) -> Vec<u8> {
    let mut out = Vec::with_capacity(image.pixels.len() * 3);
    for p in &image.pixels {
        for c in p.to_array() {
            let v = if c.is_finite() { (c * exposure).clamp(0.0, 1.0) } else { 0.0 };
            out.push((linear_to_srgb(v) * 255.0 + 0.5) as u8);
        }
    }
    out
}

/// Writes a preview PNG atomically.
pub fn write(path: &Path, image: &Image, exposure: f32) -> Result<(), image::ImageError> {
    let data = to_srgb8(image, exposure);
    atomic_write(path, |tmp| image::save_buffer_with_format(tmp, &data, image.width as u32, image.height as u32, image::ColorType::Rgb8, image::ImageFormat::Png))
}

/// Images side by side (all the same height), separated by a few black columns.
pub fn side_by_side(images: &[&Image]) -> Image {
    let gap = 4;
    let height = images.iter().map(|i| i.height).max().unwrap_or(0);
    let width = images.iter().map(|i| i.width).sum::<usize>() + gap * images.len().saturating_sub(1);
    let mut out = Image::new(width, height);
    let mut x0 = 0;
    for img in images {
        for y in 0..img.height {
            for x in 0..img.width {
                out.pixels[y * width + x0 + x] = img.get(x, y);
            }
        }
        x0 += img.width + gap;
    }
    out
}
