#!/bin/bash
# Queues tonight's shards (an array job) and the merge, which runs after the array whatever its
# outcome (afterany), so a failed node still gives a merge that names the missing shard.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p shards
jid=$(sbatch --parsable "$@" "$here/nightly.sbatch")
sbatch --parsable --dependency="afterany:${jid%%;*}" "$here/merge.sbatch"
