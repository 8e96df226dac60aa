"""Normalization of configs given from Python.

A config is either a path to a TOML file (``str`` or ``os.PathLike``) or a
``dict`` in the same schema (docs/spec.md §8): ``{"system": {"a": ..., "b":
...}, "controller": {...}, ...}``; ``"system"`` may also be a discrete-time
python-control ``StateSpace`` (C = I, D = 0). numpy arrays and scalars inside a dict are
turned into plain lists and numbers; the Rust side turns the dict into a
TOML table value by value (NaN and ±inf included), validates it as it does
a file and raises :class:`lbmpc.ConfigError` naming the key path.
"""

from __future__ import annotations

import copy
import os
from typing import Any, Dict, Optional, Tuple, Union

ConfigLike = Union[str, "os.PathLike[str]", Dict[str, Any]]

#: The paper's experiment (Section "Simulation"), the same as
#: ``configs/paper.toml`` of the repository.
PAPER: Dict[str, Any] = {
    "name": "paper",
    "system": {
        "a": [[0.7071067811865476, 0.7071067811865475], [-0.7071067811865475, 0.7071067811865476]],
        "b": [[1.0, 0.2], [-0.3, 1.0]],
    },
    "noise": {"kind": "gaussian", "std": [1.0, 1.0]},
    "controller": {
        "u_max": 6.0,
        "c": 3.0,
        "q": 1.0,
        "r": 0.1,
        "horizon": 5,
        "kappa": 1,
        "c_mpc": 200.0,
        "c_db": 100.0,
        "c3": 50.0,
        "solver": "fast",
    },
    "estimator": {"psi": 0.1, "a0": [[1.0, 0.0], [0.0, 1.0]], "b0": [[0.0, 0.0], [0.0, 0.0]]},
    "run": {"steps": 8000, "episodes": 20, "seed": 1, "x0": [20.0, -20.0]},
    "bounds": {"delta": 0.05},
}


def paper_config() -> Dict[str, Any]:
    """A fresh copy of the paper's experiment as a config dict."""
    return copy.deepcopy(PAPER)


def _plain(value: Any, key: str) -> Any:
    if key == "system" and not isinstance(value, dict) and hasattr(value, "A") and hasattr(value, "B"):
        # A python-control StateSpace (discrete time, C = I, D = 0) as the
        # [system] table: the same checks as Plant(StateSpace).
        from ._interop import system_matrices

        a, b = system_matrices(value)
        return {"a": a.tolist(), "b": b.tolist()}
    if isinstance(value, dict):
        return {k: _plain(v, f"{key}.{k}" if key else str(k)) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{key}[{i}]") for i, v in enumerate(value)]
    if hasattr(value, "tolist") and callable(value.tolist):  # numpy arrays and scalars
        return _plain(value.tolist(), key)
    return value


def source(config: Any) -> Tuple[Optional[str], Optional[Dict[str, Any]]]:
    """``(path, None)`` for a file, ``(None, plain_dict)`` for a dict."""
    if isinstance(config, dict):
        return None, _plain(config, "")
    if isinstance(config, (str, os.PathLike)):
        return os.fspath(config), None
    raise TypeError(
        f"config: expected a TOML file path (str or os.PathLike) or a dict in the config schema, "
        f"got {type(config).__name__}"
    )
