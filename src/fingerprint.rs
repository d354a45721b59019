//! What identifies a rendered image: its scene, its pass-one solution and every setting that
//! changes its pixels. Each EXR carries it in its `radray` header attribute, so that `radray
//! merge` refuses bands of different renders and `--skip-existing` re-renders only what
//! differs. It is known before any work starts: a solution is named by the settings that solve
//! it or by the bytes of the file it is read from.

use std::fmt::Write as _;

/// FNV-1a, 64 bits, fed by `write!`: a fingerprint, not a defence against forgery.
struct Fnv(u64);

impl std::fmt::Write for Fnv {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        self.feed(s.as_bytes());
        Ok(())
    }
}

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    fn feed(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
}

/// Everything of the scene that either pass reads (geometry, surfaces, materials, textures,
/// punctual lights): the textures by their texels' bits, the rest as written by `Debug`,
/// without building the text (formatting a large texture's millions of floats would cost
/// seconds at every start).
pub fn scene(scene: &radray_scene::Scene) -> u64 {
    let mut h = Fnv::new();
    let _ = write!(h, "{:?}{:?}{:?}{:?}", scene.triangles, scene.surfaces, scene.materials, scene.lights);
    for t in &scene.textures {
        h.feed(&t.width.to_le_bytes());
        h.feed(&t.height.to_le_bytes());
        t.texels.iter().flat_map(|c| c.to_array()).for_each(|x| h.feed(&x.to_bits().to_le_bytes()));
        if let Some(alpha) = &t.alpha {
            alpha.iter().for_each(|a| h.feed(&a.to_bits().to_le_bytes()));
        }
    }
    h.0
}

/// A solution file, by its bytes.
pub fn bytes(data: &[u8]) -> u64 {
    let mut h = Fnv::new();
    h.feed(data);
    h.0
}

/// The fingerprint of one image from the parts that make it, each described as text.
pub fn image(parts: &[&str]) -> String {
    let mut h = Fnv::new();
    let _ = write!(h, "radray {}", env!("CARGO_PKG_VERSION"));
    for p in parts {
        let _ = write!(h, "\u{1f}{p}");
    }
    format!("{:016x}", h.0)
}

/// The `radray` header attribute: `fingerprint=HEX` and, where they apply, `frame=N
/// time=SECONDS`, then `exposure=X` (of the PNG previews `radray merge` writes).
pub fn attribute(fingerprint: &str, frame: Option<(usize, f64)>, exposure: f32) -> String {
    let mut s = format!("fingerprint={fingerprint}");
    if let Some((n, t)) = frame {
        let _ = write!(s, " frame={n} time={t}");
    }
    let _ = write!(s, " exposure={exposure}");
    s
}

/// The value of `key` in a `radray` header attribute.
pub fn field<'a>(attribute: &'a str, key: &str) -> Option<&'a str> {
    attribute.split_whitespace().find_map(|w| w.strip_prefix(key).and_then(|r| r.strip_prefix('=')))
}
