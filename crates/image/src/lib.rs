//! radray-image: images in and out.
//!
//! [`Image`] is a linear-RGB float image; [`exr_io`] writes single-part OpenEXR files whose
//! beauty is plain `R/G/B/A` and whose other channels are named `layer.R/G/B` (Nuke's and
//! Blender's convention), and reads them back;
//! [`png`] writes tone-mapped previews; [`metrics`] compares images as the reference tests do.
//! Every file is written to a temporary name beside its target and renamed into place, so an
//! interrupted write never leaves a truncated file and an existing output is only replaced by a
//! complete new one ([`atomic_write`]).

pub mod exr_io;
pub mod metrics;
pub mod png;

use std::path::{Path, PathBuf};

use glam::Vec3;

/// A linear-RGB image, row-major, top row first.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<Vec3>,
}

impl Image {
    pub fn new(width: usize, height: usize) -> Image {
        Image { width, height, pixels: vec![Vec3::ZERO; width * height] }
    }

    pub fn get(&self, x: usize, y: usize) -> Vec3 {
        self.pixels[y * self.width + x]
    }

    /// The per-channel mean.
    pub fn mean(&self) -> Vec3 {
        let sum = self.pixels.iter().fold([0.0f64; 3], |acc, p| [acc[0] + p.x as f64, acc[1] + p.y as f64, acc[2] + p.z as f64]);
        let n = self.pixels.len().max(1) as f64;
        Vec3::new((sum[0] / n) as f32, (sum[1] / n) as f32, (sum[2] / n) as f32)
    }

    /// Averages of `k x k` blocks (the size must divide evenly; a remainder is dropped).
    pub fn downsample(&self, k: usize) -> Image {
        let (w, h) = (self.width / k, self.height / k);
        let mut out = Image::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let mut s = Vec3::ZERO;
                for j in 0..k {
                    for i in 0..k {
                        s += self.get(x * k + i, y * k + j);
                    }
                }
                out.pixels[y * w + x] = s / (k * k) as f32;
            }
        }
        out
    }
}

/// Writes a file by writing `path`'s temporary sibling with `write` and renaming it into place.
/// On any error the temporary file is removed and `path` is untouched; while it is written,
/// the temporary file is [`Pending`], so a run ended at once removes it.
pub fn atomic_write<E: From<std::io::Error>>(path: &Path, write: impl FnOnce(&Path) -> Result<(), E>) -> Result<(), E> {
    let tmp = temporary_sibling(path);
    let pending = Pending::new(&tmp);
    let result = write(&tmp).and_then(|()| std::fs::rename(&tmp, path).map_err(E::from));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    drop(pending);
    result
}

/// Files that must not outlive an unfinished run: temporary files being written, and the
/// finished files of a set that must be whole (a render's EXR before its PNGs).
static PENDING: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// A file registered as pending while this lives; [`remove_pending`] removes every one.
pub struct Pending(PathBuf);

impl Pending {
    pub fn new(path: &Path) -> Pending {
        PENDING.lock().unwrap_or_else(|e| e.into_inner()).push(path.to_path_buf());
        Pending(path.to_path_buf())
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        let mut list = PENDING.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(i) = list.iter().rposition(|p| *p == self.0) {
            list.swap_remove(i);
        }
    }
}

/// Removes every pending file, for a run that is ended at once (a second signal); returns how
/// many there were. Later registrations wait on the lock, which is never given back: the
/// process is about to exit.
pub fn remove_pending() -> usize {
    let list = PENDING.lock().unwrap_or_else(|e| e.into_inner());
    for path in list.iter() {
        let _ = std::fs::remove_file(path);
    }
    let n = list.len();
    std::mem::forget(list);
    n
}

/// `path`'s temporary sibling: hidden, and named for this host, this process and a random
/// part, so that tasks writing the same output on shared storage (a retried array task, two
/// nodes given one frame) never write one temporary file.
fn temporary_sibling(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "output".into());
    let tag = format!("{}-{}-{:08x}", host_name(), std::process::id(), random_u32());
    // Keep the extension last: some writers pick the format from it.
    let tmp_name = match name.rsplit_once('.') {
        Some((stem, ext)) => format!(".{stem}.partial-{tag}.{ext}"),
        None => format!(".{name}.partial-{tag}"),
    };
    path.with_file_name(tmp_name)
}

/// This machine's name as the kernel has it (letters, digits, `-` and `.` kept), or `host`.
fn host_name() -> String {
    let raw = std::fs::read_to_string("/proc/sys/kernel/hostname").ok().or_else(|| std::env::var("HOSTNAME").ok()).or_else(|| std::env::var("COMPUTERNAME").ok()).unwrap_or_default();
    let name: String = raw.trim().chars().filter(|c| c.is_ascii_alphanumeric() || *c == '-' || *c == '.').take(64).collect();
    if name.is_empty() {
        "host".into()
    } else {
        name
    }
}

/// 32 bits that differ from call to call and process to process: the clock, the process, a
/// counter and the address of a stack variable, mixed (SplitMix64's finaliser).
fn random_u32() -> u32 {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
    let local = 0u8;
    let mut z = nanos ^ (std::process::id() as u64) << 32 ^ COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (&local as *const u8 as u64);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    (z ^ (z >> 31)) as u32
}
