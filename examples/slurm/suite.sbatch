#!/bin/bash
# One shard of an oit suite per array task. Submit with examples/slurm/submit.sh
# (which adds the dependent merge job), or by hand:
#
#   sbatch --array=1-4 --export=ALL,SUITE=--default,OUT=$PWD/suite-out examples/slurm/suite.sbatch
#
# SUITE: a suite file (.toml/.json), or --default for the built-in one.
# OUT:   a folder every node sees (shared file system); shard I writes OUT/shard-I.
# OIT:   the oit binary (default: oit on PATH).
# The array's size is the shard count: task I of an array 1-N runs shard I/N.
#SBATCH --job-name=oit-suite
#SBATCH --array=1-4
#SBATCH --cpus-per-task=2
#SBATCH --output=oit-suite-%A_%a.out
set -euo pipefail
: "${SUITE:?set SUITE to a suite file or --default}"
: "${OUT:?set OUT to a shared output folder}"
OIT=${OIT:-oit}
N=${SLURM_ARRAY_TASK_COUNT:-$((SLURM_ARRAY_TASK_MAX - SLURM_ARRAY_TASK_MIN + 1))}
I=$((SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN + 1))
echo "job ${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID} on $(hostname): shard $I/$N of $SUITE -> $OUT/shard-$I"
# The CPU back end uses every core it sees; give it the job's allocation.
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-2}
exec "$OIT" suite $SUITE --shard "$I/$N" --out-dir "$OUT/shard-$I"
