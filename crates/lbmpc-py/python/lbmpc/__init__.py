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
    """

    summary: Dict[str, Any]
    series: Dict[str, np.ndarray]
    table: np.ndarray
    columns: List[str] = field(default_factory=list)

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
    """
    summary, columns, table = _lbmpc.run(
        config, episodes=episodes, steps=steps, seed=seed, threads=threads, progress=progress
    )
    series = {name: table[:, i] for i, name in enumerate(columns)}
    return RunResult(summary=json.loads(summary), series=series, table=table, columns=list(columns))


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
