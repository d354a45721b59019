//! Which of Debian's tools the end-to-end tests can use here, as cfgs (`has_oiiotool`,
//! `has_blender`, `has_slurm`): a test that needs a missing tool is built `#[ignore]` with a
//! reason, so `cargo test` counts it as ignored and says why, never as a pass. With
//! `RADRAY_REQUIRE_TOOLS` (CI) every such test is built to run, and one whose tool is missing
//! fails with a message naming it.
//!
//! The binary itself needs none of them: this only sets cfgs for `tests/`.

use std::path::{Path, PathBuf};

/// The tools each cfg needs, all of them on PATH.
const NEEDS: [(&str, &[&str]); 3] = [
    ("has_oiiotool", &["oiiotool", "iinfo"]),
    ("has_blender", &["blender"]),
    ("has_slurm", &["slurmctld", "slurmd", "munged", "sbatch"]),
];

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-env-changed=PATH");
    println!("cargo::rerun-if-env-changed=RADRAY_REQUIRE_TOOLS");
    let required = std::env::var_os("RADRAY_REQUIRE_TOOLS").is_some();
    // Slurm's daemons live in /usr/sbin, which a user's PATH may lack.
    let mut dirs: Vec<PathBuf> = std::env::var_os("PATH").map(|p| std::env::split_paths(&p).collect()).unwrap_or_default();
    dirs.extend(["/usr/sbin", "/sbin"].map(PathBuf::from));
    // Installing a tool changes the folder it lands in: then the cfgs are worked out again.
    for dir in dirs.iter().filter(|d| d.is_dir()) {
        println!("cargo::rerun-if-changed={}", dir.display());
    }
    let found = |tool: &str| dirs.iter().any(|d| is_executable(&d.join(tool)));
    for (cfg, tools) in NEEDS {
        println!("cargo::rustc-check-cfg=cfg({cfg})");
        if required || tools.iter().all(|t| found(t)) {
            println!("cargo::rustc-cfg={cfg}");
        }
    }
}

fn is_executable(path: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    path.metadata().is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}
