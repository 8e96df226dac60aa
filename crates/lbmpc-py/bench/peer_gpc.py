"""GPC against an independent NumPy transcription of its update. Not part of CI.

deluca 0.0.18 (pip) has no agents, so the reference is written here from
Agarwal, Bullins, Hazan, Kakade and Singh, "Online control with adversarial
disturbances" (ICML 2019), Algorithm 1, with the exploration phase of
Hazan, Kakade and Singh (2020) first — not from lbmpc's Rust code:

    t < T0:  u_t = v_t                     (v_t ~ U[-C, C]^m; least squares learns [Â B̂])
    t ≥ T0:  u_t = clip(-K x_t + Σ_{i=1}^{H} M^[i] ŵ_{t-i}, u_max - C) + v_t
    ŵ_t = x_{t+1} - Â x_t - B̂ u_t          (minus B̂u: deluca's Adaptive agent adds it, a sign error)
    M ← M - η/√k ∇f(M),  f(M) = the cost at t+1 of the state and input that M
                           would have produced over the last H steps from 0

The gradient here is taken numerically (central differences over every entry
of M, exact for the quadratic f up to round-off), not by the adjoint pass of
the Rust code. Both run on a stable system with a known structure,
A = 0.9·(rotation by 45°), B = [[1, 0.2], [-0.3, 1]], Q = R = I, σ_w = 1, K = 0,
H = 3, η = 0.005, T0 = 100, C = 0.5, u_max = 100, T = 2000 steps from
x₀ = 0, 50 episodes; the random streams differ, so the average costs are
compared as distributions (median and 10–90 % band), next to J* = tr(P*)
and the excitation's own cost.

    python crates/lbmpc-py/bench/peer_gpc.py --lbmpc target/debug/lbmpc [--episodes 50]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import tempfile

import numpy as np

ROT = np.sqrt(0.5) * np.array([[1.0, 1.0], [-1.0, 1.0]])
A = 0.9 * ROT
B = np.array([[1.0, 0.2], [-0.3, 1.0]])
H, LR, T0, C, U_MAX, STEPS, PSI = 3, 0.005, 100, 0.5, 100.0, 2000, 0.1

CONFIG = """
name = "peer_gpc"
[system]
a = {a}
b = {b}
[noise]
kind = "gaussian"
std = 1.0
[controller]
u_max = {u_max}
c = {c}
q = 1.0
r = 1.0
horizon = 5
kappa = 1
[estimator]
psi = {psi}
[run]
steps = {steps}
episodes = {episodes}
seed = 1
x0 = [0.0, 0.0]
[compare]
controllers = ["gpc", "oracle_lqr"]
gpc_h = {h}
gpc_lr = {lr}
gpc_explore = {t0}
gpc_gain = "zero"
"""


def counterfactual_cost(ms: np.ndarray, w: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """f for a batch of M's (k, H, m, n); w holds ŵ_{t-2H+1..t} (2H, n), oldest first."""
    k, n = ms.shape[0], a.shape[0]
    y = np.zeros((k, n))
    for j in range(H + 1):
        # Σ_i M^[i] ŵ_{s-i} at counterfactual time s = t-H+1+j: w[H+j-i] for i = 1..H.
        v = sum(ms[:, i - 1] @ w[H + j - i] for i in range(1, H + 1))
        if j == H:
            return np.einsum("ki,ki->k", y, y) + np.einsum("ki,ki->k", v, v)
        y = y @ a.T + v @ b.T + w[H + j]
    raise AssertionError


def gradient(m: np.ndarray, w: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    eps = 1e-4
    size = m.size
    basis = np.eye(size).reshape((size,) + m.shape)
    batch = np.concatenate([m + eps * basis, m - eps * basis])
    f = counterfactual_cost(batch, w, a, b)
    return ((f[:size] - f[size:]) / (2 * eps)).reshape(m.shape)


def episode(rng: np.random.Generator) -> float:
    n, p = B.shape
    szz, sxz = PSI * np.eye(n + p), np.zeros((n, n + p))
    m = np.zeros((H, p, n))
    w_hist = np.zeros((2 * H, n))
    x, total, updates = np.zeros(n), 0.0, 0
    for t in range(STEPS):
        v = C * (2 * rng.random(p) - 1)
        nominal = np.zeros(p) if t < T0 else sum(m[i - 1] @ w_hist[2 * H - i] for i in range(1, H + 1))
        bound = U_MAX - C
        u = np.clip(np.clip(nominal, -bound, bound) + v, -U_MAX, U_MAX)
        total += x @ x + u @ u
        x_next = A @ x + B @ u + rng.standard_normal(n)
        z = np.concatenate([x, u])
        szz += np.outer(z, z)
        sxz += np.outer(x_next, z)
        theta = np.linalg.solve(szz, sxz.T).T
        a_hat, b_hat = theta[:, :n], theta[:, n:]
        w_hist = np.roll(w_hist, -1, axis=0)
        w_hist[-1] = x_next - a_hat @ x - b_hat @ u
        if t >= T0:
            updates += 1
            m = m - LR / np.sqrt(updates) * gradient(m, w_hist, a_hat, b_hat)
        x = x_next
    return total / STEPS


def band(v):
    return np.percentile(v, 50), np.percentile(v, 10), np.percentile(v, 90)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lbmpc", default="target/debug/lbmpc", help="the lbmpc binary")
    ap.add_argument("--episodes", type=int, default=50)
    args = ap.parse_args()
    rng = np.random.default_rng(7)
    ref = np.array([episode(rng) for _ in range(args.episodes)])
    with tempfile.TemporaryDirectory() as tmp:
        cfg = pathlib.Path(tmp) / "peer_gpc.toml"
        cfg.write_text(CONFIG.format(a=json.dumps(A.tolist()), b=json.dumps(B.tolist()), u_max=U_MAX, c=C, psi=PSI,
                                     steps=STEPS, episodes=args.episodes, h=H, lr=LR, t0=T0))
        out = pathlib.Path(tmp) / "out"
        subprocess.run([args.lbmpc, "compare", str(cfg), "--quiet", "--out", str(out)], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        doc = json.loads((out / "compare.json").read_text())
    ours = {c["name"]: np.array([e["total_cost"] for e in c["episodes"]]) / STEPS for c in doc["controllers"]}
    # J* = tr(P*) by iterating the Riccati recursion to convergence.
    p_mat = np.eye(2)
    for _ in range(5000):
        k = np.linalg.solve(np.eye(2) + B.T @ p_mat @ B, B.T @ p_mat @ A)
        p_mat = np.eye(2) + A.T @ p_mat @ (A - B @ k)
    excitation = (C**2 / 3) * (np.trace(B.T @ B) + 2)
    print(f"J* = tr(P*) = {np.trace(p_mat):.4f}; the excitation alone costs about {excitation:.4f} per step")
    print("| controller | average cost per step: median [10 %, 90 %] |")
    print("|---|---|")
    print("| NumPy transcription of GPC | {:.4f} [{:.4f}, {:.4f}] |".format(*band(ref)))
    for name in ("gpc", "oracle_lqr"):
        print(f"| lbmpc {name} | " + "{:.4f} [{:.4f}, {:.4f}] |".format(*band(ours[name])))


if __name__ == "__main__":
    main()
