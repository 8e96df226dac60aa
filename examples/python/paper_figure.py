"""Reproduce the paper's figure "States and estimation errors ensemble"
from Python: 20 episodes × 8000 steps of Algorithm 1 on the paper's system,
the ensemble mean and 5–95 % band of |x_t|, the estimation error
‖θ̂_t − θ*‖₂ and the fraction of episodes in MPC mode.

    pip install "./crates/lbmpc-py[plot]"
    python examples/python/paper_figure.py [configs/paper.toml] [--out paper_figure.png]

Without a config argument it uses the paper's experiment built into the
package (``lbmpc.paper_config()``, the same as configs/paper.toml).
"""

from __future__ import annotations

import argparse
import time

import lbmpc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("config", nargs="?", help="a TOML config (default: the paper's experiment)")
    parser.add_argument("--out", default="paper_figure.png", help="the figure file (png, pdf or svg)")
    parser.add_argument("--episodes", type=int)
    parser.add_argument("--steps", type=int)
    parser.add_argument("--seed", type=int)
    args = parser.parse_args()

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        raise SystemExit("this example needs matplotlib: pip install 'lbmpc[plot]'") from e

    config = args.config or lbmpc.paper_config()
    start = time.perf_counter()
    result = lbmpc.run(config, episodes=args.episodes, steps=args.steps, seed=args.seed, progress=True)
    wall = time.perf_counter() - start
    s, means = result.series, result.ensemble
    print(
        f"{len(result.episodes)} episodes × {int(s['t'][-1])} steps in {wall:.3f} s; "
        f"mean |x_T| = {means['final_state_norm']:.3f}, "
        f"mean ‖θ̂_T − θ*‖₂ = {means['final_estimation_error']:.3e}, MPC fraction = {means['mpc_fraction']:.3f}"
    )

    t = s["t"]
    fig, (ax_x, ax_e, ax_m) = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    ax_x.fill_between(t, s["x_norm_q05"], s["x_norm_q95"], alpha=0.3, label="5–95 %")
    ax_x.plot(t, s["x_norm_mean"], label="mean |x_t|")
    for i in range(1, result.summary["experiment"]["n"] + 1):
        ax_x.plot(t, s[f"x{i}_mean"], lw=0.8, label=f"mean x_{i}")
    ax_x.set_ylabel("state")
    ax_x.legend(loc="upper right")
    ax_e.fill_between(t, s["est_err_q05"], s["est_err_q95"], alpha=0.3, label="5–95 %")
    ax_e.plot(t, s["est_err_mean"], label="mean ‖θ̂_t − θ*‖₂")
    ax_e.set_yscale("log")
    ax_e.set_ylabel("estimation error")
    ax_e.legend(loc="upper right")
    ax_m.plot(t, s["mpc_fraction"])
    ax_m.set_ylabel("fraction in MPC mode")
    ax_m.set_xlabel("t")
    fig.suptitle("States and estimation errors ensemble")
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"figure in {args.out}")


if __name__ == "__main__":
    main()
