//! Deterministic random numbers and stratified points, for both passes: every stream is seeded
//! from the indices of what it samples (element, patch, pixel), so results are identical at any
//! thread count.

use glam::DVec2;

/// SplitMix64 (Steele, Lea & Flood 2014): tiny, fast, and good enough for stratified jitter.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A stream seeded from up to three indices and a salt naming its purpose.
    pub fn new(a: u64, b: u64, salt: u64) -> Rng {
        let mut r = Rng(a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.wrapping_mul(0xC2B2_AE3D_27D4_EB4F) ^ salt.wrapping_mul(0x1656_67B1_9E37_79F9));
        r.next_u64();
        r
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [0, 1), single precision (24 bits, so never rounded up to 1).
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    /// A point uniform in the unit square, single precision.
    pub fn next_2d(&mut self) -> glam::Vec2 {
        glam::Vec2::new(self.next_f32(), self.next_f32())
    }
}

/// `n * n` jittered stratified points in the unit square.
pub fn stratified(n: u32, rng: &mut Rng) -> Vec<DVec2> {
    let mut out = Vec::with_capacity((n * n) as usize);
    let inv = 1.0 / n as f64;
    for j in 0..n {
        for i in 0..n {
            out.push(DVec2::new((i as f64 + rng.next_f64()) * inv, (j as f64 + rng.next_f64()) * inv));
        }
    }
    out
}
