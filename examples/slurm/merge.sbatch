#!/bin/bash
# Merges the shards of an oit suite: submitted by submit.sh with
# --dependency=afterany on the array, so it runs even when a shard failed or
# was killed, and names that shard (and exits non-zero) instead of leaving it
# silently out. OUT as in suite.sbatch; the merged files go to OUT/merged.
#SBATCH --job-name=oit-suite-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=oit-suite-merge-%j.out
set -euo pipefail
: "${OUT:?set OUT to the output folder of the suite}"
OIT=${OIT:-oit}
echo "job $SLURM_JOB_ID on $(hostname): merging $OUT/shard-* -> $OUT/merged"
exec "$OIT" suite merge "$OUT"/shard-* --out-dir "$OUT/merged"
