#!/usr/bin/env bash
# The last step (submitted by submit.sh): the bands into OUTDIR/frame.exr and its PNGs; or, for
# a walk-through, every frame checked against the render's fingerprint (any missing or stale
# one is rendered here) and OUTDIR/frames/frame.mp4 encoded where ffmpeg is installed.
# Arguments: RADRAY SCENE OUTDIR MODE [radray render options...]
set -euo pipefail
radray="$1" scene="$2" out="$3" mode="$4"; shift 4
case "$mode" in
    tiles:*)
        exec "$radray" merge "$out/frame.exr" ;;
    frames:*)
        spec="${mode#frames:}"
        exec "$radray" render "$scene" --solution "$out/solution.radray" --frames "${spec%:*}" --fps "${spec##*:}" --skip-existing -o "$out/frames/frame.####.exr" "$@" ;;
    *) echo "merge.sbatch: unknown mode $mode" >&2; exit 1 ;;
esac
