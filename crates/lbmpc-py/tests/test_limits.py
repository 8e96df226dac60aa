"""Every integer a Python call takes has the range a config file gives it,
and a bad one raises ValueError naming the argument and the range: never an
OverflowError, a bare TypeError, a panic or an aborted interpreter."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import lbmpc

A = np.eye(2)
B = np.eye(2)


def small_paper(steps: int = 50, episodes: int = 2) -> dict:
    config = lbmpc.paper_config()
    config["run"].update(steps=steps, episodes=episodes)
    return config


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"steps": -1}, r"^steps = -1: must be in 1\.\.=1000000000$"),
        ({"steps": 0}, r"^steps = 0: must be in 1\.\.=1000000000$"),
        ({"steps": 10**9 + 1}, r"^steps = 1000000001: must be in 1\.\.=1000000000$"),
        ({"episodes": 2.5}, r"^episodes = 2\.5: must be an integer in 1\.\.=100000000$"),
        ({"episodes": True}, r"^episodes = True: must be an integer in 1\.\.=100000000$"),
        ({"episodes": "3"}, r"^episodes = '3': must be an integer in 1\.\.=100000000$"),
        ({"seed": -1}, r"^seed = -1: must be in 0\.\.=18446744073709551615$"),
        ({"seed": 2**64}, r"^seed = 18446744073709551616: must be in 0\.\.="),
        ({"seed": 2**200}, rf"^seed = {2**200}: must be in 0\.\.="),
        ({"threads": 0}, r"^threads = 0: must be in 1\.\.=1024$"),
        ({"threads": 5000}, r"^threads = 5000: must be in 1\.\.=1024$"),
    ],
)
def test_run_arguments_are_checked_against_the_config_ranges(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message) as info:
        lbmpc.run(small_paper(), **kwargs)
    assert type(info.value) is ValueError


def test_numpy_integers_are_integers() -> None:
    result = lbmpc.run(small_paper(), episodes=np.int64(1), steps=np.uint32(20), seed=np.int8(3), threads=1)
    assert len(result.episodes) == 1 and result.table.shape[0] == 21


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: lbmpc.Controller(A, B, horizon=-3), r"^horizon = -3: must be in 2\.\.=1000$"),
        (lambda: lbmpc.Controller(A, B, horizon=10**9), r"^horizon = 1000000000: must be in 2\.\.=1000$"),
        (lambda: lbmpc.Controller(A, B, kappa=65), r"^kappa = 65: must be in 1\.\.=64$"),
        (lambda: lbmpc.Controller(A, B, kappa=10**6), r"^kappa = 1000000: must be in 1\.\.=64$"),
        (lambda: lbmpc.Controller(A, B, kappa=2**63), r"^kappa = 9223372036854775808: must be in 1\.\.=64$"),
        (lambda: lbmpc.Controller(A, B, kappa=1.0), r"^kappa = 1\.0: must be an integer in 1\.\.=64$"),
        (lambda: lbmpc.Controller(A, B, seed=-1), r"^seed = -1: must be in 0\.\."),
        (lambda: lbmpc.Controller(A, B, episode=-1), r"^episode = -1: must be in 0\.\.=99999999$"),
        (lambda: lbmpc.Controller(A, B, refactor_every=0), r"^refactor_every = 0: must be in 1\.\."),
        (lambda: lbmpc.Controller.from_config(small_paper(), episode=-1), r"^episode = -1: must be in 0\.\."),
        (lambda: lbmpc.Controller.from_config(small_paper(), seed=2.0), r"^seed = 2\.0: must be an integer"),
        (lambda: lbmpc.Controller(np.eye(65), np.ones((65, 1))), r"^a0: n = 65: must be in 1\.\.=64$"),
        (lambda: lbmpc.Controller(np.eye(100), np.ones((100, 1))), r"^a0: n = 100: must be in 1\.\.=64$"),
        (lambda: lbmpc.Plant(A, np.ones((2, 65))), r"^B: m = 65: must be in 1\.\.=64$"),
        (lambda: lbmpc.Plant(A, B, seed=-1), r"^seed = -1: must be in 0\.\."),
        (lambda: lbmpc.Plant(A, B, episode=2.5), r"^episode = 2\.5: must be an integer in 0\.\.=99999999$"),
        (lambda: lbmpc.Plant(A, B).reset(episode=-1), r"^episode = -1: must be in 0\.\."),
        (lambda: lbmpc.Plant.from_config(small_paper(), episode=10**8), r"^episode = 100000000: must be in"),
        (lambda: lbmpc.Rls(A, B, refactor_every=-1), r"^refactor_every = -1: must be in 1\.\."),
        (lambda: lbmpc.Deadbeat(A, B, kappa=0), r"^kappa = 0: must be in 1\.\.=64$"),
        (lambda: lbmpc.Mpc(A, B, horizon=10**7), r"^horizon = 10000000: must be in 2\.\.=1000$"),
        (lambda: lbmpc.Mpc(A, B, kappa=-2), r"^kappa = -2: must be in 1\.\.=64$"),
        (lambda: lbmpc.Mpc(A, B, horizon=5000), r"^horizon = 5000: must be in 2\.\.=1000$"),
        (lambda: lbmpc.check(small_paper(), samples=10**12), r"^samples = 1000000000000: must be in 1\.\.=100000000$"),
        (lambda: lbmpc.check(small_paper(), samples=-5), r"^samples = -5: must be in 1\.\.=100000000$"),
        (lambda: lbmpc.check(small_paper(), seed=-1), r"^seed = -1: must be in 0\.\."),
        (lambda: lbmpc.Controller(A, B).reset(seed=-3), r"^seed = -3: must be in 0\.\."),
    ],
)
def test_block_arguments_are_checked_against_the_config_ranges(make, message: str) -> None:
    with pytest.raises(ValueError, match=message) as info:
        make()
    assert type(info.value) is ValueError


def test_the_ranges_of_the_python_blocks_are_those_of_a_config() -> None:
    for key, value, words in [
        ("kappa", 65, "controller.kappa = 65: must be in 1..=64"),
        ("horizon", 5000, "controller.horizon = 5000: must be in 2..=1000"),
    ]:
        config = small_paper()
        config["controller"][key] = value
        with pytest.raises(lbmpc.ConfigError, match=words):
            lbmpc.load_config(config)
    config = small_paper()
    config["system"] = {"a": np.eye(100).tolist(), "b": np.eye(100)[:, :1].tolist()}
    with pytest.raises(lbmpc.ConfigError, match=r"n = 100, m = 1: each must be in 1\.\.=64"):
        lbmpc.load_config(config)


def test_sweep_arguments_are_checked(tmp_path) -> None:
    config = small_paper()
    config["sweep"] = {"controller.horizon": [2, 3]}
    with pytest.raises(ValueError, match=r"^steps = -1: must be in 1\.\."):
        lbmpc.sweep(config, tmp_path / "s", steps=-1)
    with pytest.raises(ValueError, match=r"^episodes = 1\.5: must be an integer"):
        lbmpc.sweep(config, tmp_path / "s", episodes=1.5)
    with pytest.raises(ValueError, match=r"^threads = 0: must be in 1\.\.=1024$"):
        lbmpc.sweep(config, tmp_path / "s", threads=0)
    assert not (tmp_path / "s").exists()


def run_in_subprocess(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)


@pytest.mark.skipif(not os.path.exists("/proc/meminfo"), reason="the available memory is read from /proc/meminfo")
def test_a_run_beyond_the_machines_memory_is_refused_not_aborted() -> None:
    # 10⁹ steps of one episode: one trace of ~33 GB per worker in flight. The
    # interpreter must survive (it aborted before), in a child process so
    # that a regression cannot take the test session down with it.
    code = (
        "import lbmpc\n"
        "c = lbmpc.paper_config()\n"
        "try:\n"
        "    lbmpc.run(c, episodes=1, steps=10**9, threads=64)\n"
        "except ValueError as e:\n"
        "    print('refused:', e)\n"
    )
    done = run_in_subprocess(code)
    assert done.returncode == 0, done.stderr
    # The hint names the Python argument that alone makes it fit (one trace
    # of 10⁹ steps does not fit on one worker either: only fewer steps do).
    assert done.stdout.startswith("refused: steps: the run needs about"), done.stdout
    assert "it would fit with steps ≤" in done.stdout, done.stdout
    assert "--" not in done.stdout


def test_complex_values_are_refused_not_made_real() -> None:
    ctrl = lbmpc.Controller(A, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="^x: complex values are not accepted"):
        ctrl.input(np.array([1.0 + 2.0j, 0.0]))
    with pytest.raises(ValueError, match="^x: complex values are not accepted"):
        ctrl.input([1j, 0.0])
    with pytest.raises(ValueError, match="^A: complex values are not accepted"):
        lbmpc.Plant(A.astype(complex), B)
    with pytest.raises(ValueError, match="^u: complex values"):
        lbmpc.Plant(A, B).step(np.zeros(2, dtype=complex))
    # A complex array with zero imaginary parts is still complex: refused too.
    with pytest.raises(ValueError, match="^state: complex values"):
        lbmpc.evaluate(small_paper(), np.array([0.5, 0.1], dtype=np.complex128))


def test_dict_configs_report_non_finite_values_as_toml_files_do(tmp_path) -> None:
    config = small_paper()
    config["controller"]["c"] = float("nan")
    with pytest.raises(lbmpc.ConfigError) as info:
        lbmpc.run(config)
    assert info.value.key == "controller.c"
    assert str(info.value) == "<dict>: controller.c = NaN: must be finite"
    config = small_paper()
    config["noise"]["std"] = [float("nan"), 1.0]
    with pytest.raises(lbmpc.ConfigError) as from_dict:
        lbmpc.run(config)
    path = tmp_path / "nan.toml"
    text = (lbmpc_root() / "configs" / "paper.toml").read_text()
    assert "std = [1.0, 1.0]" in text
    path.write_text(text.replace("std = [1.0, 1.0]", "std = [nan, 1.0]"))
    with pytest.raises(lbmpc.ConfigError) as from_file:
        lbmpc.run(path)
    assert from_dict.value.key == from_file.value.key == "noise.std[0]"
    assert str(from_dict.value) == "<dict>: noise.std[0] = NaN: must be finite"
    assert str(from_file.value) == f"{path}: noise.std[0] = NaN: must be finite"
    config = small_paper()
    config["controller"]["u_max"] = np.float64("inf")
    with pytest.raises(lbmpc.ConfigError, match=r"^<dict>: controller\.u_max = inf: must be finite"):
        lbmpc.load_config(config)


def test_dict_values_that_toml_cannot_hold_name_their_key() -> None:
    config = small_paper()
    config["run"]["x0"] = [1.0, None]
    with pytest.raises(lbmpc.ConfigError) as info:
        lbmpc.run(config)
    assert info.value.key == "run.x0[1]" and "None" in str(info.value)
    config = small_paper()
    config["run"]["seed"] = 2**70
    with pytest.raises(lbmpc.ConfigError) as info:
        lbmpc.run(config)
    assert info.value.key == "run.seed" and "64-bit" in str(info.value)
    config = small_paper()
    config["controller"][3] = 1.0
    with pytest.raises(lbmpc.ConfigError) as info:
        lbmpc.run(config)
    assert info.value.key == "controller" and "not a str" in str(info.value)
    config = small_paper()
    config["controller"]["c"] = object()
    with pytest.raises(lbmpc.ConfigError, match="controller.c: a value of type object cannot be in a config"):
        lbmpc.run(config)


def lbmpc_root():
    from conftest import ROOT

    return ROOT
