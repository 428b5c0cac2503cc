#!/usr/bin/env bash
# `dsgrid sweep` on a real Slurm: installs Debian's single-node Slurm (slurmctld, slurmd and
# munge on this machine), submits a small sweep as the array job `dsgrid sweep --emit slurm`
# prints, waits for it and its dependent merge, and compares the merged tables and figures
# with the same sweep run locally: equal bit for bit but for the timing columns; then makes
# one array task fail once and checks that Slurm cancels the merge (nothing left pending),
# that the failed task keeps its log, and that resubmitting that index alone finishes it.
#
#   scripts/slurm_sweep.sh [DSGRID]     (DSGRID: the dsgrid program, default target/debug/dsgrid)
#
# Needs root and Debian's packages (apt-get); the Slurm it starts uses its own config file
# and state folders under a temporary folder, and is stopped on exit. Exit 0: the sweeps
# agree; 1: they do not, or Slurm failed; 3: Slurm could not be installed or started here.
set -euo pipefail
cd "$(dirname "$0")/.."
dsgrid=$(realpath "${1:-target/debug/dsgrid}")
[ -x "$dsgrid" ] || { echo "slurm_sweep: no dsgrid program at $dsgrid (build it first)" >&2; exit 1; }
cannot() { echo "slurm_sweep: $1" >&2; exit 3; }

[ "$(id -u)" = 0 ] || cannot "needs root to install and start Slurm"
if ! command -v slurmctld > /dev/null || ! command -v slurmd > /dev/null || ! command -v munged > /dev/null || ! command -v sbatch > /dev/null; then
    command -v apt-get > /dev/null || cannot "no apt-get to install Slurm"
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
        slurmctld slurmd slurm-client munge > /dev/null) || cannot "apt-get could not install slurmctld slurmd slurm-client munge"
fi

work=$(mktemp -d)
chmod 755 "$work"  # munge must reach its folder
node=$(hostname -s)
cleanup() {
    local pids=()
    for pid in "$work"/*.pid; do
        [ -f "$pid" ] && pids+=("$(cat "$pid")")
    done
    [ -n "${munged_pid:-}" ] && pids+=("$munged_pid")
    for pid in "${pids[@]}"; do kill "$pid" 2> /dev/null || true; done
    # slurmctld writes its state into $work/ctld as it stops: wait for the daemons (up to
    # 10 s), so the folder is not removed under them, and never fail the run on cleanup.
    for _ in $(seq 50); do
        alive=0
        for pid in "${pids[@]}"; do kill -0 "$pid" 2> /dev/null && alive=1; done
        [ "$alive" = 0 ] && break
        sleep 0.2
    done
    rm -rf "$work" 2> /dev/null || { sleep 1; rm -rf "$work" 2> /dev/null; } || true
}
trap cleanup EXIT

# munge: the key the package made, a socket of our own.
[ -f /etc/munge/munge.key ] || { mkdir -p /etc/munge && dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 2> /dev/null && chmod 400 /etc/munge/munge.key; }
mkdir -p "$work/munge" /run/munge
chown -R munge: "$work/munge" /etc/munge 2> /dev/null || true
runuser -u munge -- munged --socket="$work/munge/munge.socket" --pid-file="$work/munge/munged.pid" \
    --log-file="$work/munge/munged.log" --seed-file="$work/munge/munged.seed" || cannot "munged did not start: $(cat "$work/munge/munged.log" 2> /dev/null)"
munged_pid=$(cat "$work/munge/munged.pid")

cpus=$(nproc)
memory=$(awk '/MemTotal/ { print int($2 / 1024 * 0.8) }' /proc/meminfo)
mkdir -p "$work/ctld" "$work/spool"
cat > "$work/slurm.conf" <<EOF
ClusterName=dsgridci
SlurmctldHost=$node(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.socket
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
ReturnToService=2
StateSaveLocation=$work/ctld
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmctldPort=6917
SlurmdPort=6918
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=ci Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$work/slurm.conf"
slurmctld -f "$SLURM_CONF" || cannot "slurmctld did not start: $(tail -5 "$work/slurmctld.log" 2> /dev/null)"
slurmd -f "$SLURM_CONF" || cannot "slurmd did not start: $(tail -5 "$work/slurmd.log" 2> /dev/null)"
for _ in $(seq 60); do
    sinfo -h -o %T 2> /dev/null | grep -q '^idle' && break
    sleep 1
done
sinfo -h -o %T | grep -q '^idle' || cannot "the node did not come up: $(sinfo 2>&1; tail -5 "$work/slurmd.log")"
echo "slurm_sweep: Slurm $(sinfo -V | cut -d' ' -f2) up on $node ($cpus CPUs)"

# The sweep: the small street, α_FA × β, 2 seeds (8 items of about a second).
cat > "$work/sweep.ron" <<EOF
Sweep(
    scenario: "$(pwd)/tests/data/small_street.ron",
    axes: [
        (path: "sensor_model.alpha_fa", values: [0.05, 0.15]),
        (path: "decay.beta", values: [0.9, 0.98]),
    ],
    seeds: 2,
)
EOF
since() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.2f", b - a }'; }
started=$(date +%s.%N)
"$dsgrid" sweep "$work/sweep.ron" --out "$work/local" > /dev/null
local_s=$(since "$started")
started=$(date +%s.%N)
"$dsgrid" sweep "$work/sweep.ron" --out "$work/cluster" --emit slurm --items-per-task 3 --cpus-per-task 1 > "$work/submit.sh"
submitted=$(bash "$work/submit.sh")
echo "slurm_sweep: $submitted"
array=$(echo "$submitted" | sed -n 's/^submitted array job \([0-9]*\) .*/\1/p')
merge=$(echo "$submitted" | sed -n 's/.* and merge job \([0-9]*\);.*/\1/p')
[ -n "$array" ] && [ -n "$merge" ] || { echo "slurm_sweep: no job ids in: $submitted" >&2; exit 1; }
failed() {
    echo "slurm_sweep: $1" >&2
    for f in "$work/cluster/slurm/"*.out; do
        [ -f "$f" ] && { echo "--- $f" >&2; tail -20 "$f" >&2; }
    done
    tail -20 "$work/slurmd.log" >&2 || true
    exit 1
}
# Waits until the jobs given have left the queue (at most 300 s); a merge left pending on a
# failed dependency is a failure (the script has Slurm cancel it instead).
wait_jobs() {
    local queue=""
    for _ in $(seq 300); do
        queue=$(squeue -h -j "$(IFS=,; echo "$*")" -o '%i %T %r' 2> /dev/null || true)
        [ -z "$queue" ] && return 0
        echo "$queue" | grep -q DependencyNeverSatisfied && failed "a merge waits forever on a failed task: $queue"
        sleep 1
    done
    failed "the jobs did not end in 300 s: $queue"
}
wait_jobs "$array" "$merge"
cluster_s=$(since "$started")
tasks=$(ls "$work/cluster/slurm" | grep -c '^task_' || true)
[ -f "$work/cluster/summary.csv" ] || failed "the merge job wrote no summary.csv"

# The same tables bit for bit without the timing columns; the figures of every other metric
# byte for byte.
python3 - "$work/local" "$work/cluster" <<'PY'
import csv, pathlib, sys
local, cluster = map(pathlib.Path, sys.argv[1:])
timing = ("cycle_ms", "item_s")
for table in ("results.csv", "summary.csv"):
    def rows(folder):
        r = list(csv.reader(open(folder / table, newline="")))
        keep = [c for c, name in enumerate(r[0]) if not name.startswith(timing)]
        return [[row[c] for c in keep] for row in r]
    a, b = rows(local), rows(cluster)
    assert a == b, f"{table}: the Slurm sweep differs from the local one"
    print(f"slurm_sweep: {table}: {len(a) - 1} rows equal (timing columns aside)")
figures = sorted(p.name for p in (local / "figures").iterdir() if not p.name.startswith(timing))
for f in figures:
    assert (local / "figures" / f).read_bytes() == (cluster / "figures" / f).read_bytes(), f
print(f"slurm_sweep: {len(figures)} figures equal byte for byte")
PY
echo "slurm_sweep: the array job ($tasks tasks) and its merge give the local sweep's results"

# A failed task and its resubmission: array index 1 fails on its first run (a stand-in for
# the program that exits 1 once), Slurm cancels the merge instead of leaving it pending, and
# resubmitting index 1 alone (bash SCRIPT 1) runs that shard again and merges.
cat > "$work/flaky" <<FLAKY
#!/bin/bash
if [ "\${SLURM_ARRAY_TASK_ID:-}" = 1 ] && [ ! -e "$work/failed_once" ]; then
    touch "$work/failed_once"; echo "flaky: task 1 fails once" >&2; exit 1
fi
exec "$dsgrid" "\$@"
FLAKY
chmod +x "$work/flaky"
"$dsgrid" sweep "$work/sweep.ron" --out "$work/retry" --emit slurm --items-per-task 3 --cpus-per-task 1 \
    | sed "s|$dsgrid|$work/flaky|g" > "$work/retry.sh"
ids() { echo "$1" | sed -n 's/^submitted array job \([0-9]*\) .* and merge job \([0-9]*\);.*/\1 \2/p'; }
first=$(bash "$work/retry.sh")
echo "slurm_sweep: $first"
read -r array merge <<< "$(ids "$first")"
[ -n "${merge:-}" ] || failed "no job ids in: $first"
wait_jobs "$array" "$merge"
[ ! -f "$work/retry/summary.csv" ] || failed "the merge ran although task 1 failed"
grep -q "flaky: task 1 fails once" "$work/retry/slurm/task_${array}_1.out" || failed "no log of the failed task in task_${array}_1.out"
again=$(bash "$work/retry.sh" 1)
echo "slurm_sweep: $again"
read -r array2 merge2 <<< "$(ids "$again")"
[ -n "${merge2:-}" ] || failed "no job ids in: $again"
wait_jobs "$array2" "$merge2"
[ -f "$work/retry/summary.csv" ] || failed "the resubmitted task's merge wrote no summary.csv"
[ -f "$work/retry/slurm/task_${array}_1.out" ] || failed "the failed task's log was overwritten"
python3 - "$work/local" "$work/retry" <<'PY'
import csv, pathlib, sys
local, retry = map(pathlib.Path, sys.argv[1:])
timing = ("cycle_ms", "item_s")
def rows(folder):
    r = list(csv.reader(open(folder / "results.csv", newline="")))
    keep = [c for c, name in enumerate(r[0]) if not name.startswith(timing)]
    return [[row[c] for c in keep] for row in r]
assert rows(local) == rows(retry), "the resubmitted sweep differs from the local one"
PY
echo "slurm_sweep: a failed task cancelled its merge; resubmitting index 1 alone finished the sweep, equal to the local run"
awk -v c="$cluster_s" -v l="$local_s" 'BEGIN { printf "slurm_sweep: %.1f s from submission to merged, the local run %.1f s (%.1fx)\n", c, l, c / l }'
