#!/usr/bin/env bash
# A short coverage-guided fuzz run. Usage: fuzz/run.sh [SECONDS] [TARGET]
#   TARGET: load_scene (default; seeded with scenes/) or read_solution (seeded with a small
#   solution file made by `radray solve -o`).
# Needs `cargo install cargo-fuzz`; on a stable toolchain RUSTC_BOOTSTRAP=1 lets cargo-fuzz use
# the sanitizer flags it needs. A crash is saved under fuzz/artifacts/TARGET/: turn it into a
# regression test named after what broke, then fix it.
set -euo pipefail
cd "$(dirname "$0")"
seconds="${1:-60}"
target="${2:-load_scene}"
mkdir -p "corpus/$target"
case "$target" in
    load_scene) cp ../scenes/*.glb "corpus/$target/" ;;
    read_solution) (cd .. && cargo run --release -q -- -q solve --element-size 0.1 --patch-size 0.3 -o "fuzz/corpus/$target/small.rrs") ;;
    *) echo "unknown target $target" >&2; exit 1 ;;
esac
RUSTC_BOOTSTRAP=1 cargo fuzz run "$target" "corpus/$target" -- -max_total_time="$seconds" -max_len=400000 -rss_limit_mb=2048
