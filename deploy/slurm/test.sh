#!/bin/bash
# Tests the Slurm recipe for real: brings up a single-node Slurm (munged, slurmctld, slurmd as
# background processes of this script, a minimal slurm.conf with the CPUs of this machine, no
# systemd), and runs the README's lines themselves: the submit block is extracted from
# README.md (and must equal deploy/slurm/submit.sh's), every line of the README's excerpts of
# nightly.sbatch and merge.sbatch must be a line of those files. Then it checks that
#   1. night 1 (no reports/last yet; CPUs per task = this machine's) merges to results.csv,
#      results.parquet and index.html byte-identical with an unsharded run, reports/last then
#      points at night 1, and the merge job is COMPLETED although fixture routes fail;
#   2. night 2 compares against reports/last (the baseline section) and rotates last;
#   3. night 3 with fewer shards ignores the shard folders of the earlier nights;
#   4. a stale shard (a route changed, its shard not rerun) is refused with exit 2 naming the
#      shard, the merge job is FAILED, and reports/last is left alone.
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
ln -s "$repo/deploy" "$site/deploy"
cd "$site"
"$bin" portfolio nightly/portfolio.toml --out reference >/dev/null 2>"$work/log/reference.err"
export ROUTES2REPORT="$bin" MANIFEST=nightly/portfolio.toml

# --- the README's lines -----------------------------------------------------------------
# The fenced bash block of README.md whose first line starts with $1 (without that line).
readme_block() {
    awk -v pat="$1" '
        /^```bash$/ { inside = 1; first = 1; next }
        /^```$/ { if (take) exit; inside = 0; next }
        inside && first { first = 0; if (index($0, pat) == 1) take = 1; next }
        inside && take { print }
    ' "$repo/README.md"
}
submit_lines=$(readme_block "# deploy/slurm/submit.sh")
check "README shows the submit lines" test -n "$submit_lines"
check "README's submit lines are deploy/slurm/submit.sh's" test "$submit_lines" = \
    "$(sed -n '/^# --- README: submit ---$/,/^# --- end ---$/p' "$repo/deploy/slurm/submit.sh" | sed '1d;$d')"
for file in nightly.sbatch merge.sbatch; do
    excerpt=$(readme_block "# deploy/slurm/$file")
    missing=0
    while IFS= read -r line; do
        [ -z "$line" ] && continue
        grep -qFx -- "$line" "$repo/deploy/slurm/$file" || { missing=1; echo "slurm recipe: not in $file: $line"; }
    done <<<"$excerpt"
    check "README's $file lines are the file's" test -n "$excerpt" -a "$missing" -eq 0
done

wait_for_queue() { # the array and the merge ran (or the limit passed)
    for _ in $(seq 300); do
        [ -z "$(squeue -h 2>/dev/null)" ] && return 0
        sleep 1
    done
    return 1
}
# night NAME SHARDS: the README's submit lines as written, with this machine's CPUs per task;
# prints the merge job's id.
night() {
    NIGHT=$1 SHARDS=$2 CPUS=$(nproc) bash -euc "$submit_lines" | tail -n 1
    wait_for_queue
}
job_state() { scontrol show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2; }
same() { cmp -s "$1" "$2"; }

merge_job=$(night night-1 3)
check "night 1 ran to the end" test -f reports/night-1/results.csv
for f in results.csv results.parquet index.html portfolio.json; do
    check "night 1 $f byte-identical with the unsharded run" same reports/night-1/$f reference/$f
done
check "reports/last points at night 1" test "$(readlink reports/last)" = night-1
check "the merge job of a night with failed routes is COMPLETED" test "$(job_state "$merge_job")" = COMPLETED

night night-2 3 >/dev/null
check "night 2 compared against reports/last" grep -q "Changes against the baseline" reports/night-2/index.html
check "reports/last rotated to night 2" test "$(readlink reports/last)" = night-2

# Fewer shards: shards/shard-2 of the earlier nights stays on disk and must not matter.
night night-3 2 >/dev/null
check "night 3 with 2 shards ignores the old shard-2 folder" same reports/night-3/results.csv reference/results.csv
check "reports/last rotated to night 3" test "$(readlink reports/last)" = night-3

# A changed route whose shard is not rerun: merge alone must refuse, naming the shard.
sed -i 's/^120,70/120,75/' nightly/drives/hills.csv
stale_job=$(SHARDS=2 NIGHT=night-4 sbatch --parsable --export=ALL deploy/slurm/merge.sbatch)
wait_for_queue
merge_log=shards/slurm-merge-${stale_job}.log
check "a stale shard is refused with exit 2 naming it" grep -qE "shards/shard-[0-9]: portfolio.json: input_identity: shard [0-9]/2 .*stale" "$merge_log"
check "the refused merge job is FAILED" test "$(job_state "$stale_job")" = FAILED
check "reports/last left at night 3" test "$(readlink reports/last)" = night-3

if [ "$failed" -gt 0 ]; then
    echo "slurm recipe: logs:"; tail -n 5 shards/*.log "$work"/log/*.log 2>/dev/null
fi
echo "slurm recipe: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
