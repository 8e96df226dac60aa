#!/usr/bin/env bash
# Submits a sharded ensemble or sweep as a Slurm job array plus a dependent
# merge job, and prints the merge job's id:
#   scripts/slurm/submit.sh run|sweep CONFIG K ROOT [lbmpc flags…]
# Outputs: ROOT/shard-i/ per task, ROOT/merged/ after the merge, and the
# jobs' logs in ROOT/logs/. K is passed to every task, so one failed task
# can be resubmitted alone with the same K (docs/sweeps.md, "Sweep
# shards"). Extra sbatch options: $SBATCH_ARGS (e.g.
# "--partition=short --time=02:00:00"). The binary is $LBMPC (exported to
# the jobs; default: lbmpc on PATH).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
usage() { echo "usage: $0 run|sweep CONFIG K ROOT [lbmpc flags…]" >&2; exit 2; }
[[ $# -ge 4 ]] || usage
kind=$1 config=$2 k=$3 root=$4
shift 4
case $kind in
    run) script=$here/ensemble.sbatch ;;
    sweep) script=$here/sweep.sbatch ;;
    *) usage ;;
esac
[[ $k =~ ^[1-9][0-9]*$ ]] || { echo "$0: K = $k must be a positive integer" >&2; exit 2; }
mkdir -p "$root/logs"
export LBMPC=${LBMPC:-lbmpc}
# shellcheck disable=SC2086 # SBATCH_ARGS is a list of options
array=$(sbatch --parsable --export=ALL ${SBATCH_ARGS:-} --array="0-$((k - 1))" \
    --output="$root/logs/%x-%A_%a.out" "$script" "$config" "$k" "$root" "$@")
array=${array%%;*}
merge_flags=()
# The sweep's heat-map metric applies to its merge too.
if [[ $kind == sweep ]]; then
    for ((j = 1; j <= $#; j++)); do
        if [[ ${!j} == --metric ]]; then n=$((j + 1)); merge_flags+=(--metric "${!n}"); fi
    done
fi
# shellcheck disable=SC2086
merge=$(sbatch --parsable --export=ALL ${SBATCH_ARGS:-} --dependency="afterok:$array" \
    --output="$root/logs/%x-%j.out" "$here/merge.sbatch" "$root" "$k" "${merge_flags[@]}")
echo "${merge%%;*}"
