#!/usr/bin/env bash
# A real Slurm for `rouleau sweep --slurm`: starts a private single-node
# cluster (its own munged, slurmctld and slurmd, configuration, state, ports
# and logs in a temporary folder), then
#   1. submits a 3-shard sweep, waits, and compares the merged table with the
#      single-machine sweep byte for byte;
#   2. reruns the same command with every shard done: only the merge goes in;
#   3. submits a fresh run held, kills one of its tasks (scancel), releases
#      the rest, checks that a rerun is refused while jobs are queued and that
#      the rerun afterwards resubmits that shard alone, then the merge matches;
#   4. blocks one shard's output so that its task fails: the task leaves its
#      failure marker, Slurm cancels the merge, and the rerun resubmits that
#      shard alone;
#   5. checks that other arguments into the same folder are refused.
# Everything it started is stopped on every exit path (trap).
#
# Usage: tests/cluster/slurm_local.sh [ROULEAU_BINARY]
#   default binary: $ROULEAU_BIN, else target/release/rouleau.
#   Needs root (the daemons run as root). Installs Debian's slurm-wlm and
#   munge with apt when slurmctld is missing, unless ROULEAU_SLURM_NO_INSTALL=1.
#   ROULEAU_SLURM_TIMEOUT: seconds to wait for each round (default 120).
#   ROULEAU_SLURM_KEEP=1 keeps the temporary folder for inspection.
set -euo pipefail

repo=$(cd "$(dirname "$0")/../.." && pwd)
rouleau=${1:-${ROULEAU_BIN:-$repo/target/release/rouleau}}
[ -x "$rouleau" ] || { echo "slurm_local: no rouleau binary at $rouleau (cargo build --release)" >&2; exit 1; }
rouleau=$(cd "$(dirname "$rouleau")" && pwd)/$(basename "$rouleau")
timeout=${ROULEAU_SLURM_TIMEOUT:-120}
export PATH="$PATH:/usr/sbin:/sbin"

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    if [ "${ROULEAU_SLURM_NO_INSTALL:-0}" != 1 ] && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "slurm_local: installing slurm-wlm and munge" >&2
        export DEBIAN_FRONTEND=noninteractive
        apt-get update -qq >/dev/null
        apt-get install -y -qq slurm-wlm munge >/dev/null
    else
        echo "slurm_local: slurmctld or munged not installed (apt-get install slurm-wlm munge)" >&2
        exit 1
    fi
fi
[ "$(id -u)" = 0 ] || { echo "slurm_local: must run as root (slurmd runs jobs as any user only as root)" >&2; exit 1; }

base=$(mktemp -d "${TMPDIR:-/tmp}/rouleau-slurm.XXXXXX")
sl=$base/slurm
work="$base/work dir"
mkdir -p "$sl/state" "$sl/spool" "$sl/log"

# Stop the daemons whose pid files are given: SIGTERM to all, then wait up
# to 10 s for each before SIGKILL.
stop_pidfiles() {
    local f pid pids=()
    for f in "$@"; do
        # Read once: a daemon removes its pid file as it exits.
        pid=$(cat "$f" 2>/dev/null) || continue
        [ -n "$pid" ] && kill "$pid" 2>/dev/null && pids+=("$pid")
    done
    for pid in "${pids[@]}"; do
        for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -9 "$pid" 2>/dev/null || true
    done
}
cleanup() {
    local rc=$? t=$SECONDS
    set +e # stop everything, whatever fails on the way
    if [ -s "$sl/slurmctld.pid" ] && [ -n "$(squeue --noheader 2>/dev/null)" ]; then
        scancel --quiet --user="$(id -un)" 2>/dev/null || true
    fi
    stop_pidfiles "$sl/slurmd.pid" "$sl/slurmctld.pid"
    stop_pidfiles "$sl/munged.pid"
    echo "slurm_local: daemons stopped in $((SECONDS - t)) s" >&2
    if [ "${ROULEAU_SLURM_KEEP:-0}" = 1 ]; then
        echo "slurm_local: kept $base" >&2
    else
        rm -rf "$base"
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM HUP

fail() {
    echo "slurm_local: FAIL: $*" >&2
    for f in "$sl"/log/*.log "$work"/job*/logs/*; do
        [ -f "$f" ] && { echo "--- $f" >&2; tail -n 20 "$f" >&2; }
    done
    exit 1
}

# --- munge: a private daemon, key and socket -------------------------------
dd if=/dev/urandom of="$sl/munge.key" bs=1024 count=1 status=none
chmod 0400 "$sl/munge.key"
munged --force --socket="$sl/munge.socket" --key-file="$sl/munge.key" \
    --pid-file="$sl/munged.pid" --log-file="$sl/log/munged.log" --seed-file="$sl/munged.seed"

# --- slurm.conf: ports of its own ------------------------------------------
port_free() { ! (ss -ltn 2>/dev/null || true) | awk '{print $4}' | grep -q ":$1\$"; }
for _ in $(seq 20); do
    port=$((20000 + RANDOM % 30000))
    port_free "$port" && port_free $((port + 1)) && break
done
host=$(hostname -s)
cat > "$sl/slurm.conf" <<EOF
ClusterName=rouleautest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sl/munge.socket
StateSaveLocation=$sl/state
SlurmdSpoolDir=$sl/spool
SlurmctldPidFile=$sl/slurmctld.pid
SlurmdPidFile=$sl/slurmd.pid
SlurmctldLogFile=$sl/log/slurmctld.log
SlurmdLogFile=$sl/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmdParameters=config_overrides
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
# Schedule at once on every event (defaults: up to 3 s delay, 60 s loop).
SchedulerParameters=batch_sched_delay=0,sched_interval=1
NodeName=$host NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$sl/slurm.conf

started=$SECONDS
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
until [ "$(sinfo --noheader --format=%T 2>/dev/null)" = idle ]; do
    (( SECONDS - started < 30 )) || fail "the node did not come up idle: $(sinfo 2>&1)"
    sleep 0.2
done
echo "slurm_local: private Slurm up on port $port in $((SECONDS - started)) s" >&2

# Wait until none of the given job ids is queued or running.
wait_jobs() {
    local pattern deadline=$((SECONDS + timeout))
    pattern="^($(IFS='|'; echo "$*"))(_|\$)"
    while squeue --noheader --format=%i | grep -Eq "$pattern"; do
        (( SECONDS < deadline )) || fail "jobs $* still queued after ${timeout} s: $(squeue 2>&1)"
        sleep 0.3
    done
}
# The id after "submitted <what> job" in rouleau's output.
job_id() { sed -n "s/^submitted $1 job \([0-9]*\).*/\1/p" <<<"$2"; }

# The user's side: a working directory with a blank in its path.
mkdir -p "$work"
cd "$work"
args=(sweep --tau 0.62,0.65 --eps-uj-m2 2:3.5:0.5 --n 64)
"$rouleau" "${args[@]}" --out local.csv 2>/dev/null

# --- 1. the documented command --------------------------------------------------
t=$SECONDS
out=$("$rouleau" "${args[@]}" --slurm job --shards 3 --submit --out job/merged.csv) || fail "submit"
echo "$out"
array=$(job_id array "$out"); merge=$(job_id merge "$out")
[ -n "$array" ] && [ -n "$merge" ] || fail "no job ids in: $out"
wait_jobs "$array" "$merge"
[ -f job/merged.csv ] || fail "no job/merged.csv after the jobs ended"
cmp job/merged.csv local.csv || fail "merged table differs from the local sweep"
for i in 0 1 2; do [ -f "job/logs/shard-$i.$array.out" ] || fail "no log of task $i"; done
echo "slurm_local: 1. 3-shard sweep merged, identical to the local sweep ($((SECONDS - t)) s)" >&2

# --- 2. every shard done: the merge alone -----------------------------------
t=$SECONDS
rm job/merged.csv
out=$("$rouleau" "${args[@]}" --slurm job --shards 3 --submit --out job/merged.csv) || fail "merge-only rerun"
echo "$out"
[ -z "$(job_id array "$out")" ] || fail "a rerun with every shard done submitted an array"
merge=$(job_id merge "$out")
wait_jobs "$merge"
cmp job/merged.csv local.csv || fail "re-merged table differs"
echo "slurm_local: 2. rerun with every shard done submitted the merge alone ($((SECONDS - t)) s)" >&2

# --- 3. one task killed -------------------------------------------------------
t=$SECONDS
out=$("$rouleau" "${args[@]}" --slurm job2 --shards 3 --submit --out job2/merged.csv \
    --sbatch-arg=--hold) || fail "held submit"
echo "$out"
array=$(job_id array "$out"); merge=$(job_id merge "$out")
scancel "${array}_1"
if "$rouleau" "${args[@]}" --slurm job2 --shards 3 --submit --out job2/merged.csv >/dev/null 2>err.txt; then
    fail "a rerun while the jobs were queued was accepted"
fi
grep -q "still queued or running" err.txt || fail "unexpected refusal: $(cat err.txt)"
scontrol release "$array"
scontrol release "$merge" 2>/dev/null || true
wait_jobs "$array" "$merge"
[ ! -e job2/merged.csv ] || fail "merged although a shard was killed"
[ -f job2/shards/shard-0.csv ] && [ -f job2/shards/shard-2.csv ] && [ ! -e job2/shards/shard-1.csv ] \
    || fail "expected shards 0 and 2 only: $(ls job2/shards)"
out=$("$rouleau" "${args[@]}" --slurm job2 --shards 3 --submit --out job2/merged.csv 2>err.txt) \
    || fail "rerun after the kill: $(cat err.txt)"
echo "$out"
grep -q "1 failed, 0 missing\|0 failed, 1 missing" err.txt || fail "status: $(cat err.txt)"
grep -q "^submitted array job [0-9]*: shards 1 " <<<"$out" || fail "rerun did not resubmit shard 1 alone"
array2=$(job_id array "$out"); merge2=$(job_id merge "$out")
wait_jobs "$array2" "$merge2"
ls job2/logs/shard-*."$array2".out >/dev/null 2>&1 || fail "no log of the resubmitted task"
[ "$(ls job2/logs/shard-*."$array2".out)" = "job2/logs/shard-1.$array2.out" ] \
    || fail "the resubmitted array ran other tasks: $(ls job2/logs)"
cmp job2/merged.csv local.csv || fail "merge after the resubmission differs"
echo "slurm_local: 3. killed task resubmitted alone, merge identical ($((SECONDS - t)) s)" >&2

# --- 4. one task failing -----------------------------------------------------
# A directory where shard 2's file goes makes its atomic rename fail.
t=$SECONDS
rm job2/merged.csv job2/shards/shard-2.csv
mkdir job2/shards/shard-2.csv
out=$("$rouleau" "${args[@]}" --slurm job2 --shards 3 --submit --out job2/merged.csv) || fail "submit (blocked)"
grep -q "^submitted array job [0-9]*: shards 2 " <<<"$out" || fail "expected shard 2 alone: $out"
array=$(job_id array "$out"); merge=$(job_id merge "$out")
wait_jobs "$array" "$merge"
grep -q "^exit [1-9][0-9]*, job ${array}_2, node $host, at " job2/status/shard-2.failed \
    || fail "no failure marker for shard 2: $(cat job2/status/shard-2.failed 2>&1)"
[ ! -e job2/merged.csv ] || fail "merged although shard 2 failed"
rmdir job2/shards/shard-2.csv
out=$("$rouleau" "${args[@]}" --slurm job2 --shards 3 --submit --out job2/merged.csv 2>err.txt) \
    || fail "rerun after the failure: $(cat err.txt)"
echo "$out"
grep -q "2 done, 1 failed, 0 missing" err.txt || fail "status: $(cat err.txt)"
grep -q "shard 2 failed: exit" err.txt || fail "failure not reported: $(cat err.txt)"
grep -q "^submitted array job [0-9]*: shards 2 " <<<"$out" || fail "rerun did not resubmit shard 2 alone"
wait_jobs "$(job_id array "$out")" "$(job_id merge "$out")"
[ ! -e job2/status/shard-2.failed ] || fail "stale failure marker after the rerun"
cmp job2/merged.csv local.csv || fail "merge after the failed shard's rerun differs"
echo "slurm_local: 4. failed task marked, merge cancelled, rerun of it alone merged identical ($((SECONDS - t)) s)" >&2

# --- 5. other arguments into the same folder --------------------------------
if "$rouleau" sweep --tau 0.62,0.65 --eps-uj-m2 2:3.5:0.5 --n 32 --slurm job2 --shards 3 \
    --out job2/merged.csv 2>err.txt; then
    fail "other arguments into job2 were accepted"
fi
grep -q "holds a different job" err.txt || fail "unexpected error: $(cat err.txt)"
echo "slurm_local: 5. other arguments refused: $(head -n 1 err.txt)" >&2

echo "slurm_local: all passed in $((SECONDS - started)) s" >&2
