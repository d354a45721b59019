#!/usr/bin/env bash
# Starts a one-node Slurm cluster on this machine (munged, slurmctld and slurmd on localhost,
# as root, with their configuration and state in a temporary folder), submits a render through
# submit.sh (a solve, a four-task band array, a merge), and checks the merged frame against a
# render of the whole frame in one process, byte for byte (EXR and PNGs). On the way, the
# solve job is sent SIGTERM as --signal=B:TERM@120 would: it must save its checkpoint,
# requeue itself and resume from it. Everything it started is stopped at the end.
#
# Usage: farm/slurm/test-local-cluster.sh RADRAY SCENE.glb WORKDIR
# Needs Debian's slurm-wlm and munge (slurmctld, slurmd, munged, sbatch, scontrol, squeue).
set -euo pipefail
[ $# -eq 3 ] || { echo "usage: test-local-cluster.sh RADRAY SCENE.glb WORKDIR" >&2; exit 2; }
radray="$(realpath "$1")" scene="$(realpath "$2")" work="$(realpath -m "$3")"
here="$(cd "$(dirname "$0")" && pwd)"
if [ "$(id -u)" != 0 ]; then
    exec sudo -n "$0" "$@"
fi
for tool in slurmctld slurmd munged sbatch scontrol squeue; do
    command -v "$tool" >/dev/null || { echo "test-local-cluster.sh: $tool not found (apt-get install slurm-wlm munge)" >&2; exit 2; }
done
rm -rf "$work"
mkdir -p "$work/state" "$work/spool" "$work/log" "$work/out"
export SLURM_CONF="$work/slurm.conf"
# The node by a name of its own at 127.0.0.1, and the controller at localhost: nothing needs
# this machine's name to resolve (containers often cannot).
node=radray-test-node
cpus="$(nproc)"
memory="$(awk '/MemTotal/ { printf "%d", $2 / 1024 * 0.8 }' /proc/meminfo)"
# Ports of their own, so that a Slurm already on this machine is left alone.
cat > "$SLURM_CONF" <<CONF
ClusterName=radray-test
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
SchedulerParameters=bf_interval=1,sched_interval=1
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
MinJobAge=600
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
SlurmctldPort=16917
SlurmdPort=16918
NodeName=$node NodeHostname=$(hostname) NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=radray Nodes=$node Default=YES MaxTime=INFINITE State=UP
CONF

started_munge=""
cleanup() {
    scontrol shutdown >/dev/null 2>&1 || true
    sleep 1
    for pidfile in "$work/slurmctld.pid" "$work/slurmd.pid"; do
        [ -f "$pidfile" ] && kill "$(cat "$pidfile")" 2>/dev/null || true
    done
    if [ -n "$started_munge" ]; then
        kill "$(cat /run/munge/munged.pid 2>/dev/null)" 2>/dev/null || true
    fi
}
trap cleanup EXIT
# munged: the one running, or one started here.
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge 2>/dev/null || true
    [ -f /etc/munge/munge.key ] || mungekey --create --keyfile /etc/munge/munge.key
    chown munge:munge /etc/munge/munge.key 2>/dev/null || true
    munged --force
    started_munge=1
    sleep 1
fi
munge -n | unmunge >/dev/null
slurmctld
slurmd -N "$node"
for i in $(seq 1 30); do
    state="$(sinfo -h -n "$node" -o %t 2>/dev/null || true)"
    [ "$state" = "idle" ] && break
    sleep 1
done
[ "$state" = "idle" ] || { echo "the node did not come up (state '$state'):"; tail -20 "$work/log/slurmd.log" "$work/log/slurmctld.log"; exit 1; }
echo "one-node cluster up: $node, $cpus CPUs"

# A small frame; the solve slowed down (RADRAY_TEST_SWEEP_DELAY) so that the signal below
# lands in it.
options=(--quality draft --width 64)
export RADRAY_TEST_SWEEP_DELAY=0.3
ids="$("$here/submit.sh" --tiles 4 --cpus 1 --radray "$radray" --solve-options "--quality draft" "$scene" "$work/out" -- "${options[@]}")"
read -r solve array merge <<<"$(echo $ids)"
echo "submitted: solve $solve, array $array, merge $merge"
# Once the solve runs, SIGTERM to its batch shell, as --signal=B:TERM@120 sends it.
for i in $(seq 1 60); do
    [ "$(squeue -h -j "$solve" -o %T 2>/dev/null)" = "RUNNING" ] && grep -q "plan:" "$work/out/logs/solve-$solve.log" 2>/dev/null && break
    sleep 0.5
done
sleep 1
scancel --batch --signal=TERM "$solve"
echo "sent SIGTERM to the solve's batch shell"
unset RADRAY_TEST_SWEEP_DELAY
# Slurm holds a requeued job back for a while (its begin time is set a little ahead); a real
# farm waits, this test lets it start at once.
for i in $(seq 1 60); do
    if scontrol show job -o "$solve" | grep -q "Restarts=[1-9]" && [ "$(squeue -h -j "$solve" -o %T)" = "PENDING" ]; then
        scontrol update JobId="$solve" StartTime=now+10
        break
    fi
    sleep 0.5
done

job_state() { scontrol show job -o "$1" 2>/dev/null | tr ' ' '\n' | sed -n 's/^JobState=//p' | sort -u | tr '\n' ' '; }
deadline=$((SECONDS + 600))
while [ -n "$(squeue -h -j "$solve,$array,$merge" 2>/dev/null)" ]; do
    [ $SECONDS -lt $deadline ] || { echo "timed out waiting for the jobs"; squeue; exit 1; }
    sleep 2
done
for j in "$solve" "$array" "$merge"; do
    s="$(job_state "$j")"
    echo "job $j: $s"
    [ "$s" = "COMPLETED " ] || { echo "job $j did not complete:"; tail -30 "$work"/out/logs/*.log; exit 1; }
done
restarts="$(scontrol show job -o "$solve" | tr ' ' '\n' | sed -n 's/^Restarts=//p')"
grep -q "requeueing job" "$work/out/logs/solve-$solve.log" || { echo "the solve was not requeued:"; cat "$work/out/logs/solve-$solve.log"; exit 1; }
grep -q "resuming from the checkpoint" "$work/out/logs/solve-$solve.log" || { echo "the requeued solve did not resume from its checkpoint:"; cat "$work/out/logs/solve-$solve.log"; exit 1; }
[ ! -e "$work/out/solve.checkpoint" ] || { echo "the checkpoint was left behind"; exit 1; }
echo "the solve was stopped, requeued ($restarts restart(s)) and resumed from its checkpoint"

# The same frame rendered in one process from the same solution.
"$radray" render -q "$scene" --solution "$work/out/solution.radray" "${options[@]}" -o "$work/whole.exr"
for f in exr png radiosity.png specular.png raytrace.png direct.png sheet.png; do
    cmp "$work/whole.$f" "$work/out/frame.$f" || { echo "frame.$f differs from the one-process render"; exit 1; }
done
leftovers="$(find "$work/out" -name '.*partial*' | head -5)"
[ -z "$leftovers" ] || { echo "temporary files left: $leftovers"; exit 1; }
echo "PASS: the merged frame of 4 Slurm tasks is the one-process render, byte for byte"
