#!/bin/bash
# One shard of the nightly portfolio per array task. Submit with deploy/slurm/submit.sh (it
# also queues the merge job). Run from the folder that holds nightly/ and shards/.
#SBATCH --job-name=routes2report-shard
#SBATCH --array=0-7
#SBATCH --cpus-per-task=4
#SBATCH --output=shards/slurm-%A_%a.log
set -u
: "${ROUTES2REPORT:=routes2report}"
: "${MANIFEST:=nightly/portfolio.toml}"
# The shard count is the array's size, so the two cannot disagree.
SHARDS=${SLURM_ARRAY_TASK_COUNT:-8}
"$ROUTES2REPORT" portfolio "$MANIFEST" --shard "${SLURM_ARRAY_TASK_ID}/${SHARDS}" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" --out "shards/shard-${SLURM_ARRAY_TASK_ID}"
status=$?
# Exit 1 = some routes failed, the shard folder is complete (failures are in its results): not a
# job failure, so the array stays COMPLETED and afterany/afterok both work. Exit 2 (bad manifest
# or arguments) and anything else (no output written) fail the task.
if [ "$status" -eq 1 ]; then exit 0; fi
exit "$status"
