"""Premises up front from Python: ``lbmpc.run`` raises a ``UserWarning``
with the CLI's line when Assumption 2 fails, and ``lbmpc.bounds`` has the
premises of ``lbmpc bounds --json``."""

from __future__ import annotations

import math
import warnings

import pytest

import lbmpc
from conftest import CONFIGS, PAPER


def test_run_warns_naming_the_norm_with_its_value() -> None:
    norm = 1.01 + 0.01 * math.sqrt(2.0)  # symmetric A: ‖A‖₂ = ρ(A)
    expected = (
        f"Assumption 2 fails: ‖A‖₂ = {norm:.6f} > 1; the paper's guarantees do not cover this system (docs/spec.md §6)"
    )
    with pytest.warns(UserWarning) as record:
        lbmpc.run(str(CONFIGS / "dean_laplacian.toml"), episodes=1, steps=20)
    assert [str(w.message) for w in record] == [expected]
    assert record[0].filename == __file__  # points at the caller


def test_run_is_silent_when_the_assumption_holds() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lbmpc.run(str(PAPER), episodes=1, steps=20)


def test_bounds_has_the_premises() -> None:
    p = lbmpc.bounds(str(CONFIGS / "dean_laplacian.toml"))["premises"]
    norm = 1.01 + 0.01 * math.sqrt(2.0)
    assert abs(p["a_norm"] - norm) <= 1e-13 and abs(p["spectral_radius"] - norm) <= 1e-13
    assert p["contractive_in_some_coordinates"] is False and p["assumption2"] is False
    assert (p["controllable"], p["reachability_index"], p["kappa"]) == (True, 1, 1)
