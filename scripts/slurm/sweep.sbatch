#!/usr/bin/env bash
# One shard of a parameter sweep, as one task of a Slurm job array:
#   sbatch --array=0-$((K-1)) scripts/slurm/sweep.sbatch CONFIG ROOT [lbmpc sweep flags…]
# Task i runs `lbmpc sweep CONFIG --shard i/K` (the combinations with
# index ≡ i mod K) into ROOT/shard-i/; merge.sbatch, submitted with
# --dependency=afterok on the array, merges ROOT/shard-*/ into ROOT/merged/.
# A task that is requeued or resubmitted skips its complete combinations.
#SBATCH --job-name=lbmpc-sweep
#SBATCH --cpus-per-task=1
set -euo pipefail
config=$1 root=$2
shift 2
i=${SLURM_ARRAY_TASK_ID:?run as a job array (sbatch --array=0-K-1)}
k=${SLURM_ARRAY_TASK_COUNT:?run as a job array (sbatch --array=0-K-1)}
exec "${LBMPC:-lbmpc}" sweep "$config" --shard "$i/$k" --out "$root/shard-$i" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet "$@"
