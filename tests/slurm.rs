//! The frames on a real batch scheduler: `farm/slurm/test-local-cluster.sh` starts a one-node
//! Slurm cluster here (munged, slurmctld, slurmd, as root), submits a solve, a four-task band
//! array and a merge through `farm/slurm/submit.sh`, stops the solve with SIGTERM as
//! `--signal=B:TERM@120` would (it must requeue and resume from its checkpoint), and checks the
//! merged frame against a one-process render byte for byte. Skipped where Slurm or root is
//! missing, unless RADRAY_REQUIRE_TOOLS is set (as in CI, whose script installs slurm-wlm and
//! munge).

mod common;

use std::process::Command;

fn found(tool: &str) -> bool {
    Command::new("sh").arg("-c").arg(format!("command -v {tool}")).output().is_ok_and(|o| o.status.success())
}

#[test]
#[cfg_attr(not(has_slurm), ignore = "needs Slurm: apt-get install slurm-wlm munge (and root)")]
fn a_band_array_on_a_one_node_slurm_cluster_merges_into_the_one_process_frame() {
    let root = Command::new("id").arg("-u").output().is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0");
    let sudo = !root && Command::new("sudo").args(["-n", "true"]).output().is_ok_and(|o| o.status.success());
    let missing: Vec<&str> = ["slurmctld", "slurmd", "munged", "sbatch"].into_iter().filter(|t| !found(t)).collect();
    if !missing.is_empty() || !(root || sudo) {
        let why = if missing.is_empty() { "neither root nor passwordless sudo".to_string() } else { format!("{} not installed", missing.join(", ")) };
        assert!(std::env::var_os("RADRAY_REQUIRE_TOOLS").is_none(), "the Slurm test is required here (RADRAY_REQUIRE_TOOLS) but {why}");
        eprintln!("skipped: {why} (apt-get install slurm-wlm munge, and run as root)");
        return;
    }
    let work = common::scratch("slurm_cluster");
    let out = Command::new(common::repo_path("farm/slurm/test-local-cluster.sh"))
        .arg(env!("CARGO_BIN_EXE_radray"))
        .arg(common::repo_path("scenes/cornell-mirror-glass.glb"))
        .arg(work.join("cluster"))
        .output()
        .expect("the test script runs");
    let log = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    println!("{log}");
    assert!(out.status.success(), "the Slurm test failed:\n{log}");
    assert!(log.contains("requeued") && log.contains("resumed from its checkpoint"), "{log}");
    assert!(log.contains("PASS: the merged frame of 4 Slurm tasks is the one-process render, byte for byte"), "{log}");
}
