"""Interop with system objects such as python-control's ``StateSpace``."""

from __future__ import annotations

from typing import Any, Tuple

import numpy as np


def system_matrices(sys: Any) -> Tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of a discrete-time system: any object with attributes
    ``A``, ``B`` and a discrete ``dt`` (``True`` or a number > 0).

    A continuous-time system (``dt == 0``) is refused: the paper's model is
    x⁺ = A x + B u + w, so discretize first, e.g. ``control.c2d(sys, Ts)``.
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
    a = np.asarray(sys.A, dtype=np.float64)
    b = np.asarray(sys.B, dtype=np.float64)
    return a, b
