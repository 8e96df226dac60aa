"""Overhead of a Python-driven closed-loop step beyond the same step in Rust.

The paper's experiment, one episode of T steps on one thread, timed two ways
in the same process, interleaved over several rounds:

- Rust: ``lbmpc.run(config, episodes=1, steps=T, threads=1)`` — the
  runner's loop (controller input, noise, plant step, RLS observe, plus
  recording |x_t| and ‖θ̂_t − θ*‖₂ every step); its own ``timing.wall_s``.
- Python: the same episode written in Python — ``u = ctrl.input(x)``,
  ``x = plant.step(u)``, ``ctrl.observe(x)`` — with numpy arrays in and out.

Both produce the same trajectory (checked at the end), so the difference per
step is the cost of the three Python ↔ Rust crossings (argument checks,
numpy conversion, the interpreter's loop), an upper bound for
``input`` + ``observe`` alone (the Rust loop also records two norms per
step, which the Python loop does not).

Both sides are timed by the process's CPU time (``time.process_time``, all
threads): on a machine shared with other jobs the wall clock mostly measures
the waiting for a core, the CPU time the work. Long episodes (10⁵ steps)
make the fixed costs of ``run`` (a one-thread rayon pool, the summary)
negligible. The wall-clock figures are printed as well.

    python crates/lbmpc-py/bench/step_overhead.py [--steps 100000] [--rounds 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import lbmpc


def python_loop(config: dict, steps: int) -> tuple:
    plant = lbmpc.Plant.from_config(config)
    ctrl = lbmpc.Controller.from_config(config)
    x = plant.state
    input_, step, observe = ctrl.input, plant.step, ctrl.observe
    cpu, wall = time.process_time(), time.perf_counter()
    for _ in range(steps):
        x = step(input_(x))
        observe(x)
    return time.process_time() - cpu, time.perf_counter() - wall, x


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=100000)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    config = lbmpc.paper_config()
    config["run"].update(steps=args.steps, episodes=1)

    rust, py, rust_wall, py_wall, last = [], [], [], [], None
    for _ in range(args.rounds):
        cpu = time.process_time()
        result = lbmpc.run(config, threads=1)
        rust.append((time.process_time() - cpu) / args.steps)
        rust_wall.append(result.summary["timing"]["wall_s"] / args.steps)
        cpu_s, wall_s, x = python_loop(config, args.steps)
        py.append(cpu_s / args.steps)
        py_wall.append(wall_s / args.steps)
        last = (result, x)
    result, x = last
    np.testing.assert_array_equal(x, [result.series["x1_mean"][-1], result.series["x2_mean"][-1]])
    med, us = statistics.median, 1e6
    print(f"steps per round: {args.steps}, rounds: {args.rounds} (same trajectory in both: checked)")
    for label, r, p in (("CPU time ", rust, py), ("wall time", rust_wall, py_wall)):
        diffs = [b - a for a, b in zip(r, p)]
        print(f"{label}: Rust {med(r) * us:.3f} µs/step, Python {med(p) * us:.3f} µs/step, "
              f"overhead {med(diffs) * us:.3f} µs/step (median of {len(diffs)} pairs; "
              f"range {min(diffs) * us:.3f} … {max(diffs) * us:.3f})")


if __name__ == "__main__":
    main()
