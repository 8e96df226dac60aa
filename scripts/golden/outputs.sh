#!/usr/bin/env bash
# Writes the outputs of a fixed set of small `lbmpc` commands into OUT, with
# the wall-clock fields (summary.json "timing", timing.csv, "wall_s",
# "time_per_step_s", the time column of the compare table) removed, the
# "checksum" of the files lbmpc reads back too (a sweep result's covers its
# wall_s), and
# prints one SHA-256 line per file. Two
# binaries that print the same lines write the same bytes for every command
# here: a refactoring that must change no output runs it with the binary
# before and after and compares (docs/development.md, "Outputs that must not
# change").
#
#   scripts/golden/outputs.sh LBMPC_BINARY OUT > OUT.sha256
set -euo pipefail
bin=$(realpath "$1")
out=$2
root=$(cd "$(dirname "$0")/../.." && pwd)
rm -rf "$out"
mkdir -p "$out"
cd "$root"
q=(--quiet)
"$bin" run configs/paper.toml --episodes 4 --steps 500 --threads 2 --out "$out/run" "${q[@]}" >/dev/null
"$bin" run configs/dean_laplacian.toml --episodes 3 --steps 300 --out "$out/run_dean" "${q[@]}" >/dev/null
"$bin" run configs/paper.toml --episodes 5 --steps 200 --shard 0/2 --out "$out/shard0" "${q[@]}" >/dev/null
"$bin" run configs/paper.toml --episodes 5 --steps 200 --shard 1/2 --out "$out/shard1" "${q[@]}" >/dev/null
"$bin" merge "$out/shard0" "$out/shard1" --out "$out/merged" "${q[@]}" >/dev/null
rm -rf "$out/shard0" "$out/shard1"
"$bin" compare configs/paper.toml --episodes 3 --steps 400 --out "$out/compare" "${q[@]}" >/dev/null 2>&1
"$bin" compare configs/compare/paper_c_sweep.toml --episodes 2 --steps 150 --out "$out/c_sweep" "${q[@]}" >/dev/null 2>&1
"$bin" sweep configs/sweeps/paper_horizon_excitation.toml --episodes 2 --steps 100 --out "$out/sweep" "${q[@]}" >/dev/null
"$bin" region configs/sweeps/theorem_region_noise.toml --out "$out/region" "${q[@]}" >/dev/null
"$bin" tube configs/paper.toml --episodes 20 --steps 300 --out "$out/tube" "${q[@]}" >/dev/null
"$bin" bounds configs/paper.toml --json >"$out/bounds.json"
"$bin" check configs/paper.toml --json --samples 40 >"$out/check.json"
"$bin" evaluate configs/paper.toml --state 1.5,-2 --json >"$out/evaluate.json"
"$bin" compare configs/paper.toml --episodes 2 --steps 200 --out "$out/compare_text" >"$out/compare_stdout.txt" 2>&1 || true
# Wall-clock fields and the echo of the output folder's own path.
find "$out" -name timing.csv -delete
find "$out" -name '*.json' -print0 | xargs -0 python3 -c '
import json, sys
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in ("timing", "wall_s", "time_per_step_s", "checksum")}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
for p in sys.argv[1:]:
    try:
        text = open(p).read()
        v = json.loads(text)
    except ValueError:
        continue
    open(p, "w").write(json.dumps(strip(v), indent=2, sort_keys=True) + "\n")
'
sed -i -E -e 's/in [0-9.]+ s \([^)]*\)//' -e 's/[|] [0-9.]+ [|]$/| T |/' -e "s#$out#OUT#g" "$out/compare_stdout.txt"
(cd "$out" && find . -type f | LC_ALL=C sort | xargs sha256sum)
