#!/usr/bin/env bash
# One shard of an ensemble, as one task of a Slurm job array:
#   sbatch --array=0-$((K-1)) scripts/slurm/ensemble.sbatch CONFIG K ROOT [lbmpc run flags…]
# Task i runs `lbmpc run CONFIG --shard i/K` into ROOT/shard-i/; merge.sbatch,
# submitted with --dependency=afterok on the array, turns ROOT/shard-*/
# into ROOT/merged/. K is an argument, never the array's task count, so a
# failed task resubmitted alone (`sbatch --array=3 … CONFIG K ROOT`) runs
# exactly shard 3/K again. The binary is $LBMPC (default: lbmpc on PATH);
# threads = the task's --cpus-per-task.
#SBATCH --job-name=lbmpc-ensemble
#SBATCH --cpus-per-task=1
set -euo pipefail
[[ $# -ge 3 ]] || { echo "usage: sbatch --array=0-\$((K-1)) $0 CONFIG K ROOT [lbmpc run flags…]" >&2; exit 2; }
config=$1 k=$2 root=$3
shift 3
i=${SLURM_ARRAY_TASK_ID:?run as a job array (sbatch --array=0-K-1)}
[[ $k =~ ^[1-9][0-9]*$ ]] || { echo "$0: K = $k must be a positive integer (the shard count)" >&2; exit 2; }
((i < k)) || { echo "$0: array task $i is not a shard of K = $k (tasks 0…$((k - 1)))" >&2; exit 2; }
exec "${LBMPC:-lbmpc}" run "$config" --shard "$i/$k" --out "$root/shard-$i" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet "$@"
