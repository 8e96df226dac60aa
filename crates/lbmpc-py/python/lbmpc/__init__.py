"""lbmpc — learning-based linear MPC with input constraints and unbounded
stochastic noise, from numpy.

The controller of the paper *Non-asymptotic Bounds of Learning-based Linear
MPC With Input Constraints and Unbounded Stochastic Noise* (Algorithm 1:
regularized least squares, a saturated deadbeat law, an exponential-cost
MPC and a hysteresis switch, with uniform excitation), implemented in Rust
and bound to Python. All numbers come from the Rust crates; this package
only converts.

Building blocks
    :class:`Plant` (with :class:`Noise`), :class:`Rls`, :class:`Deadbeat`,
    :class:`Mpc` (``solve(x)`` → :class:`MpcSolution`).
Algorithm 1 step by step
    :class:`Controller`: ``u = ctrl.input(x)``, then ``ctrl.observe(x_next)``.
Experiments (the ``lbmpc`` CLI's commands, GIL released)
    :func:`run`, :func:`bounds`, :func:`check`, :func:`evaluate`,
    :func:`sweep`; configs are TOML paths or dicts (:func:`paper_config`).
Reproducibility
    :func:`platform` names what, besides the build, decides the last bits of
    a run on this machine (the string shards and sweep results record).
Interop
    a plant may be a python-control ``StateSpace`` (discrete time);
    :mod:`lbmpc.gym` has a Gymnasium environment (extra ``[gym]``).

Example::

    import numpy as np, lbmpc
    plant = lbmpc.Plant.from_config(lbmpc.paper_config())
    ctrl = lbmpc.Controller.from_config(lbmpc.paper_config())
    x = plant.state
    for t in range(1000):
        u = ctrl.input(x)
        x = plant.step(u)
        ctrl.observe(x)
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

import numpy as np

from . import _lbmpc
from ._config import ConfigLike, paper_config
from ._interop import system_matrices
from ._lbmpc import ConfigError, Controller, Deadbeat, Mpc, MpcSolution, Noise, Plant, Rls, platform

__version__: str = _lbmpc.__version__

__all__ = [
    "ConfigError",
    "Controller",
    "Deadbeat",
    "Mpc",
    "MpcSolution",
    "Noise",
    "Plant",
    "Rls",
    "RunResult",
    "SweepResult",
    "Traces",
    "bounds",
    "check",
    "evaluate",
    "load_config",
    "paper_config",
    "platform",
    "run",
    "sweep",
    "system_matrices",
]


def _need(module: str, method: str) -> Any:
    """Imports an optional dependency of ``method``, or says how to get it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise ImportError(f"{method} needs {module}: pip install {module}") from err


@dataclass(frozen=True)
class Traces:
    """Every episode's trace of :func:`run` with ``traces=True``: the numbers
    of the CLI's ``lbmpc run --traces`` files, bit for bit, plus the inputs.

    Attributes:
        x: float64 (E, T + 1, n), the states x_t.
        u: float64 (E, T, m), the inputs u_t (‖u_t‖∞ ≤ u_max).
        x_norm: float64 (E, T + 1), |x_t|.
        est_err: float64 (E, T + 1), ‖θ̂_t − θ*‖₂.
        mpc: bool (E, T), whether u_t came from the MPC law.

    A diverged episode's entries from its divergence on are NaN (``False``
    in ``mpc``), as in ``traces/*.npy``.
    """

    x: np.ndarray
    u: np.ndarray
    x_norm: np.ndarray
    est_err: np.ndarray
    mpc: np.ndarray

    def to_pandas(self) -> Any:
        """One row per episode and step: a ``pandas.DataFrame`` indexed by
        (``episode``, ``t``) with columns ``x1`` … ``xn``, ``u1`` … ``um``,
        ``x_norm``, ``est_err`` and ``mpc`` (at t = T, where no input was
        applied, ``u`` is NaN and ``mpc`` False). Needs pandas."""
        pd = _need("pandas", "Traces.to_pandas")
        episodes, t1, n = self.x.shape
        m = self.u.shape[2]
        u = np.full((episodes, t1, m), np.nan)
        u[:, : t1 - 1] = self.u
        mpc = np.zeros((episodes, t1), dtype=bool)
        mpc[:, : t1 - 1] = self.mpc
        columns: Dict[str, np.ndarray] = {f"x{i + 1}": self.x[:, :, i].ravel() for i in range(n)}
        columns.update({f"u{j + 1}": u[:, :, j].ravel() for j in range(m)})
        columns.update(x_norm=self.x_norm.ravel(), est_err=self.est_err.ravel(), mpc=mpc.ravel())
        index = pd.MultiIndex.from_product([range(episodes), range(t1)], names=["episode", "t"])
        return pd.DataFrame(columns, index=index)


@dataclass(frozen=True)
class RunResult:
    """The result of :func:`run`.

    Attributes:
        summary: ``summary.json`` of ``lbmpc run`` as a dict (per-episode
            numbers, ensemble means, solver and controller counters, timing,
            the effective config).
        series: the columns of ``ensemble.csv`` by name, each a float64 array
            of length T + 1: ``t``, ``x_norm_mean``, ``x_norm_q05``,
            ``x_norm_q50``, ``x_norm_q95``, ``x1_mean``, …, ``est_err_mean``,
            ``est_err_q05``, ``est_err_q50``, ``est_err_q95``,
            ``mpc_fraction``, ``episodes_running``, then the sample
            variances (n − 1 denominator, over the episodes running at t)
            ``x_norm_var``, ``x1_var``, …, ``est_err_var``. Quantile bands
            are NaN at steps off the quantile grid of long runs, variances
            where fewer than two episodes run (empty cells in
            ``ensemble.csv``; docs/performance.md, "Large ensembles").
        table: the same numbers as one (T + 1, k) array, columns in
            ``columns`` order.
        columns: the column names.
        traces: every episode's trace (:class:`Traces`) with
            ``run(..., traces=True)``, else None.
    """

    summary: Dict[str, Any]
    series: Dict[str, np.ndarray]
    table: np.ndarray
    columns: List[str] = field(default_factory=list)
    traces: Optional[Traces] = None

    def to_pandas(self) -> Any:
        """``ensemble.csv`` as a ``pandas.DataFrame`` indexed by ``t`` (the
        columns of :attr:`series`, same order). Needs pandas; the traces
        have their own :meth:`Traces.to_pandas`."""
        pd = _need("pandas", "RunResult.to_pandas")
        frame = pd.DataFrame({name: self.series[name] for name in self.columns if name != "t"})
        frame.index = pd.Index(self.series["t"].astype(np.int64), name="t")
        return frame

    def to_xarray(self) -> Any:
        """An ``xarray.Dataset``: the ensemble columns along ``t`` and, with
        traces, ``x`` (episode, t, state), ``u`` (episode, step, input),
        ``x_norm``, ``est_err`` (episode, t) and ``mpc`` (episode, step),
        where ``step`` is t = 0, …, T − 1. Needs xarray."""
        xr = _need("xarray", "RunResult.to_xarray")
        t = self.series["t"].astype(np.int64)
        data: Dict[str, Any] = {name: ("t", self.series[name]) for name in self.columns if name != "t"}
        if self.traces is not None:
            tr = self.traces
            data.update(
                x=(("episode", "t", "state"), tr.x),
                u=(("episode", "step", "input"), tr.u),
                x_norm=(("episode", "t"), tr.x_norm),
                est_err=(("episode", "t"), tr.est_err),
                mpc=(("episode", "step"), tr.mpc),
            )
        coords: Dict[str, Any] = {"t": t}
        if self.traces is not None:
            coords.update(
                episode=np.arange(self.traces.x.shape[0]),
                step=t[:-1],
                state=[f"x{i + 1}" for i in range(self.traces.x.shape[2])],
                input=[f"u{j + 1}" for j in range(self.traces.u.shape[2])],
            )
        return xr.Dataset(data, coords=coords)

    @property
    def episodes(self) -> List[Dict[str, Any]]:
        """The per-episode numbers (``summary["episodes"]``)."""
        return self.summary["episodes"]

    @property
    def ensemble(self) -> Dict[str, float]:
        """The ensemble means (``summary["ensemble"]``)."""
        return self.summary["ensemble"]


@dataclass(frozen=True)
class SweepResult:
    """The result of :func:`sweep`.

    Attributes:
        dir: the output directory (``DIR/runs/<index>/``, ``sweep.csv``, …).
        complete: whether every combination of the grid is complete in
            ``dir`` (then ``sweep.csv``, ``timing.csv`` and the figures exist).
        table: ``sweep.csv`` as a list of rows (dicts of column → value,
            numbers as float, verdicts as str), or ``[]`` while incomplete.
        report: the CLI's report text.
    """

    dir: str
    complete: bool
    table: List[Dict[str, Any]]
    report: str


def load_config(config: ConfigLike) -> Dict[str, Any]:
    """Validates a config (a TOML path or a dict) and returns the effective
    config as a dict (defaults filled in), as ``summary.json`` echoes it.

    Raises :class:`ConfigError` naming the key path on any bad value.
    """
    text, _name = _lbmpc.validate(config)
    return json.loads(text)


def run(
    config: ConfigLike,
    *,
    episodes: Optional[int] = None,
    steps: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    progress: bool = False,
    traces: bool = False,
) -> RunResult:
    """Runs the closed-loop ensemble of ``config`` in Rust (GIL released).

    The same as ``lbmpc run CONFIG [--episodes N] [--steps T] [--seed S]
    [--threads K]`` without writing files: ``result.summary`` equals that
    command's ``summary.json`` (except ``timing``) and ``result.series`` the
    columns of its ``ensemble.csv``, to the last digit, for any ``threads``.

    Args:
        config: a TOML path or a dict in the config schema.
        episodes, steps, seed: override ``run.episodes``, ``run.steps``,
            ``run.seed`` (episodes, steps ≥ 1).
        threads: worker threads (default: all cores); results do not depend
            on it.
        progress: show the CLI's progress bar on stderr (on a terminal, for
            runs longer than a second).
        traces: also return every episode's trace in ``result.traces``
            (:class:`Traces`: the numbers of ``lbmpc run --traces``, plus
            the inputs), held in memory; a run whose traces would not fit
            in the available memory raises ``ValueError`` naming
            ``traces`` before it starts. The other results do not depend
            on it.
    """
    summary, columns, table, held = _lbmpc.run(
        config, episodes=episodes, steps=steps, seed=seed, threads=threads, progress=progress, traces=traces
    )
    series = {name: table[:, i] for i, name in enumerate(columns)}
    return RunResult(
        summary=json.loads(summary),
        series=series,
        table=table,
        columns=list(columns),
        traces=None if held is None else Traces(**held),
    )


def bounds(config: ConfigLike) -> Dict[str, Any]:
    """The paper's theorem constants for the config's true θ* — the dict of
    ``lbmpc bounds CONFIG --json`` (``sigma_min``, ``p``, ``gamma``,
    ``m2_sq``, ``q2``, ``q3_min``, ``q3_max``, ``horizon_lemma``,
    ``condition_iss``, ``condition_iss_with_ew``, ``corollary``,
    ``assumptions``, …)."""
    return json.loads(_lbmpc.bounds(config))


def check(config: ConfigLike, *, samples: Optional[int] = None, seed: Optional[int] = None) -> Dict[str, Any]:
    """The numerical verification of the paper's lemmas — the dict of
    ``lbmpc check CONFIG --json`` (``{"seed", "items": [{"name", "verdict",
    "worst", "samples", …}]}``). GIL released."""
    return json.loads(_lbmpc.check(config, samples=samples, seed=seed))


def evaluate(config: ConfigLike, state: Any, *, solver: Optional[str] = None) -> Dict[str, Any]:
    """π_DB, Y_DB and the MPC solution at ``state`` for the config's
    ``[estimate]`` (else θ*) — the dict of ``lbmpc evaluate CONFIG --state …
    --json``. ``solver`` is ``"fast"`` or ``"clarabel"`` (default: the
    config's)."""
    return json.loads(_lbmpc.evaluate(config, state, solver=solver))


def _cell(value: str) -> Any:
    try:
        return float(value)
    except ValueError:
        return value


def sweep(
    config: ConfigLike,
    out: Optional[str] = None,
    *,
    shard: Optional[str] = None,
    episodes: Optional[int] = None,
    steps: Optional[int] = None,
    threads: Optional[int] = None,
    metric: str = "mean_state_norm_second_half",
    progress: bool = False,
) -> SweepResult:
    """Runs the ``[sweep]`` grid of ``config`` into ``out`` (default
    ``runs/<name>/``) — ``lbmpc sweep CONFIG --out OUT [--shard i/K] …``,
    with the same files, resumable and shardable (docs/sweeps.md). GIL
    released. Returns the directory and, once complete, ``sweep.csv``.
    ``out`` follows the CLI's output-folder rules: a symbolic link, or an
    existing folder holding anything but this sweep or other lbmpc
    outputs, raises ``OSError`` before anything runs."""
    report, directory, text = _lbmpc.sweep(
        config,
        None if out is None else str(out),
        shard=shard,
        episodes=episodes,
        steps=steps,
        threads=threads,
        metric=metric,
        progress=progress,
    )
    rows: List[Dict[str, Any]] = []
    if text is not None:
        rows = [{k: _cell(v) for k, v in row.items()} for row in csv.DictReader(io.StringIO(text))]
    return SweepResult(dir=directory, complete=text is not None, table=rows, report=report)
