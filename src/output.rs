//! Output files: checked before any work, always written whole (a temporary name, then a rename).

use std::path::Path;

use anyhow::{bail, Context, Result};

/// Refuses an output path whose folder does not exist or whose extension is wrong, before any work.
pub fn check_output(path: &Path, ext: &str) -> Result<()> {
    if !path.extension().is_some_and(|e| e.eq_ignore_ascii_case(ext)) {
        bail!("output {} must end in .{ext}", path.display());
    }
    check_folder(path)
}

/// Refuses an output path that is a folder, or whose folder does not exist or cannot be written
/// (tried with a file of its own, removed at once), before any work.
pub fn check_folder(path: &Path) -> Result<()> {
    if path.is_dir() {
        bail!("output {} is a folder; give a file name", path.display());
    }
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        bail!("output folder {} does not exist", dir.display());
    }
    let probe = dir.join(format!(".radray-write-test-{}", std::process::id()));
    std::fs::write(&probe, b"").with_context(|| format!("cannot write in the output folder {}", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

pub fn write_text(path: &Path, text: &str) -> Result<()> {
    radray_image::atomic_write(path, |tmp| std::fs::write(tmp, text)).with_context(|| format!("cannot write {}", path.display()))
}
