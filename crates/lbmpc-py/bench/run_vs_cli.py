"""``lbmpc.run`` from Python against the ``lbmpc run`` CLI on the paper
ensemble (20 episodes × 8000 steps), interleaved pair by pair.

For each pair: the CLI process (``lbmpc run configs/paper.toml --quiet``,
which also writes the CSV and the SVG figures) with its own ensemble time
``timing.wall_s`` from summary.json, and the ``lbmpc.run`` call (wall time
of the whole call: config loading, the ensemble with the GIL released,
summary and per-step arrays back into numpy). The summaries agree apart from
``timing`` (checked). Besides wall clock, the CPU time of each (the child
process's from ``getrusage``, the call's from ``time.process_time``) is
compared: on a machine shared with other jobs the wall clock mostly
measures the waiting for a core.

    python crates/lbmpc-py/bench/run_vs_cli.py --cli target/release/lbmpc [--pairs 7]
"""

from __future__ import annotations

import argparse
import json
import resource
import pathlib
import statistics
import subprocess
import tempfile
import time

import lbmpc

ROOT = pathlib.Path(__file__).resolve().parents[3]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--cli", required=True, help="the lbmpc binary (a release build)")
    parser.add_argument("--config", default=str(ROOT / "configs" / "paper.toml"))
    parser.add_argument("--pairs", type=int, default=7)
    args = parser.parse_args()

    cli_process, cli_ensemble, py_call, py_ensemble, cli_cpu, py_cpu = [], [], [], [], [], []
    with tempfile.TemporaryDirectory() as out:
        for _ in range(args.pairs):
            start, child = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
            subprocess.run([args.cli, "run", args.config, "--out", out, "--quiet"], check=True,
                           stdout=subprocess.DEVNULL)
            cli_process.append(time.perf_counter() - start)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cli_cpu.append(after.ru_utime + after.ru_stime - child.ru_utime - child.ru_stime)
            summary = json.loads((pathlib.Path(out) / "summary.json").read_text())
            cli_ensemble.append(summary["timing"]["wall_s"])
            start, cpu = time.perf_counter(), time.process_time()
            result = lbmpc.run(args.config)
            py_call.append(time.perf_counter() - start)
            py_cpu.append(time.process_time() - cpu)
            py_ensemble.append(result.summary["timing"]["wall_s"])
            strip = lambda s: {k: v for k, v in s.items() if k != "timing"}  # noqa: E731
            assert strip(summary) == strip(result.summary)
    med = statistics.median
    print(f"pairs: {args.pairs}; threads: {result.summary['timing']['threads']}")
    print(f"CLI process (incl. writing outputs): median {med(cli_process):.3f} s")
    print(f"CLI ensemble (timing.wall_s):        median {med(cli_ensemble):.3f} s")
    print(f"lbmpc.run call (whole call):         median {med(py_call):.3f} s")
    print(f"lbmpc.run ensemble (timing.wall_s):  median {med(py_ensemble):.3f} s")
    ratios = [p / c for p, c in zip(py_call, cli_ensemble)]
    print(f"lbmpc.run call / CLI ensemble: median {med(ratios):.3f} (pairwise)")
    ratios = [p / c for p, c in zip(py_ensemble, cli_ensemble)]
    print(f"ensemble time Python / CLI:    median {med(ratios):.3f} (pairwise)")
    print(f"CPU time: CLI process median {med(cli_cpu):.3f} s (incl. writing outputs), "
          f"lbmpc.run call median {med(py_cpu):.3f} s")
    ratios = [p / c for p, c in zip(py_cpu, cli_cpu)]
    print(f"CPU time lbmpc.run / CLI process: median {med(ratios):.3f} (pairwise)")


if __name__ == "__main__":
    main()
