"""The paper's MPC step from Python: ``lbmpc.Mpc.solve`` against CasADi +
IPOPT on the same problem, side by side in one run. Not part of CI.

The problem (docs/spec.md §4, eq. MPCProblem) at the true model of the
paper's system, κ = 1, N = 5, Q = 1, R = 0.1·I, ‖û_i‖∞ ≤ u_max − C = 3:

    min Σ_{i<N} Q σ(x̂_i) + û_iᵀ R û_i + Q σ(x̂_N),  σ(x) = (e^{|x|₂} − 1)²

CasADi is built once as an ``nlpsol`` with the initial state as a parameter
(as do-mpc's ``make_step`` does) and called per state, warm-started from its
previous solution like lbmpc's fast solver; both get the same states (a
closed-loop-like sequence of states around the origin and the paper's
x = [0.5, −0.3]), and the values must agree.

If CasADi is missing it is installed on demand into a temporary directory
(``pip install --target``), which is deleted afterwards.

    python crates/lbmpc-py/bench/peer_casadi.py [--states 200] [--rounds 3]
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import lbmpc

C = np.sqrt(0.5)
A = np.array([[C, C], [-C, C]])
B = np.array([[1.0, 0.2], [-0.3, 1.0]])
N, Q, R, BOUND = 5, 1.0, 0.1, 3.0


def import_casadi(tmp: str):
    try:
        return importlib.import_module("casadi")
    except ImportError:
        print(f"installing casadi into {tmp} (temporary)", file=sys.stderr)
        subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--target", tmp, "casadi"], check=True)
        sys.path.insert(0, tmp)
        return importlib.import_module("casadi")


def casadi_solver(ca):
    u = ca.SX.sym("u", 2 * N)
    x0 = ca.SX.sym("x0", 2)
    sigma = lambda x: (ca.exp(ca.sqrt(ca.sumsqr(x))) - 1) ** 2  # noqa: E731
    x, cost = x0, 0
    for i in range(N):
        ui = u[2 * i: 2 * i + 2]
        cost += Q * sigma(x) + R * ca.sumsqr(ui)
        x = ca.mtimes(ca.DM(A), x) + ca.mtimes(ca.DM(B), ui)
    cost += Q * sigma(x)
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-10}
    return ca.nlpsol("mpc", "ipopt", {"x": u, "p": x0, "f": cost}, opts)


def states(count: int) -> np.ndarray:
    rng = np.random.default_rng(1)
    xs = [np.array([0.5, -0.3])]
    while len(xs) < count:
        xs.append(rng.normal(scale=1.0, size=2))
    return np.array(xs)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--states", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    xs = states(args.states)
    with tempfile.TemporaryDirectory() as tmp:
        ca = import_casadi(tmp)
        nlp = casadi_solver(ca)
        mpc = lbmpc.Mpc(A, B, kappa=1, q=Q, r=R, horizon=N, bound=BOUND)
        lb, ub = -BOUND * np.ones(2 * N), BOUND * np.ones(2 * N)
        ours, theirs, ours_cpu, theirs_cpu, worst = [], [], [], [], 0.0
        for _ in range(args.rounds):
            guess = np.zeros(2 * N)
            start, cpu = time.perf_counter(), time.process_time()
            values_ca = []
            for x in xs:
                sol = nlp(x0=guess, p=x, lbx=lb, ubx=ub)
                guess = np.array(sol["x"]).ravel()
                values_ca.append(float(sol["f"]))
            theirs.append((time.perf_counter() - start) / len(xs))
            theirs_cpu.append((time.process_time() - cpu) / len(xs))
            start, cpu = time.perf_counter(), time.process_time()
            values = [mpc.solve(x).value for x in xs]
            ours.append((time.perf_counter() - start) / len(xs))
            ours_cpu.append((time.process_time() - cpu) / len(xs))
            worst = max(worst, max(abs(a - b) / max(abs(b), 1e-300) for a, b in zip(values, values_ca)))
        print(f"casadi {ca.__version__} + IPOPT, lbmpc {lbmpc.__version__}; {len(xs)} states × {args.rounds} rounds")
        print(f"Y_MPC at x = [0.5, -0.3]: lbmpc {values[0]:.13f}, IPOPT {values_ca[0]:.13f}")
        print(f"largest relative value difference over all states: {worst:.2e}")
        med = statistics.median
        for label, a, b in (("wall", ours, theirs), ("CPU ", ours_cpu, theirs_cpu)):
            print(f"{label}: lbmpc.Mpc.solve from Python {med(a) * 1e6:.2f} µs per solve, "
                  f"CasADi nlpsol (IPOPT) {med(b) * 1e6:.2f} µs per solve, ratio {med(b) / med(a):.0f}×")


if __name__ == "__main__":
    main()
