#!/bin/bash
# Merges tonight's shards into reports/<date>, compares against reports/last when there is
# one, then points reports/last at tonight's folder (atomically: a new link renamed over the old).
# Only shards/shard-0 .. shard-$((SHARDS - 1)) are merged: shard folders left by an earlier night
# with more shards are ignored.
#SBATCH --job-name=routes2report-merge
#SBATCH --output=shards/slurm-merge-%j.log
set -u
: "${ROUTES2REPORT:=routes2report}"
: "${MANIFEST:=nightly/portfolio.toml}"
: "${NIGHT:=$(date +%F)}"
: "${SHARDS:=8}"
mkdir -p reports
shards=(); for ((i = 0; i < SHARDS; i++)); do shards+=("shards/shard-$i"); done
baseline=(); [ -e reports/last/results.parquet ] && baseline=(--baseline reports/last)
"$ROUTES2REPORT" merge "${shards[@]}" --manifest "$MANIFEST" --out "reports/$NIGHT" "${baseline[@]}"
status=$?
# 0 = all runs ok, 1 = complete, some routes failed: rotate last, and the job is COMPLETED.
# 2 = refused (a stale or missing shard), 3 = the output could not be written: keep last, FAILED.
if [ $status -le 1 ]; then ln -sfn "$NIGHT" reports/.last.new && mv -T reports/.last.new reports/last && exit 0; fi
exit $status
