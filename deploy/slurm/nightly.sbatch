#!/bin/bash
# One shard of the nightly portfolio per array task. Submit with deploy/slurm/submit.sh, which
# sets the array (--array=0-$((SHARDS - 1))) and the CPUs per task (--cpus-per-task=$CPUS) and
# queues the merge job. Run from the folder that holds nightly/, shards/ and reports/.
#SBATCH --job-name=routes2report-shard
#SBATCH --output=shards/slurm-%A_%a.log
set -u
: "${ROUTES2REPORT:=routes2report}"
: "${MANIFEST:=nightly/portfolio.toml}"
if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
    echo "nightly.sbatch: submit as an array (deploy/slurm/submit.sh)" >&2
    exit 2
fi
# The shard count is the array's size, so the two cannot disagree.
"$ROUTES2REPORT" portfolio "$MANIFEST" --shard "${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" --out "shards/shard-${SLURM_ARRAY_TASK_ID}"
status=$?
# 1 = complete, some routes failed (the failures are in its results): not a job failure, so
# the array stays COMPLETED. 2 (bad manifest or arguments) and 3 (the output could not be
# written; the previous shard folder is kept) fail the task.
if [ $status -eq 1 ]; then exit 0; fi
exit $status
