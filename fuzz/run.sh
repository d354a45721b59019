#!/usr/bin/env bash
# A short coverage-guided fuzz run of the scene loader, seeded with scenes/.
# Usage: fuzz/run.sh [SECONDS]   (default 60). Needs `cargo install cargo-fuzz`; on a stable
# toolchain RUSTC_BOOTSTRAP=1 lets cargo-fuzz use the sanitizer flags it needs.
# A crash is saved under fuzz/artifacts/load_scene/: turn it into a regression test in
# crates/scene/tests/load.rs named after what broke, then fix it.
set -euo pipefail
cd "$(dirname "$0")"
seconds="${1:-60}"
mkdir -p corpus/load_scene
cp ../scenes/*.glb corpus/load_scene/
RUSTC_BOOTSTRAP=1 cargo fuzz run load_scene corpus/load_scene -- -max_total_time="$seconds" -max_len=65536 -rss_limit_mb=2048
