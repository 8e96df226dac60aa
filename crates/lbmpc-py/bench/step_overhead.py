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
``input`` + ``observe`` alone.

    python crates/lbmpc-py/bench/step_overhead.py [--steps 20000] [--rounds 7]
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
    start = time.perf_counter()
    for _ in range(steps):
        x = step(input_(x))
        observe(x)
    return time.perf_counter() - start, x


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    config = lbmpc.paper_config()
    config["run"].update(steps=args.steps, episodes=1)

    rust, py, last = [], [], None
    for _ in range(args.rounds):
        result = lbmpc.run(config, threads=1)
        rust.append(result.summary["timing"]["wall_s"] / args.steps)
        wall, x = python_loop(config, args.steps)
        py.append(wall / args.steps)
        last = (result, x)
    result, x = last
    np.testing.assert_array_equal(x, [result.series["x1_mean"][-1], result.series["x2_mean"][-1]])
    diffs = [p - r for p, r in zip(py, rust)]
    us = 1e6
    print(f"steps per round: {args.steps}, rounds: {args.rounds} (same trajectory in both: checked)")
    print(f"Rust   per step: median {statistics.median(rust) * us:.3f} µs (min {min(rust) * us:.3f})")
    print(f"Python per step: median {statistics.median(py) * us:.3f} µs (min {min(py) * us:.3f})")
    print(f"overhead per step (input + plant.step + observe): median {statistics.median(diffs) * us:.3f} µs, "
          f"min {min(diffs) * us:.3f} µs")


if __name__ == "__main__":
    main()
