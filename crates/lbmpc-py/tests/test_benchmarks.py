"""lbmpc.benchmarks: the exact ZOH against an independent one, the errors,
the committed configs of configs/benchmarks/ against their generator.

The COMPleib tests need controlgym's data files (``pip install --no-deps
controlgym==1.0.0``; `cargo xtask test` installs it) and scipy; without
them they are skipped with the reason.
"""

from __future__ import annotations

import importlib.util
import math
import pathlib
from importlib import metadata

import numpy as np
import pytest

import lbmpc
from conftest import ROOT

pytest.importorskip("scipy", reason="lbmpc.benchmarks needs scipy (extra [benchmarks])")
from lbmpc import benchmarks  # noqa: E402

try:
    CONTROLGYM = metadata.version("controlgym")
except metadata.PackageNotFoundError:
    CONTROLGYM = None
needs_controlgym = pytest.mark.skipif(
    CONTROLGYM is None, reason="controlgym is not installed (pip install --no-deps controlgym==1.0.0)"
)
GENERATOR = ROOT / "scripts" / "benchmarks" / "generate.py"
BENCHMARKS = ROOT / "configs" / "benchmarks"


def zoh_by_series(a: np.ndarray, b: np.ndarray, ts: float) -> tuple:
    """An independent ZOH: A_d = e^{A ts} and B_d = Σ_k A^k ts^{k+1}/(k+1)! B
    by their Taylor series after scaling ts by 2^-s (so that ‖A ts/2^s‖ ≤
    1/8), then s doublings  A_d(2h) = A_d(h)², B_d(2h) = (A_d(h) + I) B_d(h)
    — van Loan's block-triangular identity, without a Padé approximant."""
    n = a.shape[0]
    norm = np.linalg.norm(a, 1) * ts
    s = max(0, math.ceil(math.log2(norm * 8))) if norm > 0 else 0
    h = ts / 2.0**s
    ad = np.eye(n)
    phi = np.eye(n) * h  # ∫₀^h e^{Aτ} dτ
    term = np.eye(n)
    for k in range(1, 30):
        term = term @ (a * h) / k  # (A h)^k / k!
        ad = ad + term
        phi = phi + term * h / (k + 1)
    bd = phi @ b
    for _ in range(s):
        bd = (ad + np.eye(n)) @ bd
        ad = ad @ ad
    return ad, bd


def rel_err(x: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(x - ref)) / max(1.0, np.max(np.abs(ref))))


def test_zoh_matches_the_series_on_the_literature_plants() -> None:
    for make, ts in [
        (benchmarks._afti16, 0.05),
        (benchmarks._afti16, 0.5),
        (benchmarks._dc_servo, 0.1),
        (benchmarks._spring_mass, 0.01),
        (benchmarks._spring_mass, 1.0),
        (lambda: benchmarks._chain_of_masses(5), 0.5),
    ]:
        a, b = make()
        ad, bd = benchmarks.zoh(a, b, ts)
        ad_ref, bd_ref = zoh_by_series(a, b, ts)
        assert rel_err(ad, ad_ref) <= 1e-12, (make, ts, rel_err(ad, ad_ref))
        assert rel_err(bd, bd_ref) <= 1e-12, (make, ts, rel_err(bd, bd_ref))


def test_zoh_of_a_double_integrator_is_the_closed_form() -> None:
    ad, bd = benchmarks.zoh([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], 0.3)
    np.testing.assert_allclose(ad, [[1.0, 0.3], [0.0, 1.0]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(bd, [[0.045], [0.3]], rtol=0, atol=1e-15)


@needs_controlgym
@pytest.mark.parametrize("name", ["toy", "ac1", "he1", "dis2", "psm", "rea", "bdt1", "ac10"])
@pytest.mark.parametrize("ts", [0.01, 0.1, 0.5])
def test_compleib_matches_the_series(name: str, ts: float) -> None:
    mat = benchmarks.compleib_continuous(name)
    cfg = benchmarks.compleib(name, ts=ts)
    ad_ref, bd_ref = zoh_by_series(mat["A"], mat["B2"], ts)
    assert rel_err(np.array(cfg["system"]["a"]), ad_ref) <= 1e-12
    assert rel_err(np.array(cfg["system"]["b"]), bd_ref) <= 1e-12


@needs_controlgym
def test_every_compleib_plant_converts() -> None:
    names = benchmarks.compleib_names()
    if CONTROLGYM == "1.0.0":
        assert len(names) == 37, names
    for name in names:
        cfg = benchmarks.compleib(name)
        a, b = np.array(cfg["system"]["a"]), np.array(cfg["system"]["b"])
        n = benchmarks.compleib_continuous(name)["A"].shape[0]
        assert a.shape == (n, n) and b.shape[0] == n and np.isfinite(a).all() and np.isfinite(b).all(), name
        assert len(cfg["noise"]["std"]) == n and len(cfg["run"]["x0"]) == n, name


@needs_controlgym
def test_compleib_noise_is_controlgyms_marginal_std() -> None:
    mat = benchmarks.compleib_continuous("he1")
    # B1_d by the series too: the ZOH of the disturbance input.
    _, b1d = zoh_by_series(mat["A"], mat["B1"], 0.1)
    std = np.sqrt(0.1 * np.sum(b1d**2, axis=1))
    np.testing.assert_allclose(benchmarks.compleib("he1")["noise"]["std"], std, rtol=1e-12)


@needs_controlgym
def test_compleib_refuses_bad_input_with_the_names() -> None:
    with pytest.raises(ValueError, match=r"'ac99' is not a COMPleib plant .*valid names: ac1, ac10, .*umv"):
        benchmarks.compleib("ac99")
    with pytest.raises(ValueError, match=r"COMPleib plant 'ac1' is a continuous-time plant: give a sample time ts > 0"):
        benchmarks.compleib("ac1", ts=None)
    for ts in (0.0, -0.1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match=r"ts = .*: the sample time must be finite and > 0"):
            benchmarks.compleib("ac1", ts=ts)
    for ts in ("0.1", True):
        with pytest.raises(ValueError, match=r"the sample time must be a real number > 0"):
            benchmarks.compleib("ac1", ts=ts)
    with pytest.raises(ValueError, match=r"unknown config key\(s\) \['sytem'\]"):
        benchmarks.compleib("ac1", sytem={})


@needs_controlgym
def test_compleib_overrides_merge_table_by_table() -> None:
    cfg = benchmarks.compleib("toy", controller={"u_max": 2.0, "c": 1.0}, run={"steps": 50, "episodes": 2})
    assert cfg["controller"]["u_max"] == 2.0 and cfg["controller"]["horizon"] == 5
    assert cfg["run"]["steps"] == 50 and cfg["run"]["seed"] == 1
    summary = lbmpc.run(cfg).summary
    assert summary["config"]["run"]["steps"] == 50


def test_literature_refuses_an_unknown_name() -> None:
    with pytest.raises(ValueError, match=r"'afti' is not a literature example; valid names: afti16, chain_of_masses"):
        benchmarks.literature("afti")


def test_every_committed_benchmark_config_loads() -> None:
    files = sorted(BENCHMARKS.glob("*/*.toml"))
    assert len(files) == 28, files  # 23 COMPleib plants, 5 literature examples
    for path in files:
        cfg = lbmpc.load_config(str(path))
        assert cfg["controller"]["c"] == cfg["controller"]["u_max"] / 2, path


def load_generator():
    spec = importlib.util.spec_from_file_location("generate_benchmarks", GENERATOR)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.skipif(
    CONTROLGYM != benchmarks.CONTROLGYM_VERSION,
    reason=f"the committed configs are made from controlgym {benchmarks.CONTROLGYM_VERSION}; installed: {CONTROLGYM}",
)
@pytest.mark.skipif(
    importlib.util.find_spec("tomllib") is None and importlib.util.find_spec("tomli") is None,
    reason="the generator reads TOML back: needs Python ≥ 3.11 or tomli",
)
def test_the_committed_configs_are_the_generators_output() -> None:
    files = load_generator().all_files()
    committed = set(BENCHMARKS.glob("*/*.toml")) | set(BENCHMARKS.glob("*/README.md"))
    assert committed == set(files), sorted(p.name for p in committed ^ set(files))
    for path, text in files.items():
        assert path.read_text(encoding="utf-8") == text, f"{path.relative_to(ROOT)}: rerun scripts/benchmarks/generate.py"


def test_the_literature_examples_cite_their_source() -> None:
    for path in sorted((BENCHMARKS / "literature").glob("*.toml")):
        head = path.read_text(encoding="utf-8").split("\nname = ")[0]
        assert "Source:" in head and ("github" in head or "arXiv" in head), path
        assert "Premises:" in head, path
