"""Interop with system objects such as python-control's ``StateSpace``."""

from __future__ import annotations

import math
import numbers
from typing import Any, Tuple

import numpy as np


def system_matrices(sys: Any) -> Tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of a discrete-time system: any object with attributes
    ``A``, ``B`` and a discrete ``dt`` (``True`` or a number > 0).

    A continuous-time system (``dt == 0``) is refused: the paper's model is
    x⁺ = A x + B u + w, so discretize first, e.g. ``control.c2d(sys, Ts)``.
    So is an output map other than the full state: the controller measures
    x itself, so ``C`` (if the object has one) must be the n×n identity (or
    empty) and ``D`` (if any) zero; they are never silently dropped.
    """
    if not (hasattr(sys, "A") and hasattr(sys, "B")):
        raise TypeError(
            f"system: expected an object with attributes A and B (and a discrete dt), got {type(sys).__name__}"
        )
    dt = getattr(sys, "dt", None)
    if dt is None or dt is False or (not isinstance(dt, bool) and dt == 0):
        raise ValueError(
            f"system: dt = {dt!r}: a continuous-time (or untimed) system cannot be used; "
            "lbmpc needs a discrete-time model x⁺ = A x + B u + w: discretize it first, "
            "e.g. control.c2d(sys, Ts)"
        )
    if dt is not True:
        step = float(dt) if isinstance(dt, numbers.Real) else math.nan
        if not (math.isfinite(step) and step > 0):
            raise ValueError(f"system: dt = {dt!r}: the sample time must be True or a finite number > 0")
    a = np.asarray(sys.A, dtype=np.float64)
    b = np.asarray(sys.B, dtype=np.float64)
    c = getattr(sys, "C", None)
    d = getattr(sys, "D", None)
    if c is not None:
        c = np.asarray(c, dtype=np.float64)
        if c.size and not (a.ndim == 2 and c.shape == (a.shape[0], a.shape[0]) and np.array_equal(c, np.eye(a.shape[0]))):
            raise ValueError(
                f"system: C has shape {c.shape} and is not the identity: lbmpc measures the full state "
                "x (y = x); give A and B, or a system with C = I and D = 0"
            )
    if d is not None:
        d = np.asarray(d, dtype=np.float64)
        if d.size and np.any(d != 0):
            raise ValueError(
                "system: D is not zero: lbmpc measures the full state x (y = x, no feedthrough); "
                "give A and B, or a system with C = I and D = 0"
            )
    return a, b
