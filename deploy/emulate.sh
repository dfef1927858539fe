#!/bin/bash
# Shell emulation of the Kubernetes and CI-matrix recipes: runs the exact shell commands of
# deploy/kubernetes/*.yaml and deploy/ci-matrix/nightly.yml as the README shows them (read from
# README.md, and checked to be the files' own, not copied) the way the scheduler would, and checks that the merged results.csv, results.parquet and
# index.html are byte-identical with an unsharded run.
# - Kubernetes: the 8 indexed pods run at once in one shared folder (the volume), with
#   JOB_COMPLETION_INDEX set; then the merge Job's command, twice (reports/last rotates).
# - CI matrix: each matrix job runs in its own fresh checkout (another machine), its shard folder
#   is "uploaded" to an artefact store; the merge job gets a fresh checkout plus all artefacts.
# Usage: deploy/emulate.sh PATH/TO/routes2report
set -u
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/.." && pwd)
bin=$(realpath "${1:-$repo/target/release/routes2report}")
work=$(mktemp -d /tmp/r2r-emulate.XXXXXX)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/bin"
ln -s "$bin" "$work/bin/routes2report"
export PATH="$work/bin:$PATH"
passed=0
failed=0
check() {
    if "${@:2}"; then passed=$((passed + 1)); echo "emulate: ok: $1"
    else failed=$((failed + 1)); echo "emulate: FAILED: $1"; fi
}
# The indented block after the first line matching $1 in file $2 (a YAML `- |` block).
block_after() {
    awk -v pat="$1" '
        found == 1 && /^[[:space:]]*$/ { exit }
        found == 1 { match($0, /^[[:space:]]*/); if (indent == "") indent = RLENGTH; if (RLENGTH < indent) exit; print substr($0, indent + 1); next }
        $0 ~ pat { found = 1 }
    ' "$2"
}
# The command of the `- run:` step that contains $1.
run_step() { grep -m1 -- "- run: .*$1" "$2" | sed 's/^[[:space:]]*- run: //'; }
# The fenced sh block of README.md whose first line is "# $1" (without that line): the
# commands the README shows, which are the ones run below.
readme_block() {
    awk -v head="# $1" '
        /^```sh$/ { inside = 1; first = 1; next }
        /^```$/ { if (take) exit; inside = 0; next }
        inside && first { first = 0; if ($0 == head) take = 1; next }
        inside && take { print }
    ' "$repo/README.md"
}

checkout() { # a fresh "checkout": the manifest and routes under nightly/
    mkdir -p "$1/nightly"
    cp -r "$repo/fixtures/portfolio/drives" "$repo/fixtures/portfolio/tracks" "$1/nightly/"
    printf 'routes = ["drives/*.csv", "tracks/*.gpx"]\nvehicles = ["x5-40e", "leaf-ze0"]\n' > "$1/nightly/portfolio.toml"
}
same() { cmp -s "$1" "$2"; }

# --- Kubernetes ---------------------------------------------------------------------------
k8s="$here/kubernetes"
shard_cmd=$(block_after '^ *- \|' "$k8s/nightly-job.yaml")
merge_cmd=$(block_after '^ *- \|' "$k8s/merge-job.yaml")
check "kubernetes: README shows the pod command of nightly-job.yaml" \
    test "$(readme_block deploy/kubernetes/nightly-job.yaml)" = "$shard_cmd"
check "kubernetes: README shows the command of merge-job.yaml" \
    test "$(readme_block deploy/kubernetes/merge-job.yaml)" = "$merge_cmd"
shard_cmd=$(readme_block deploy/kubernetes/nightly-job.yaml)
merge_cmd=$(readme_block deploy/kubernetes/merge-job.yaml)
completions=$(sed -n 's/^ *completions: *\([0-9]*\).*/\1/p' "$k8s/nightly-job.yaml")
vol="$work/k8s-volume"
checkout "$vol"
(cd "$vol" && routes2report portfolio nightly/portfolio.toml --out reference >/dev/null 2>&1)
pods=()
for ((i = 0; i < completions; i++)); do
    (cd "$vol" && JOB_COMPLETION_INDEX=$i sh -c "$shard_cmd" >/dev/null 2>&1) &
    pods+=($!)
done
pod_failures=0
for pid in "${pods[@]}"; do wait "$pid" || pod_failures=$((pod_failures + 1)); done
check "kubernetes: all $completions pods succeed (exit 1 of a shard is success)" test "$pod_failures" -eq 0
(cd "$vol" && bash -c "$merge_cmd" >/dev/null 2>&1)
check "kubernetes: merge Job succeeds" test $? -eq 0
night=$(cd "$vol" && readlink reports/last)
for f in results.csv results.parquet index.html; do
    check "kubernetes: merged $f byte-identical with the unsharded run" same "$vol/reports/$night/$f" "$vol/reference/$f"
done
# A second merge the same night: it compares against reports/last (itself), still rotates.
(cd "$vol" && bash -c "$merge_cmd" >/dev/null 2>&1)
check "kubernetes: second merge compares against reports/last" grep -q "Changes against the baseline" "$vol/reports/$night/index.html"

# --- CI matrix ----------------------------------------------------------------------------
wf="$here/ci-matrix/nightly.yml"
shard_step=$(run_step 'portfolio' "$wf")
merge_step=$(run_step 'merge' "$wf")
check "ci matrix: README shows the shard and merge steps" \
    test "$(readme_block deploy/ci-matrix/nightly.yml)" = "$shard_step"$'\n'"$merge_step"
shard_step=$(readme_block deploy/ci-matrix/nightly.yml | sed -n 1p)
merge_step=$(readme_block deploy/ci-matrix/nightly.yml | sed -n 2p)
shards=$(sed -n 's/.*matrix: { shard: \[\([0-9, ]*\)\] }.*/\1/p' "$wf" | tr -d ',')
store="$work/artifacts"
mkdir -p "$store"
for s in $shards; do
    runner="$work/runner-shard-$s"
    checkout "$runner"
    cmd=${shard_step//'${{ matrix.shard }}'/$s}
    (cd "$runner" && bash -c "$cmd" >/dev/null 2>&1)
    check "ci matrix: shard $s step passes" test $? -eq 0
    cp -r "$runner/shard-$s" "$store/"
done
runner="$work/runner-merge"
checkout "$runner"
cp -r "$store"/* "$runner/"
(cd "$runner" && bash -c "$merge_step" >/dev/null 2>"$work/merge.err")
status=$?
check "ci matrix: merge step passes (exit 1, some fixture routes fail on purpose, is a pass)" test "$status" -eq 0
for f in results.csv results.parquet index.html; do
    check "ci matrix: merged $f byte-identical with the unsharded run" same "$runner/portfolio/$f" "$vol/reference/$f"
done

echo "emulate: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
