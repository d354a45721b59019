//! Output files: checked before any work, always written whole (a temporary name, then a rename).

use std::path::Path;

use anyhow::{bail, Context, Result};

/// Refuses an output path whose folder does not exist or whose extension is wrong, before any work.
pub fn check_output(path: &Path, ext: &str) -> Result<()> {
    if !path.extension().is_some_and(|e| e.eq_ignore_ascii_case(ext)) {
        bail!("output {} must end in .{ext}", path.display());
    }
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        bail!("output folder {} does not exist", dir.display());
    }
    Ok(())
}

pub fn write_text(path: &Path, text: &str) -> Result<()> {
    radray_image::atomic_write(path, |tmp| std::fs::write(tmp, text)).with_context(|| format!("cannot write {}", path.display()))
}
