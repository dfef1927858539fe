#!/bin/bash
# Merges the shards of tonight into reports/<date>, compares against reports/last when there is
# one, then points reports/last at tonight's folder (atomically: a new link renamed over the old).
#SBATCH --job-name=routes2report-merge
#SBATCH --output=shards/slurm-merge-%j.log
set -u
: "${ROUTES2REPORT:=routes2report}"
: "${MANIFEST:=nightly/portfolio.toml}"
: "${NIGHT:=$(date +%F)}"
mkdir -p reports
baseline=()
# The first night has no reports/last: merge without a baseline.
if [ -e reports/last/results.parquet ]; then baseline=(--baseline reports/last); fi
"$ROUTES2REPORT" merge shards/shard-* --manifest "$MANIFEST" --out "reports/$NIGHT" "${baseline[@]}"
status=$?
# 0 = all runs ok, 1 = merged, some routes failed: both wrote a complete folder, so rotate.
# 2 = refused (a stale or missing shard, bad input): keep last as it is.
if [ "$status" -le 1 ]; then
    ln -sfn "$NIGHT" reports/.last.new && mv -T reports/.last.new reports/last
fi
exit "$status"
