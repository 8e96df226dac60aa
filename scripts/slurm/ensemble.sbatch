#!/usr/bin/env bash
# One shard of an ensemble, as one task of a Slurm job array:
#   sbatch --array=0-$((K-1)) scripts/slurm/ensemble.sbatch CONFIG ROOT [lbmpc run flags…]
# Task i runs `lbmpc run CONFIG --shard i/K` into ROOT/shard-i/ (K = the
# array's task count); merge.sbatch, submitted with --dependency=afterok on
# the array, turns ROOT/shard-*/ into ROOT/merged/. The binary is $LBMPC
# (default: lbmpc on PATH); threads = the task's --cpus-per-task.
#SBATCH --job-name=lbmpc-ensemble
#SBATCH --cpus-per-task=1
set -euo pipefail
config=$1 root=$2
shift 2
i=${SLURM_ARRAY_TASK_ID:?run as a job array (sbatch --array=0-K-1)}
k=${SLURM_ARRAY_TASK_COUNT:?run as a job array (sbatch --array=0-K-1)}
exec "${LBMPC:-lbmpc}" run "$config" --shard "$i/$k" --out "$root/shard-$i" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet "$@"
