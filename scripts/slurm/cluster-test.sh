#!/usr/bin/env bash
# End-to-end test on a real single-node Slurm cluster (run by .ci/run):
# installs Debian's slurmctld, slurmd and munge if missing, starts munged,
# slurmctld and slurmd for this host with a generated munge key and
# slurm.conf, submits a sharded ensemble and a sharded sweep as job arrays
# with dependent merge jobs (scripts/slurm/submit.sh), waits with a
# deadline, compares the merged outputs byte for byte with local unsharded
# runs, then resubmits one task of each alone (`--array=i`: it must resume
# exactly shard i/K) and compares again, and stops the daemons it started
# by PID.
#
#   scripts/slurm/cluster-test.sh [LBMPC_BINARY]   (default: target/debug/lbmpc)
#
# LBMPC_SKIP_SLURM=1 skips it (one line, exit 0). If Slurm cannot be
# installed, it says so in one line and fails.
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
lbmpc=$(realpath "${1:-$repo/target/debug/lbmpc}")
deadline_s=${LBMPC_SLURM_DEADLINE_S:-600}

if [[ ${LBMPC_SKIP_SLURM:-0} == 1 ]]; then
    echo "slurm cluster test: skipped (LBMPC_SKIP_SLURM=1)"
    exit 0
fi
[[ -x $lbmpc ]] || { echo "slurm cluster test: no lbmpc binary at $lbmpc (build it first)"; exit 1; }

missing=()
for tool in slurmctld slurmd munged mungekey sbatch squeue scontrol sinfo; do
    command -v "$tool" >/dev/null || missing+=("$tool")
done
if ((${#missing[@]})); then
    if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurmctld slurmd slurm-client munge; } >/tmp/lbmpc-slurm-apt.log 2>&1; then
        echo "slurm cluster test: FAILED: cannot install slurmctld/slurmd/munge with apt-get (missing: ${missing[*]}; log: /tmp/lbmpc-slurm-apt.log; set LBMPC_SKIP_SLURM=1 to skip)"
        exit 1
    fi
fi

work=$(mktemp -d /tmp/lbmpc-slurm.XXXXXX)
# munged wants its socket's folders searchable by everyone, its key private.
chmod 755 "$work"
pids=()
cleanup() {
    local status=$?
    # Stop what this script started, newest first, by PID.
    for ((j = ${#pids[@]} - 1; j >= 0; j--)); do
        kill "${pids[j]}" 2>/dev/null || true
    done
    for pid in "${pids[@]}"; do
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -9 "$pid" 2>/dev/null || true
    done
    if ((status != 0)); then
        echo "slurm cluster test: FAILED; daemon logs:" >&2
        tail -n 20 "$work"/*.log >&2 2>/dev/null || true
    fi
    rm -rf "$work"
    exit "$status"
}
trap cleanup EXIT

host=$(hostname -s)
mkdir -p "$work/state" "$work/spool" "$work/munge" "$work/key"
chmod 755 "$work/munge"
chmod 700 "$work/key"
mungekey -c -k "$work/key/munge.key"
munged -F --key-file="$work/key/munge.key" --socket="$work/munge/munge.socket" \
    --pid-file="$work/munge/munged.pid" --seed-file="$work/munge/munge.seed" \
    --log-file="$work/munged.log" &>"$work/munged.out.log" &
pids+=($!)
# Ports out of the usual range, so a system Slurm on this host is not disturbed.
cat >"$work/slurm.conf" <<CONF
ClusterName=lbmpctest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge/munge.socket
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
MinJobAge=600
NodeName=$host CPUs=2 State=UNKNOWN
PartitionName=lbmpc Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm.conf
for _ in $(seq 100); do [[ -S $work/munge/munge.socket ]] && break; sleep 0.1; done
[[ -S $work/munge/munge.socket ]] || { echo "slurm cluster test: FAILED: munged did not start" >&2; exit 1; }
slurmctld -D -i -f "$SLURM_CONF" &>"$work/slurmctld.out.log" &
pids+=($!)
slurmd -D -f "$SLURM_CONF" &>"$work/slurmd.out.log" &
pids+=($!)

wait_until() { # DESCRIPTION SECONDS COMMAND…
    local what=$1 limit=$2
    shift 2
    local end=$((SECONDS + limit))
    until "$@" >/dev/null 2>&1; do
        if ((SECONDS >= end)); then
            echo "slurm cluster test: FAILED: $what not reached within ${limit} s" >&2
            return 1
        fi
        sleep 1
    done
}
node_idle() { sinfo -h -n "$host" -o %T | grep -q '^idle'; }
wait_until "an idle node" 60 node_idle

out=$work/out
mkdir -p "$out"
export LBMPC=$lbmpc
cd "$repo"
ens_flags=(--episodes 8 --steps 150)
sweep_flags=(--episodes 2 --steps 60)
sweep_config=configs/sweeps/paper_horizon_excitation.toml
ens_job=$(scripts/slurm/submit.sh run configs/paper.toml 4 "$out/ensemble" "${ens_flags[@]}")
sweep_job=$(scripts/slurm/submit.sh sweep "$sweep_config" 3 "$out/sweep" "${sweep_flags[@]}")
echo "slurm cluster test: submitted ensemble (merge job $ens_job) and sweep (merge job $sweep_job) to $host"

# Meanwhile the local, unsharded reference runs.
"$lbmpc" run configs/paper.toml "${ens_flags[@]}" --threads 2 --quiet --out "$out/local-ensemble" >/dev/null
"$lbmpc" sweep "$sweep_config" "${sweep_flags[@]}" --threads 2 --quiet --out "$out/local-sweep" >/dev/null

job_done() { [[ -z $(squeue -h -j "$1" 2>/dev/null) ]]; }
wait_until "the end of merge job $ens_job" "$deadline_s" job_done "$ens_job"
wait_until "the end of merge job $sweep_job" "$deadline_s" job_done "$sweep_job"
for job in "$ens_job" "$sweep_job"; do
    state=$(scontrol -o show job "$job" | grep -o 'JobState=[A-Z_]*')
    if [[ $state != JobState=COMPLETED ]]; then
        echo "slurm cluster test: FAILED: merge job $job ended with $state" >&2
        cat "$out"/*/logs/*.out >&2 || true
        exit 1
    fi
done

# summary.json without its "timing" object (the only part that may differ).
strip_timing() { awk '/^  "timing": \{/ { skip = 1 } !skip { print } skip && /^  \},?$/ { skip = 0 }' "$1"; }
compared=0
same() { # A B
    if ! cmp -s "$1" "$2"; then
        echo "slurm cluster test: FAILED: $1 differs from $2" >&2
        exit 1
    fi
    compared=$((compared + 1))
}
for f in ensemble.csv figure.svg states.svg estimation_error.svg; do
    same "$out/ensemble/merged/$f" "$out/local-ensemble/$f"
done
same <(strip_timing "$out/ensemble/merged/summary.json") <(strip_timing "$out/local-ensemble/summary.json")
same "$out/sweep/merged/sweep.csv" "$out/local-sweep/sweep.csv"
for run in "$out"/local-sweep/runs/*/; do
    index=$(basename "$run")
    same "$out/sweep/merged/runs/$index/ensemble.csv" "$run/ensemble.csv"
done

# A failed task resubmitted alone resumes exactly its shard (K is an
# argument of the scripts, not the array's task count): ensemble shard 2
# of 4 is removed and task 2 alone resubmitted (`--array=2`); in sweep shard
# 1 of 3 one combination's result is removed and task 1 alone resubmitted,
# which runs that combination only. Both are merged again and compared.
rm -rf "$out/ensemble/shard-2"
combos=$(find "$out/local-sweep/runs" -mindepth 1 -maxdepth 1 -type d | wc -l)
mine=()
for ((c = 1; c < combos; c += 3)); do mine+=("$c"); done
((${#mine[@]} >= 2)) || { echo "slurm cluster test: FAILED: sweep shard 1/3 has fewer than 2 combinations" >&2; exit 1; }
victim=${mine[0]} kept=${mine[1]}
rm "$out/sweep/shard-1/runs/$victim/result.json"
kept_before=$(sha256sum <"$out/sweep/shard-1/runs/$kept/result.json")
resub_ens=$(sbatch --parsable --export=ALL --array=2 --output="$out/ensemble/logs/%x-%A_%a.out" \
    scripts/slurm/ensemble.sbatch configs/paper.toml 4 "$out/ensemble" "${ens_flags[@]}")
resub_sweep=$(sbatch --parsable --export=ALL --array=1 --output="$out/sweep/logs/%x-%A_%a.out" \
    scripts/slurm/sweep.sbatch "$sweep_config" 3 "$out/sweep" "${sweep_flags[@]}")
resub_ens=${resub_ens%%;*} resub_sweep=${resub_sweep%%;*}
echo "slurm cluster test: resubmitted ensemble task 2 (job $resub_ens) and sweep task 1 (job $resub_sweep) alone"
wait_until "the end of job $resub_ens" "$deadline_s" job_done "$resub_ens"
wait_until "the end of job $resub_sweep" "$deadline_s" job_done "$resub_sweep"
for job in "$resub_ens" "$resub_sweep"; do
    state=$(scontrol -o show job "$job" | grep -o 'JobState=[A-Z_]*' | sort -u)
    if [[ $state != JobState=COMPLETED ]]; then
        echo "slurm cluster test: FAILED: resubmitted job $job ended with $state" >&2
        cat "$out"/*/logs/*.out >&2 || true
        exit 1
    fi
done
grep -q '"shard": "2/4"' "$out/ensemble/shard-2/shard.json" || {
    echo "slurm cluster test: FAILED: the resubmitted ensemble task did not write shard 2/4" >&2
    exit 1
}
[[ -f $out/sweep/shard-1/runs/$victim/result.json ]] || {
    echo "slurm cluster test: FAILED: the resubmitted sweep task did not run combination $victim again" >&2
    exit 1
}
[[ $(sha256sum <"$out/sweep/shard-1/runs/$kept/result.json") == "$kept_before" ]] || {
    echo "slurm cluster test: FAILED: the resubmitted sweep task ran the complete combination $kept again" >&2
    exit 1
}
"$lbmpc" merge "$out"/ensemble/shard-{0,1,2,3} --out "$out/ensemble/merged-again" --quiet >/dev/null
"$lbmpc" merge "$out"/sweep/shard-{0,1,2} --out "$out/sweep/merged-again" --quiet >/dev/null
for f in ensemble.csv figure.svg states.svg estimation_error.svg; do
    same "$out/ensemble/merged-again/$f" "$out/local-ensemble/$f"
done
same "$out/sweep/merged-again/sweep.csv" "$out/local-sweep/sweep.csv"
same "$out/sweep/merged-again/runs/$victim/ensemble.csv" "$out/local-sweep/runs/$victim/ensemble.csv"
echo "slurm cluster test: ok: 2 job arrays (4 + 3 tasks), 2 dependent merges and 2 single resubmitted tasks (--array=2 of 4, --array=1 of 3) on $host; $compared files byte-identical to local runs"
