#!/usr/bin/env bash
# One task of the render array (submitted by submit.sh): a band of the frame, or a frame of
# the walk-through, chosen by radray from SLURM_ARRAY_TASK_ID (`auto`), from the solution the
# solve job wrote. radray replaces this shell, so Slurm's signals reach it: it stops, leaves no
# partial file and exits 143; --skip-existing makes a rerun render only what is missing.
# Arguments: RADRAY SCENE OUTDIR MODE [radray render options...], MODE tiles:N or
# frames:A..B:FPS.
set -euo pipefail
radray="$1" scene="$2" out="$3" mode="$4"; shift 4
echo "radray render on $(hostname), task ${SLURM_ARRAY_TASK_ID:-?} of array ${SLURM_ARRAY_JOB_ID:-?}"
case "$mode" in
    tiles:*)
        exec "$radray" render "$scene" --solution "$out/solution.radray" --tile "auto/${mode#tiles:}" --skip-existing -o "$out/frame.exr" "$@" ;;
    frames:*)
        spec="${mode#frames:}"
        mkdir -p "$out/frames"
        exec "$radray" render "$scene" --solution "$out/solution.radray" --frames "${spec%:*}" --fps "${spec##*:}" --frame auto --skip-existing -o "$out/frames/frame.####.exr" "$@" ;;
    *) echo "render.sbatch: unknown mode $mode" >&2; exit 1 ;;
esac
