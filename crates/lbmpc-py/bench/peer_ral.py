"""Thompson sampling and nominal certainty equivalence against the authors'
code: Dean et al.'s robust-adaptive-lqr (github modestyachts/robust-adaptive-lqr,
its ``python/`` folder, not part of this repository) next to ``lbmpc compare``'s
``ts_lqr`` and ``ce_lqr_decaying`` on its graph-Laplacian example. Not part of CI.

The peer is run exactly as its regret notebook runs it (``regret_comparison.ipynb``):
A = the 3-node unstable Laplacian of ``examples.unstable_laplacian_dynamics``,
B = I, Q = 10·I, R = I, σ_w = 1; 100 priming steps with the LQR gain of
(Q = 1e-3·I, R = I) and N(0, 1) excitation, then 200 steps of the method;
regret = Σ (c_t − J*) over those 200 steps with J* = σ_w² tr(P*);
``TSStrategy(reg=1e-5, tau=500, actual_error_multiplier=1)``,
``NominalStrategy(sigma_explore=0.1, reg=1e-5, epoch_multiplier=10)``;
50 trials.

lbmpc's controllers have no priming phase with a known stabilizing gain:
they start from θ̂₀ = [I 0] and identify by their own excitation. They run
300 steps from x₀ = 0 with the same system, weights and noise, a large
input bound (u_max = 10⁴; it binds only in the first 100 steps of some
episodes, whose first gains come from a poor estimate), excitation U[−C, C] with C = 0.1·√3
(the variance of the peer's N(0, 0.1²)), DARE / Thompson updates every 10
steps, and their regret is counted like the peer's, over the last 200
steps: Σ_{t=100}^{299} c_t − 200·J* (from the per-episode total costs of
two runs of 100 and 300 steps on the same streams). The estimation error
is the peer's ‖Â − A‖₂ and ‖B̂ − B‖₂ at the end, against lbmpc's
‖θ̂_T − θ*‖₂ (which lies between their maximum and the root of their
squares).

    python crates/lbmpc-py/bench/peer_ral.py --ral PATH/robust-adaptive-lqr \\
        --lbmpc target/debug/lbmpc [--trials 50]

Needs numpy and scipy < 1.11 (the peer calls ``solve(..., sym_pos=True)``).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys
import tempfile

import numpy as np

CONFIG = """
name = "peer_ral"
[system]
a = {a}
b = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
[noise]
kind = "gaussian"
std = 1.0
[controller]
u_max = 10000.0
c = {c}
q = 1.0
r = 1.0
horizon = 5
kappa = 1
[estimator]
psi = 1e-5
[run]
steps = {steps}
episodes = {trials}
seed = {seed}
x0 = [0.0, 0.0, 0.0]
[compare]
controllers = ["ce_lqr_decaying", "ts_lqr", "oracle_lqr"]
lqr_q = 10.0
lqr_every = 10
decay_t0 = 10
ts_every = 10
ts_beta = 1.0
"""


def band(v):
    v = np.asarray(v, dtype=float)
    return np.percentile(v, 50), np.percentile(v, 10), np.percentile(v, 90)


def run_peer(ral: pathlib.Path, trials: int, seed: int):
    sys.path.insert(0, str(ral / "python"))
    import examples  # noqa: E402  (the peer's modules)
    import utils
    from nominal import NominalStrategy
    from ts import TSStrategy

    a, b = examples.unstable_laplacian_dynamics()
    n, p = b.shape
    _, k_init = utils.dlqr(a, b, 1e-3 * np.eye(n), np.eye(p))
    q, r = 10.0 * np.eye(n), np.eye(p)
    ctors = {
        "nominal": lambda: NominalStrategy(Q=q, R=r, A_star=a, B_star=b, sigma_w=1, sigma_explore=0.1,
                                           reg=1e-5, epoch_multiplier=10, rls_lam=None),
        "ts": lambda: TSStrategy(Q=q, R=r, A_star=a, B_star=b, sigma_w=1, reg=1e-5, tau=500,
                                 actual_error_multiplier=1, rls_lam=None),
    }
    out = {}
    seeds = np.random.RandomState(seed).randint(0xFFFFFFF, size=trials)
    for name, ctor in ctors.items():
        regrets, errors, bad = [], [], 0
        for s in seeds:
            rng = np.random.RandomState(s)
            env = ctor()
            try:
                env.reset(rng)
                env.prime(100, k_init, 1.0, rng)
                regret = [env.step(rng) for _ in range(200)]
                env.complete_epoch(rng)
                err, _ = env.get_statistics(iteration_based=False)
            except Exception:  # the peer raises on a failed rejection sample
                bad += 1
                continue
            regrets.append(regret[-1])
            errors.append(err[-1])
        out[name] = (np.array(regrets), np.array(errors), bad)
    return a, out


def run_ours(lbmpc: str, a, trials: int, seed: int):
    totals, errors, j_star = {}, {}, None
    with tempfile.TemporaryDirectory() as tmp:
        for steps in (100, 300):
            cfg = pathlib.Path(tmp) / f"peer_{steps}.toml"
            cfg.write_text(CONFIG.format(a=json.dumps(a.tolist()), c=0.1 * np.sqrt(3.0), steps=steps,
                                         trials=trials, seed=seed))
            outdir = pathlib.Path(tmp) / f"out_{steps}"
            subprocess.run([lbmpc, "compare", str(cfg), "--quiet", "--out", str(outdir)], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            doc = json.loads((outdir / "compare.json").read_text())
            for c in doc["controllers"]:
                totals.setdefault(c["name"], {})[steps] = np.array([e["total_cost"] for e in c["episodes"]])
                errors[c["name"]] = np.array([e["final_estimation_error"] or np.nan for e in c["episodes"]])
    # J* from the peer's own Riccati solution (the Q and R above, σ_w = 1).
    import utils
    p_star, _ = utils.dlqr(a, np.eye(3), 10.0 * np.eye(3), np.eye(3))
    j_star = float(np.trace(p_star))
    regrets = {k: v[300] - v[100] - 200.0 * j_star for k, v in totals.items()}
    return j_star, regrets, errors


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ral", type=pathlib.Path, required=True, help="a checkout of robust-adaptive-lqr")
    ap.add_argument("--lbmpc", default="target/debug/lbmpc", help="the lbmpc binary")
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    a, peer = run_peer(args.ral, args.trials, args.seed)
    j_star, regrets, errors = run_ours(args.lbmpc, a, args.trials, args.seed)
    print(f"J* = tr(P*) = {j_star:.4f} per step (σ_w = 1)")
    print("| controller | trials (failed) | regret, 200 steps: median [10 %, 90 %] | final error: median [10 %, 90 %] |")
    print("|---|---|---|---|")
    for name, (reg, err, bad) in peer.items():
        m, lo, hi = band(reg)
        ea, eb = err[:, 0], err[:, 1]
        root = np.sqrt(ea**2 + eb**2)
        em, elo, ehi = band(root)
        print(f"| peer {name} | {len(reg)} ({bad}) | {m:.1f} [{lo:.1f}, {hi:.1f}] | "
              f"√(ε_A² + ε_B²) {em:.3f} [{elo:.3f}, {ehi:.3f}] |")
    for name in ("ce_lqr_decaying", "ts_lqr", "oracle_lqr"):
        m, lo, hi = band(regrets[name])
        e = errors[name]
        err_text = "—" if np.all(np.isnan(e)) else "‖θ̂ − θ*‖₂ {:.3f} [{:.3f}, {:.3f}]".format(*band(e))
        print(f"| lbmpc {name} | {len(regrets[name])} (0) | {m:.1f} [{lo:.1f}, {hi:.1f}] | {err_text} |")


if __name__ == "__main__":
    main()
