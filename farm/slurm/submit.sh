#!/usr/bin/env bash
# Submits a radray render to Slurm as three jobs on shared storage:
#
#   1. the solve (pass one), one task: --requeue, and SIGTERM to the batch shell 120 s before
#      its time limit (--signal=B:TERM@120); radray then writes its --checkpoint and exits 143,
#      the job requeues itself, and the next run resumes from the checkpoint;
#   2. the frames or the bands of one frame, a job array that starts once the solve has
#      succeeded (--dependency=afterok, and --kill-on-invalid-dep=yes so that a failed solve
#      cancels the array instead of leaving it pending); each task takes its frame or band from
#      SLURM_ARRAY_TASK_ID (radray's `auto`) and its threads from SLURM_CPUS_PER_TASK;
#   3. the merge, once every task has succeeded: the bands into the frame (`radray merge`),
#      or, for frames, a check that every frame is there with the render's fingerprint (any
#      missing one is rendered) and the MP4 where ffmpeg is installed.
#
# Every task writes under temporary names that carry its host, PID and a random part and
# renames whole files into place, and renders with --skip-existing: a requeued or rerun array
# renders only what is missing or stale. Submitting the same command again reuses the solution.
#
# Usage:
#   farm/slurm/submit.sh [options] SCENE.glb OUTDIR [-- radray render options...]
# Options:
#   --tiles N            split one frame into N bands (default: 4)
#   --frames A..B        render frames A..B of the camera's animation instead (with --fps)
#   --fps F              frames per second of the walk-through (default 24)
#   --cpus C             CPUs per task (default 2)
#   --partition P        Slurm partition (default: the cluster's default)
#   --time T             time limit of each job (Slurm's format, default 1:00:00)
#   --radray PATH        the radray binary every node runs (default: radray on PATH)
#   --solve-options "…"  options for `radray solve` (default: none; e.g. "--quality high")
# SCENE, OUTDIR and the radray binary must be on storage every node sees at the same path.
# Prints the three job ids, one a line: solve, array, merge.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
tiles=4 frames="" fps=24 cpus=2 partition="" time_limit=1:00:00 radray="" solve_options=""
while [ $# -gt 0 ]; do
    case "$1" in
        --tiles) tiles="$2"; shift 2 ;;
        --frames) frames="$2"; shift 2 ;;
        --fps) fps="$2"; shift 2 ;;
        --cpus) cpus="$2"; shift 2 ;;
        --partition) partition="$2"; shift 2 ;;
        --time) time_limit="$2"; shift 2 ;;
        --radray) radray="$2"; shift 2 ;;
        --solve-options) solve_options="$2"; shift 2 ;;
        -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d'; exit 0 ;;
        --) break ;;
        -*) echo "submit.sh: unknown option $1 (see --help)" >&2; exit 1 ;;
        *) break ;;
    esac
done
[ $# -ge 2 ] || { echo "usage: submit.sh [options] SCENE.glb OUTDIR [-- radray render options...]" >&2; exit 1; }
scene="$(realpath "$1")" out="$(realpath -m "$2")"; shift 2
[ "${1:-}" = "--" ] && shift
[ -f "$scene" ] || { echo "submit.sh: scene $scene not found" >&2; exit 1; }
radray="$(command -v "${radray:-radray}" || true)"
[ -x "$radray" ] || { echo "submit.sh: no radray binary (give --radray PATH)" >&2; exit 1; }
radray="$(realpath "$radray")"
command -v sbatch >/dev/null || { echo "submit.sh: sbatch not found: is this a Slurm submit host?" >&2; exit 1; }
mkdir -p "$out/logs"

# What the array renders: the number of tasks and the mode the render step is given.
if [ -n "$frames" ]; then
    first="${frames%%..*}" last="${frames##*..}"
    [[ "$first" =~ ^[0-9]+$ && "$last" =~ ^[0-9]+$ && "$last" -ge "$first" ]] || { echo "submit.sh: --frames $frames is not A..B" >&2; exit 1; }
    tasks=$((last - first + 1))
    mode="frames:$first..$last:$fps"
else
    [[ "$tiles" =~ ^[0-9]+$ && "$tiles" -ge 1 ]] || { echo "submit.sh: --tiles $tiles is not a whole number" >&2; exit 1; }
    tasks=$tiles
    mode="tiles:$tiles"
fi
common=(--parsable --cpus-per-task="$cpus" --time="$time_limit" --open-mode=append)
[ -n "$partition" ] && common+=(--partition="$partition")

solve=$(sbatch "${common[@]}" --job-name=radray-solve --requeue --signal=B:TERM@120 \
    --output="$out/logs/solve-%j.log" \
    "$here/solve.sbatch" "$radray" "$scene" "$out" $solve_options)
solve="${solve%%;*}"
array=$(sbatch "${common[@]}" --job-name=radray-render --requeue --array="0-$((tasks - 1))" \
    --dependency="afterok:$solve" --kill-on-invalid-dep=yes \
    --output="$out/logs/render-%A_%a.log" \
    "$here/render.sbatch" "$radray" "$scene" "$out" "$mode" "$@")
array="${array%%;*}"
merge=$(sbatch "${common[@]}" --job-name=radray-merge --requeue \
    --dependency="afterok:$array" --kill-on-invalid-dep=yes \
    --output="$out/logs/merge-%j.log" \
    "$here/merge.sbatch" "$radray" "$scene" "$out" "$mode" "$@")
merge="${merge%%;*}"
echo "$solve"
echo "$array"
echo "$merge"
