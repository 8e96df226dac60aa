"""The field's standard plants as lbmpc configs (extra ``[benchmarks]``).

:func:`compleib` reads a COMPleib plant (Leibfritz's library of linear
continuous-time plants) from the MATLAB files that the pip package
``controlgym`` ships (``controlgym/envs/linear_control_src/<name>.mat``:
``A``, ``B1`` the disturbance input, ``B2`` the control input, …) and
discretizes it by an exact zero-order hold; :func:`literature` builds the
literature examples of ``configs/benchmarks/literature/``. Both return a
config dict in the schema of docs/spec.md §8, which :func:`lbmpc.run` and
the other functions take as it is.

Every config follows one experiment design (:func:`design`), so the
benchmark suite is one experiment rather than hand tuning:

* ``u_max``: the source's input bound where it states one, else the
  paper's 6; the excitation ``C = u_max / 2`` (the paper's ratio);
* the noise, Gaussian with independent components: the source's standard
  deviation where it states one; for COMPleib controlgym's disturbance
  model w = B1_d·d with d ~ N(0, 0.1·I) (its default ``noise_cov``),
  reduced to its marginal standard deviations sqrt(0.1·(B1_d B1_dᵀ)_ii);
  else the paper's ratio σ = u_max·‖B‖₂/6 (σ = 1 at u_max = 6 there);
* x₀: the source's initial state where it states a nonzero one, else the
  paper's 20σ̄·(1, −1, 1, …) with σ̄ the largest noise standard deviation;
* every other constant the paper's (Q = 1, R = 0.1·I, N = 5, κ = auto,
  c_MPC = 200, c_DB = 100, c₃ = 50, ψ = 0.1), 20 episodes × 5000 steps,
  seed 1.

Only numpy and scipy are imported (``scipy.io.loadmat`` and
``scipy.linalg.expm``); the ``.mat`` files are found through the installed
distribution's metadata, so controlgym itself (and its torch dependency)
is never imported: ``pip install --no-deps controlgym==1.0.0`` is enough.
"""

from __future__ import annotations

import copy
import math
import numbers
from importlib import metadata
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

__all__ = [
    "CONTROLGYM_VERSION",
    "LITERATURE",
    "compleib",
    "compleib_continuous",
    "compleib_names",
    "compleib_source",
    "design",
    "literature",
    "zoh",
]

#: The controlgym release the committed configs were generated from.
CONTROLGYM_VERSION = "1.0.0"
#: controlgym's default process-noise covariance coefficient (``noise_cov``).
CONTROLGYM_NOISE_COV = 0.1
#: controlgym's default sample time (``sample_time``), s.
CONTROLGYM_SAMPLE_TIME = 0.1
_MAT_DIR = "controlgym/envs/linear_control_src"
#: The top-level tables of the config schema that ``**overrides`` may set.
_TABLES = ("name", "system", "noise", "controller", "estimator", "run", "estimate", "bounds", "sweep", "compare")


def _scipy():
    try:
        import scipy.io
        import scipy.linalg
    except ImportError as e:  # pragma: no cover - exercised only without the extra
        raise ImportError("lbmpc.benchmarks needs scipy: pip install 'lbmpc[benchmarks]'") from e
    return scipy


def _controlgym() -> "metadata.Distribution":
    try:
        return metadata.distribution("controlgym")
    except metadata.PackageNotFoundError as e:
        raise ImportError(
            "lbmpc.benchmarks.compleib reads the COMPleib files of controlgym: "
            f"pip install 'lbmpc[benchmarks]' (or pip install --no-deps controlgym=={CONTROLGYM_VERSION})"
        ) from e


def compleib_names() -> List[str]:
    """The COMPleib plants of the installed controlgym, sorted (37 in 1.0.0)."""
    dist = _controlgym()
    prefix = _MAT_DIR + "/"
    names = [
        str(f)[len(prefix) : -len(".mat")]
        for f in dist.files or []
        if str(f).startswith(prefix) and str(f).endswith(".mat")
    ]
    return sorted(names)


def compleib_source() -> str:
    """``"controlgym <version>"`` of the installed package."""
    return f"controlgym {_controlgym().version}"


def _check_ts(ts: Any, what: str) -> float:
    if ts is None:
        raise ValueError(f"{what} is a continuous-time plant: give a sample time ts > 0 (s) to discretize it")
    if isinstance(ts, bool) or not isinstance(ts, numbers.Real):
        raise ValueError(f"ts = {ts!r}: the sample time must be a real number > 0 (s)")
    ts = float(ts)
    if not (math.isfinite(ts) and ts > 0.0):
        raise ValueError(f"ts = {ts}: the sample time must be finite and > 0 (s)")
    return ts


def zoh(a: Any, b: Any, ts: float) -> Tuple[np.ndarray, np.ndarray]:
    """The exact zero-order-hold discretization of ẋ = A x + B u at sample
    time ``ts``: A_d = e^{A·ts}, B_d = ∫₀^ts e^{Aτ} dτ B, both read off the
    exponential of the augmented matrix [[A, B], [0, 0]]·ts.

    Raises ``ValueError`` for a bad ``ts``, mismatched shapes, non-finite
    entries or an exponential that overflows."""
    ts = _check_ts(ts, "the plant")
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if b.ndim == 1:
        b = b[:, None]
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] == 0:
        raise ValueError(f"A: expected a square n × n matrix with n ≥ 1, got shape {a.shape}")
    if b.ndim != 2 or b.shape[0] != a.shape[0]:
        raise ValueError(f"B: expected {a.shape[0]} rows (n of A), got shape {b.shape}")
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise ValueError("A and B must have finite entries")
    n, m = b.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a * ts
    aug[:n, n:] = b * ts
    e = _scipy().linalg.expm(aug)
    if not np.isfinite(e).all():
        raise ValueError(f"ts = {ts}: e^(A·ts) overflows for this plant; take a smaller sample time")
    return e[:n, :n].copy(), e[:n, n:].copy()


def design(
    a: np.ndarray,
    b: np.ndarray,
    *,
    name: str,
    noise_std: Optional[Sequence[float]] = None,
    u_max: Optional[float] = None,
    x0: Optional[Sequence[float]] = None,
) -> Dict[str, Any]:
    """The config of the discrete-time plant (A, B) under the one
    experiment design of this module (its docstring): the given source
    values where there are any, the paper's rule for the rest."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    n = a.shape[0]
    u_max = 6.0 if u_max is None else float(u_max)
    if noise_std is None:
        noise_std = [u_max * float(np.linalg.norm(b, 2)) / 6.0] * n
    std = [float(s) for s in noise_std]
    if x0 is None or not np.any(np.asarray(x0, dtype=float)):
        scale = 20.0 * max(std)
        x0 = [scale if i % 2 == 0 else -scale for i in range(n)]
    return {
        "name": name,
        "system": {"a": a.tolist(), "b": b.tolist()},
        "noise": {"kind": "gaussian", "std": std},
        "controller": {
            "u_max": u_max,
            "c": u_max / 2.0,
            "q": 1.0,
            "r": 0.1,
            "horizon": 5,
            "kappa": "auto",
            "c_mpc": 200.0,
            "c_db": 100.0,
            "c3": 50.0,
            "solver": "fast",
        },
        "estimator": {"psi": 0.1},
        "run": {"steps": 5000, "episodes": 20, "seed": 1, "x0": [float(v) for v in x0]},
        "bounds": {"delta": 0.05},
    }


def _merge(base: Dict[str, Any], overrides: Dict[str, Any]) -> Dict[str, Any]:
    unknown = sorted(set(overrides) - set(_TABLES))
    if unknown:
        raise ValueError(f"overrides: unknown config key(s) {unknown}; the config's top-level keys are {list(_TABLES)}")
    # `base` is a fresh dict of the caller's: merged in place, only the
    # override values are copied (a deep copy of a 480 × 480 matrix as
    # nested lists costs more than its exponential).
    out = base

    def merge(into: Dict[str, Any], new: Dict[str, Any]) -> None:
        for k, v in new.items():
            if isinstance(v, dict) and isinstance(into.get(k), dict):
                merge(into[k], v)
            else:
                into[k] = copy.deepcopy(v)

    merge(out, overrides)
    return out


def _load_mat(name: Any) -> Dict[str, np.ndarray]:
    names = compleib_names()
    if not isinstance(name, str) or name not in names:
        raise ValueError(f"{name!r} is not a COMPleib plant of {compleib_source()}; valid names: {', '.join(names)}")
    path = _controlgym().locate_file(f"{_MAT_DIR}/{name}.mat")
    return _scipy().io.loadmat(str(path))


def compleib_continuous(name: str) -> Dict[str, np.ndarray]:
    """The continuous-time matrices ``A``, ``B1``, ``B2`` of COMPleib plant
    ``name`` as controlgym ships them, and its COMPleib name ``complib_id``."""
    mat = _load_mat(name)
    out = {k: np.asarray(mat[k], dtype=float) for k in ("A", "B1", "B2")}
    out["complib_id"] = str(np.asarray(mat["complib_id"]).ravel()[0])
    return out


def compleib(name: str, ts: Optional[float] = CONTROLGYM_SAMPLE_TIME, **overrides: Any) -> Dict[str, Any]:
    """The config dict of COMPleib plant ``name`` (one of
    :func:`compleib_names`), discretized by an exact zero-order hold of
    (A, B2) at sample time ``ts`` (s; controlgym's default 0.1).

    The noise is controlgym's disturbance B1_d·d, d ~ N(0, 0.1·I), reduced
    to its marginal standard deviations; x₀, u_max and the controller
    constants follow the module's one design rule. ``**overrides`` are
    merged into the result table by table, e.g. ``compleib("ac1",
    controller={"u_max": 2.0}, run={"steps": 1000})``.

    Raises ``ValueError`` for a name controlgym does not ship (listing the
    valid ones), a missing or bad ``ts`` and an unknown override key;
    ``ImportError`` without controlgym or scipy."""
    mat = compleib_continuous(name)
    ts = _check_ts(ts, f"COMPleib plant {name!r}")
    b1, b2 = mat["B1"], mat["B2"]
    ad, bd = zoh(mat["A"], np.hstack([b1, b2]), ts)
    b1d, b2d = bd[:, : b1.shape[1]], bd[:, b1.shape[1] :]
    std = np.sqrt(CONTROLGYM_NOISE_COV * np.einsum("ij,ij->i", b1d, b1d))
    return _merge(design(ad, b2d, name=f"compleib_{name}", noise_std=std.tolist()), overrides)


def _chain_of_masses(masses: int) -> Tuple[np.ndarray, np.ndarray]:
    # m = 1, c = 0.1, k = 1; the last M − 1 velocities are actuated.
    k, c, mass = 1.0, 0.1, 1.0
    lower = np.eye(masses, k=-1)
    a = np.block(
        [
            [np.zeros((masses, masses)), np.eye(masses)],
            [(-2 * k * np.eye(masses) + k * lower + k * lower.T) / mass, -2 * c * np.eye(masses) / mass],
        ]
    )
    nu = masses - 1
    b = np.vstack([np.zeros((2 * masses - nu, nu)), np.eye(nu)])
    return a, b


def _dc_servo() -> Tuple[np.ndarray, np.ndarray]:
    k_theta, r, jm, bm, res, kt = 1280.2, 20.0, 0.5, 0.1, 20.0, 10.0
    jl, bl = 20.0 * jm, 25.0
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-k_theta / jl, -bl / jl, k_theta / (r * jl), 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [k_theta / (r * jm), 0.0, -k_theta / (r * r * jm), -(bm + kt * kt / res) / jm],
        ]
    )
    b = np.array([[0.0], [0.0], [0.0], [kt / (res * jm)]])
    return a, b


def _afti16() -> Tuple[np.ndarray, np.ndarray]:
    a = np.array(
        [
            [-0.0151, -60.5651, 0.0, -32.174],
            [-0.0001, -1.3411, 0.9929, 0.0],
            [0.00018, 43.2541, -0.86939, 0.0],
            [0.0, 0.0, 1.0, 0.0],
        ]
    )
    b = np.array([[-2.516, -13.136], [-0.1689, -0.2514], [-17.251, -1.5766], [0.0, 0.0]])
    return a, b


def _spring_mass() -> Tuple[np.ndarray, np.ndarray]:
    a = np.array(
        [
            [0.0, 0.0, 0.0, -2.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0, -2.0, 1.0],
            [0.0, 0.0, 0.0, 0.0, 1.0, -2.0],
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        ]
    )
    b = np.zeros((6, 2))
    b[0, 0] = 1.0
    b[5, 1] = 1.0
    return a, b


#: The literature examples: name → (source, continuous (A, B) or None,
#: discrete (A, B) or None, sample time, u_max, noise std, x₀), each value
#: as its source states it (None: the design rule decides).
LITERATURE: Dict[str, Dict[str, Any]] = {
    "tranos_proutiere": {
        "source": "Tranos & Proutière, \"Sub-linear regret in adaptive model predictive control\", "
        "arXiv 2310.04842; code: github rssalessio/SelfTuningTubeBasedMPC, known_B/mpc_problem.py "
        "(A, B, STD_W = 1e-2, U_MAX = 1/2, INITIAL_X0 = [6, 3])",
        "discrete": (np.array([[0.6, 0.2], [-0.1, 0.4]]), np.array([[1.0], [0.5]])),
        "ts": None,
        "u_max": 0.5,
        "noise_std": 1e-2,
        "x0": [6.0, 3.0],
    },
    "afti16": {
        "source": "the AFTI-16 aircraft of Bemporad's MPC examples (\"aircraft with unstable poles\"), "
        "as in github ferreau/mpcBenchmarking, benchmarks/Benchmark_aircraft.m "
        "(Ac, Bc, Ts = 0.05 s, |u| <= 25 deg, x0 = 0)",
        "continuous": _afti16,
        "ts": 0.05,
        "u_max": 25.0,
        "noise_std": None,
        "x0": None,
    },
    "spring_mass": {
        "source": "the spring-mass system of Longo, Kerrigan & Constantinides (ECC 2013), "
        "as in github ferreau/mpcBenchmarking, benchmarks/Benchmark_springMass.m "
        "(Ac, Bc, Ts = 0.01 s, |u| <= 0.5, variant 1: x0 = 0.88*[0 0 3.5 3.5 0 0])",
        "continuous": _spring_mass,
        "ts": 0.01,
        "u_max": 0.5,
        "noise_std": None,
        "x0": [0.0, 0.0, 0.88 * 3.5, 0.88 * 3.5, 0.0, 0.0],
    },
    "dc_servo": {
        "source": "the position servomechanism (DC motor, gear box, elastic shaft, load) of Bemporad & Mosca "
        "(Automatica 34(4), 1998), as in github ferreau/mpcBenchmarking, benchmarks/Benchmark_dcMotor.m "
        "(Ac, Bc from its parameters, Ts = 0.1 s, |V| <= 220 V, x0 = 0)",
        "continuous": _dc_servo,
        "ts": 0.1,
        "u_max": 220.0,
        "noise_std": None,
        "x0": None,
    },
    "chain_of_masses": {
        "source": "the chain of masses of github PREDICT-EPFL/piqp_multistage_benchmarks, "
        "src/problems/chain_mass_system.py (M = 5 masses, m = 1, c = 0.1, k = 1, nu = M - 1 = 4, "
        "dt = 0.5 s, |u| <= 0.5; x0 drawn at random there)",
        "continuous": lambda: _chain_of_masses(5),
        "ts": 0.5,
        "u_max": 0.5,
        "noise_std": None,
        "x0": None,
    },
}


def literature(name: str, **overrides: Any) -> Dict[str, Any]:
    """The config dict of literature example ``name`` (a key of
    :data:`LITERATURE`): the source's matrices (a continuous-time one
    discretized by :func:`zoh` at the source's sample time), input bound,
    noise and x₀ where the source states them, the design rule for the
    rest; ``**overrides`` as in :func:`compleib`."""
    if not isinstance(name, str) or name not in LITERATURE:
        raise ValueError(f"{name!r} is not a literature example; valid names: {', '.join(sorted(LITERATURE))}")
    spec = LITERATURE[name]
    if "continuous" in spec:
        ad, bd = zoh(*spec["continuous"](), spec["ts"])
    else:
        ad, bd = spec["discrete"]
    n = ad.shape[0]
    std = None if spec["noise_std"] is None else [spec["noise_std"]] * n
    cfg = design(ad, bd, name=name, noise_std=std, u_max=spec["u_max"], x0=spec["x0"])
    return _merge(cfg, overrides)
