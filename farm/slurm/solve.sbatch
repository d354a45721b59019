#!/usr/bin/env bash
# Pass one as a Slurm job (submitted by submit.sh): solves SCENE into OUTDIR/solution.radray.
# Slurm sends SIGTERM to this shell 120 s before the time limit (--signal=B:TERM@120); it is
# passed to radray, which saves its state in OUTDIR/solve.checkpoint and exits 143; the job
# then requeues itself, and its next run resumes from the checkpoint. A preempted job that
# Slurm requeues on its own resumes the same way.
# Arguments: RADRAY SCENE OUTDIR [radray solve options...]
set -uo pipefail
radray="$1" scene="$2" out="$3"; shift 3
echo "radray solve on $(hostname), job ${SLURM_JOB_ID:-?}, restart ${SLURM_RESTART_COUNT:-0}"
"$radray" solve "$scene" -o "$out/solution.radray" --checkpoint "$out/solve.checkpoint" --checkpoint-interval 60 "$@" &
pid=$!
trap 'echo "SIGTERM: passing it to radray (pid $pid)"; kill -TERM "$pid" 2>/dev/null' TERM
wait "$pid"; rc=$?
# A trapped signal ends `wait` early: wait for radray to save its state and exit.
while kill -0 "$pid" 2>/dev/null; do wait "$pid"; rc=$?; done
if [ "$rc" -eq 143 ] || [ "$rc" -eq 130 ]; then
    echo "radray stopped with its state saved (exit $rc): requeueing job $SLURM_JOB_ID to resume"
    scontrol requeue "$SLURM_JOB_ID"
    exit 0
fi
exit "$rc"
