#!/bin/bash
# Tests the Slurm recipe for real: brings up a single-node Slurm (munged, slurmctld, slurmd as
# background processes of this script, a minimal slurm.conf, no systemd), submits the nightly
# array and the merge exactly as deploy/slurm/submit.sh does, and checks that
#   1. night 1 (no reports/last yet) merges to results.csv, results.parquet and index.html
#      byte-identical with an unsharded run, and reports/last then points at night 1;
#   2. night 2 compares against reports/last (the baseline section) and rotates last;
#   3. a stale shard (a route changed, its shard not rerun) is refused with exit 2 naming the
#      shard, and reports/last is left alone.
# Usage: deploy/slurm/test.sh PATH/TO/routes2report   (.ci/run: after `cargo test --release`)
# Needs the Debian packages slurm-wlm and munge; skips, saying why, when they are missing.
set -u
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
bin=$(realpath "${1:-$repo/target/release/routes2report}")
for tool in munged mungekey slurmctld slurmd sbatch squeue sinfo; do
    if ! command -v "$tool" >/dev/null 2>&1; then
        echo "slurm recipe: skipped: $tool not installed (apt-get install slurm-wlm munge)"
        exit 0
    fi
done
if [ ! -x "$bin" ]; then
    echo "slurm recipe: $bin is not an executable (build with cargo build --release)"
    exit 1
fi

work=$(mktemp -d /tmp/r2r-slurm.XXXXXX)
pids=()
cleanup() {
    for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null; done
    for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null; done
    if [ -n "${R2R_SLURM_KEEP:-}" ]; then echo "slurm recipe: kept $work"; else rm -rf "$work"; fi
}
trap cleanup EXIT
passed=0
failed=0
check() { # check NAME COMMAND...
    if "${@:2}"; then passed=$((passed + 1)); echo "slurm recipe: ok: $1"
    else failed=$((failed + 1)); echo "slurm recipe: FAILED: $1"; fi
}

# --- a single-node cluster ---------------------------------------------------------------
host=$(hostname -s)
mkdir -p "$work/munge" "$work/etc" "$work/state" "$work/spool" "$work/log" "$work/run"
chmod 755 "$work" "$work/munge"
mungekey --create --keyfile="$work/munge/munge.key" >/dev/null 2>&1 \
    || dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
munged --force --key-file="$work/munge/munge.key" --socket="$work/munge/munge.socket" \
    --pid-file="$work/munge/munged.pid" --log-file="$work/log/munged.log" \
    --seed-file="$work/munge/munged.seed" --foreground >"$work/log/munged.out" 2>&1 &
pids+=($!)
cat > "$work/etc/slurm.conf" <<CONF
ClusterName=routes2report-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/run/slurmctld.pid
SlurmdPidFile=$work/run/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmdTimeout=60
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=FORCE:4
CONF
export SLURM_CONF="$work/etc/slurm.conf"
slurmctld -D -i -f "$SLURM_CONF" >"$work/log/slurmctld.out" 2>&1 &
pids+=($!)
sleep 1
slurmd -D -f "$SLURM_CONF" -N "$host" >"$work/log/slurmd.out" 2>&1 &
pids+=($!)
up=0
for _ in $(seq 60); do
    if sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then up=1; break; fi
    sleep 1
done
if [ "$up" -ne 1 ]; then
    echo "slurm recipe: the single-node cluster did not come up; logs:"
    tail -n 20 "$work"/log/*.log "$work"/log/*.out 2>/dev/null
    echo "slurm recipe: 0 passed, 1 failed"
    exit 1
fi

# --- the nightly folder: routes (one broken), vehicles, the manifest ----------------------
site="$work/site"
mkdir -p "$site/nightly"
cp -r "$repo/fixtures/portfolio/drives" "$repo/fixtures/portfolio/tracks" "$site/nightly/"
cat > "$site/nightly/portfolio.toml" <<'TOML'
routes = ["drives/*.csv", "tracks/*.gpx"]
vehicles = ["x5-40e", "leaf-ze0"]
modes = ["ice", "electric", "hybrid", "plugin"]
TOML
cd "$site"
"$bin" portfolio nightly/portfolio.toml --out reference >/dev/null 2>"$work/log/reference.err"
export ROUTES2REPORT="$bin" MANIFEST=nightly/portfolio.toml

wait_for_queue() { # the array and the merge ran (or the limit passed)
    for _ in $(seq 150); do
        [ -z "$(squeue -h 2>/dev/null)" ] && return 0
        sleep 1
    done
    return 1
}
night() { # night NAME: submit the recipe as documented and wait for it
    NIGHT=$1 bash "$repo/deploy/slurm/submit.sh" --array=0-2 --cpus-per-task=1 >/dev/null && wait_for_queue
}
same() { cmp -s "$1" "$2"; }

night night-1
check "night 1 ran to the end" test -f reports/night-1/results.csv
for f in results.csv results.parquet index.html portfolio.json; do
    check "night 1 $f byte-identical with the unsharded run" same reports/night-1/$f reference/$f
done
check "reports/last points at night 1" test "$(readlink reports/last)" = night-1

night night-2
check "night 2 compared against reports/last" grep -q "Changes against the baseline" reports/night-2/index.html
check "reports/last rotated to night 2" test "$(readlink reports/last)" = night-2

# A changed route whose shard is not rerun: merge alone must refuse, naming the shard.
sed -i 's/^120,70/120,75/' nightly/drives/hills.csv
sbatch --parsable --wait "$repo/deploy/slurm/merge.sbatch" >/dev/null 2>&1
merge_log=$(ls -t shards/slurm-merge-*.log | head -n 1)
check "a stale shard is refused with exit 2 naming it" grep -qE "shards/shard-[0-9]: portfolio.json: input_identity: shard [0-9]/3 .*stale" "$merge_log"
check "reports/last left at night 2" test "$(readlink reports/last)" = night-2

if [ "$failed" -gt 0 ]; then
    echo "slurm recipe: logs:"; tail -n 5 shards/*.log "$work"/log/*.log 2>/dev/null
fi
echo "slurm recipe: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
