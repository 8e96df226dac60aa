"""What ``traces=True`` costs: ``lbmpc.run`` of the paper ensemble (20
episodes × 8000 steps) with and without every episode's trace, interleaved
pair by pair (target: ≤ 1.3× the run without traces).

Each call is timed whole (config loading, the ensemble with the GIL
released, the arrays back into numpy) in wall-clock and CPU time
(``time.process_time``, all threads of the process); on a shared machine
the CPU time is the figure to compare. The load average is printed before
and after.

    python crates/lbmpc-py/bench/traces_cost.py [--pairs 7] [--threads 2]
"""

from __future__ import annotations

import argparse
import os
import pathlib
import statistics
import time

import lbmpc

ROOT = pathlib.Path(__file__).resolve().parents[3]


def timed(config: str, threads: int, traces: bool) -> tuple:
    wall, cpu = time.perf_counter(), time.process_time()
    result = lbmpc.run(config, threads=threads, traces=traces)
    return time.perf_counter() - wall, time.process_time() - cpu, result


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--config", default=str(ROOT / "configs" / "paper.toml"))
    parser.add_argument("--pairs", type=int, default=7)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    ratios_cpu, ratios_wall, cpu_plain, cpu_traces = [], [], [], []
    for k in range(args.pairs):
        # Alternate which of the two goes first.
        order = [False, True] if k % 2 == 0 else [True, False]
        times = {}
        for traces in order:
            wall, cpu, result = timed(args.config, args.threads, traces)
            times[traces] = (wall, cpu)
            assert (result.traces is not None) == traces
        cpu_plain.append(times[False][1])
        cpu_traces.append(times[True][1])
        ratios_cpu.append(times[True][1] / times[False][1])
        ratios_wall.append(times[True][0] / times[False][0])
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print(f"CPU s without traces: median {statistics.median(cpu_plain):.3f}")
    print(f"CPU s with traces:    median {statistics.median(cpu_traces):.3f}")
    print(f"CPU ratio traces / plain: median {statistics.median(ratios_cpu):.3f} "
          f"(range {min(ratios_cpu):.3f}–{max(ratios_cpu):.3f})")
    print(f"wall ratio traces / plain: median {statistics.median(ratios_wall):.3f}")


if __name__ == "__main__":
    main()
