"""Algorithm 1 inside your own simulation loop: the plant is plain numpy,
the controller is ``lbmpc.Controller`` — ``u = ctrl.input(x)``, apply u,
``ctrl.observe(x_next)``.

    pip install ./crates/lbmpc-py
    python examples/python/closed_loop.py

The plant here is a lightly damped oscillator that the controller does not
know; it starts from Â_0 = I, B̂_0 = 0 and learns (Â, B̂) by RLS while
keeping ‖u_t‖∞ ≤ u_max in every step.
"""

from __future__ import annotations

import numpy as np

import lbmpc


def main() -> None:
    rng = np.random.default_rng(0)
    # The true plant: the user's own model, never shown to the controller.
    omega, damping = 0.3, 0.98
    a = damping * np.array([[np.cos(omega), np.sin(omega)], [-np.sin(omega), np.cos(omega)]])
    b = np.array([[0.5], [1.0]])
    noise_std = 0.5

    # The controller of the paper's experiment for one input; κ = 2 because
    # one input needs two steps to reach any state of this 2-state plant.
    ctrl = lbmpc.Controller(
        a0=np.eye(2), b0=np.zeros((2, 1)), kappa=2, u_max=6.0, c=3.0, q=1.0, r=0.1,
        horizon=5, c_mpc=200.0, c_db=100.0, c3=50.0, psi=0.1, seed=1,
    )

    x = np.array([15.0, -10.0])
    steps = 3000
    norms, modes, worst_u = [], [], 0.0
    for t in range(steps):
        u = ctrl.input(x)                                 # u_t from x_t
        worst_u = max(worst_u, float(np.abs(u).max()))
        x = a @ x + b @ u + noise_std * rng.standard_normal(2)   # the user's plant
        ctrl.observe(x)                                   # RLS update with x_{t+1}
        norms.append(np.linalg.norm(x))
        modes.append(ctrl.mode)

    err = np.linalg.norm(ctrl.theta - np.hstack([a, b]), 2)
    print(f"after {steps} steps: |x_T| = {norms[-1]:.3f}, mean |x| over the second half = "
          f"{np.mean(norms[steps // 2:]):.3f}")
    print(f"‖θ̂ − θ*‖₂ = {err:.3e}; max ‖u_t‖∞ = {worst_u:.3f} ≤ u_max = 6")
    print(f"MPC fraction = {modes.count('mpc') / steps:.3f}; counters: {ctrl.stats}")
    print(f"last decision: {ctrl.last_decision}")


if __name__ == "__main__":
    main()
