#!/bin/bash
# Submits an oit suite to Slurm: an array of N shards, then a merge job that
# waits for all of them (afterany: it also runs when a shard fails, and names
# it). Prints both job ids.
#
#   examples/slurm/submit.sh SUITE N OUT     e.g.  examples/slurm/submit.sh --default 4 $PWD/suite-out
#
# OIT (optional): the oit binary every node can run (default: oit on PATH).
set -euo pipefail
SUITE=${1:?usage: submit.sh SUITE N OUT}
N=${2:?usage: submit.sh SUITE N OUT}
OUT=${3:?usage: submit.sh SUITE N OUT}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT"
export SUITE OUT OIT=${OIT:-oit}
array=$(sbatch --parsable --array=1-"$N" --chdir="$OUT" --export=ALL "$here/suite.sbatch")
merge=$(sbatch --parsable --dependency=afterany:"$array" --chdir="$OUT" --export=ALL "$here/merge.sbatch")
echo "array job $array (shards 1-$N), merge job $merge -> $OUT/merged"
