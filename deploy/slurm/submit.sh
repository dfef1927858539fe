#!/bin/bash
# Queues tonight's shards (an array job) and the merge, which runs after the array whatever its
# outcome (afterany), so a failed node still gives a merge that names the missing shard. Run
# from the folder that holds nightly/ and deploy/ (bash deploy/slurm/submit.sh). The lines
# below are the README's: deploy/slurm/test.sh checks that they are the same and runs the
# README's copy on a real Slurm.
set -eu
# --- README: submit ---
: "${SHARDS:=8}" "${CPUS:=2}"   # shards in the array; CPUs per shard (its --jobs)
mkdir -p shards reports        # the jobs' logs go to shards/: it must exist before they start
jid=$(sbatch --parsable --array=0-$((SHARDS - 1)) --cpus-per-task="$CPUS" deploy/slurm/nightly.sbatch)
sbatch --parsable --dependency=afterany:"${jid%%;*}" --export=ALL,SHARDS="$SHARDS" deploy/slurm/merge.sbatch
# --- end ---
