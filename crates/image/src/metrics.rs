//! Image comparison as radray's reference tests measure it.
//!
//! The relative RMSE is the RMSE over the reference's mean, computed on `k x k` block averages
//! so that a path-traced reference's own per-pixel noise does not count; pixels can be masked
//! out (directly seen emitters are judged on their own, by their summed radiance).

use glam::Vec3;

use crate::Image;

/// Figures of one comparison, per channel where it says so.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// mean(test) / mean(reference), per channel, over the compared pixels.
    pub mean_ratio: Vec3,
    pub rmse: Vec3,
    /// RMSE over the reference's mean, per channel, and over all channels together.
    pub relative_rmse: Vec3,
    pub relative_rmse_all: f32,
    pub max_abs_error: f32,
    /// Share of compared values (pixels x channels) off by more than 5% of the reference's mean.
    pub fraction_over_5_percent: f32,
    pub compared: usize,
    /// Pixels (of the whole images, masks and blocks aside) whose value differs at all, bit for
    /// bit: 0 means the images are identical.
    pub differing_pixels: usize,
}

/// Compares `test` with `reference` on `block x block` averages, using only blocks all of whose
/// pixels `include` accepts (None: all).
pub fn compare(test: &Image, reference: &Image, block: usize, include: Option<&[bool]>) -> Result<Comparison, String> {
    if test.width != reference.width || test.height != reference.height {
        return Err(format!("image sizes differ: {}x{} against the reference's {}x{}", test.width, test.height, reference.width, reference.height));
    }
    let block = block.max(1);
    let (bw, bh) = (test.width / block, test.height / block);
    let mut pairs: Vec<(Vec3, Vec3)> = Vec::with_capacity(bw * bh);
    for by in 0..bh {
        for bx in 0..bw {
            let (mut t, mut r, mut ok) = (Vec3::ZERO, Vec3::ZERO, true);
            for j in 0..block {
                for i in 0..block {
                    let (x, y) = (bx * block + i, by * block + j);
                    if let Some(mask) = include {
                        ok &= mask[y * test.width + x];
                    }
                    t += test.get(x, y);
                    r += reference.get(x, y);
                }
            }
            if ok {
                let n = (block * block) as f32;
                pairs.push((t / n, r / n));
            }
        }
    }
    if pairs.is_empty() {
        return Err("no pixels to compare".into());
    }
    let n = pairs.len() as f64;
    let mut sum_t = [0.0f64; 3];
    let mut sum_r = [0.0f64; 3];
    let mut sq = [0.0f64; 3];
    let mut max_abs = 0.0f32;
    for (t, r) in &pairs {
        for c in 0..3 {
            sum_t[c] += t[c] as f64;
            sum_r[c] += r[c] as f64;
            let d = (t[c] - r[c]) as f64;
            sq[c] += d * d;
            max_abs = max_abs.max(d.abs() as f32);
        }
    }
    let mean_r: Vec<f64> = sum_r.iter().map(|s| s / n).collect();
    let mut over = 0usize;
    for (t, r) in &pairs {
        for c in 0..3 {
            if ((t[c] - r[c]) as f64).abs() > 0.05 * mean_r[c] {
                over += 1;
            }
        }
    }
    let rmse: Vec<f64> = sq.iter().map(|s| (s / n).sqrt()).collect();
    let total_mean = mean_r.iter().sum::<f64>() / 3.0;
    let rmse_all = (sq.iter().sum::<f64>() / (3.0 * n)).sqrt();
    let v = |f: &dyn Fn(usize) -> f64| Vec3::new(f(0) as f32, f(1) as f32, f(2) as f32);
    Ok(Comparison {
        mean_ratio: v(&|c| if sum_r[c] > 0.0 { sum_t[c] / sum_r[c] } else { f64::NAN }),
        rmse: v(&|c| rmse[c]),
        relative_rmse: v(&|c| if mean_r[c] > 0.0 { rmse[c] / mean_r[c] } else { f64::NAN }),
        relative_rmse_all: if total_mean > 0.0 { (rmse_all / total_mean) as f32 } else { f32::NAN },
        max_abs_error: max_abs,
        fraction_over_5_percent: over as f32 / (3.0 * n) as f32,
        compared: pairs.len(),
        differing_pixels: test.pixels.iter().zip(&reference.pixels).filter(|(t, r)| t.to_array().map(f32::to_bits) != r.to_array().map(f32::to_bits)).count(),
    })
}

/// A false-colour picture of |test - reference| (luminance), blue for none to red at `scale`.
pub fn difference_image(test: &Image, reference: &Image, scale: f32) -> Image {
    let mut out = Image::new(test.width, test.height);
    for (i, (t, r)) in test.pixels.iter().zip(&reference.pixels).enumerate() {
        let d = ((*t - *r).abs().dot(Vec3::new(0.2126, 0.7152, 0.0722)) / scale.max(1e-30)).clamp(0.0, 1.0);
        // A simple blue-green-yellow-red ramp.
        out.pixels[i] = if d < 0.5 { Vec3::new(0.0, 2.0 * d, 1.0 - 2.0 * d) } else { Vec3::new(2.0 * d - 1.0, 2.0 - 2.0 * d, 0.0) };
    }
    out
}

/// Mean LDR-FLIP (Andersson et al. 2020, NVIDIA's implementation through the `nv-flip` crate)
/// between the tone-mapped previews of `test` and `reference` (exposure, clamp, sRGB), at FLIP's
/// default viewing distance: 0 is identical, 1 maximally different.
pub fn flip_mean(test: &Image, reference: &Image, exposure: f32) -> Result<f32, String> {
    if test.width != reference.width || test.height != reference.height {
        return Err("image sizes differ".into());
    }
    let (w, h) = (test.width as u32, test.height as u32);
    let t = nv_flip::FlipImageRgb8::with_data(w, h, &crate::png::to_srgb8(test, exposure));
    let r = nv_flip::FlipImageRgb8::with_data(w, h, &crate::png::to_srgb8(reference, exposure));
    let map = nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    Ok(nv_flip::FlipPool::from_image(&map).mean())
}

/// Pixels to compare: those with no value brighter than `threshold` in their 3x3 neighbourhood
/// of `reference`. With a threshold above every diffuse surface's radiance this leaves out
/// directly seen emitters and their edge pixels, decided from the reference alone, so that two
/// renderers measured against it are measured alike (reference/mitsuba_reference.py --curve
/// uses the same rule).
pub fn dim_mask(reference: &Image, threshold: f32) -> Vec<bool> {
    let bright: Vec<bool> = reference.pixels.iter().map(|p| p.max_element() > threshold).collect();
    away_from(&bright, reference.width, reference.height)
}

/// The summed radiance of `test`'s `pixels` against `reference`'s over the same pixels, per
/// channel (the pixels that show an emitter, judged by their sum rather than block by block);
/// `None` where there are none.
pub fn summed_ratio(test: &Image, reference: &Image, pixels: &[bool]) -> Option<Vec3> {
    if !pixels.iter().any(|p| *p) {
        return None;
    }
    let sum = |img: &Image| -> Vec3 { img.pixels.iter().zip(pixels).filter(|(_, p)| **p).map(|(v, _)| *v).sum() };
    Some(sum(test) / sum(reference))
}

/// Pixels to compare: those of a `w` x `h` image with no `marked` pixel in their 3x3
/// neighbourhood (the pixels that show an emitter, chosen by geometry, and their edge: how much
/// of an edge pixel the light covers differs between two renderers' samples).
pub fn away_from(marked: &[bool], w: usize, h: usize) -> Vec<bool> {
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            !(-1..=1).any(|dy| (-1..=1).any(|dx| {
                let (nx, ny) = (x + dx, y + dy);
                nx >= 0 && ny >= 0 && nx < w as i64 && ny < h as i64 && marked[(ny as usize) * w + nx as usize]
            }))
        })
        .collect()
}
