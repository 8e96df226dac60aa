#!/usr/bin/env bash
# The merge after a sharded ensemble or sweep (submit with
# --dependency=afterok:ARRAY_JOB_ID):
#   sbatch --dependency=afterok:JOB scripts/slurm/merge.sbatch ROOT K [lbmpc merge flags…]
# Merges ROOT/shard-0 … ROOT/shard-(K-1) into ROOT/merged/; `lbmpc merge`
# names any shard that is missing and refuses shards of different configs,
# seeds, builds or platforms (CPU SIMD level, math library: keep the array
# on one node type with SBATCH_ARGS="--partition=…" or "--constraint=…", or
# pass --allow-mixed-platforms).
#SBATCH --job-name=lbmpc-merge
#SBATCH --cpus-per-task=1
set -euo pipefail
root=$1 k=$2
shift 2
dirs=()
for ((i = 0; i < k; i++)); do dirs+=("$root/shard-$i"); done
exec "${LBMPC:-lbmpc}" merge "${dirs[@]}" --out "$root/merged" --quiet "$@"
