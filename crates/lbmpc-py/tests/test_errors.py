"""Every error path raises a Python exception naming the argument or key."""

from __future__ import annotations

import numpy as np
import pytest

import lbmpc

from conftest import ROOT

A = np.eye(2)
B = np.eye(2)


def with_value(section: str, key: str, value) -> dict:
    config = lbmpc.paper_config()
    config[section][key] = value
    return config


@pytest.mark.parametrize(
    ("config", "key", "words"),
    [
        (with_value("controller", "c", 7.0), "controller.c", "0 < C < u_max"),
        (with_value("controller", "horizon", 1), "controller.horizon", "must be in 2..=1000"),
        (with_value("controller", "c_db", 180.0), "controller.c_db", "c_MPC − c₃ ≥ c_DB"),
        (with_value("controller", "r", [[1.0, 2.0], [2.0, 1.0]]), "controller.r", "positive definite"),
        (with_value("run", "x0", [1.0, 2.0, 3.0]), "run.x0", "expected 2"),
        (with_value("run", "episodes", 0), "run.episodes", "must be in 1..="),
        (with_value("controller", "u_max", float("nan")), "controller.u_max", ""),
        (with_value("controller", "bogus", 1.0), "controller.bogus", "unknown key"),
        ({"controller": {}}, "system", "missing"),
        (with_value("system", "b", [[1.0, 0.2]]), "system.b", "must have n = 2 rows"),
    ],
)
def test_bad_configs_raise_config_error_with_the_key(config: dict, key: str, words: str) -> None:
    with pytest.raises(lbmpc.ConfigError) as info:
        lbmpc.run(config, steps=10)
    assert isinstance(info.value, ValueError)
    assert info.value.key == key
    assert info.value.file == "<dict>"
    assert key in str(info.value) and words in str(info.value)


def test_a_bad_toml_file_names_the_file_and_key(tmp_path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text((ROOT / "configs" / "paper.toml").read_text().replace("c = 3.0", "c = 7.0"))
    for call in (lbmpc.run, lbmpc.bounds, lbmpc.check, lbmpc.load_config, lbmpc.Controller.from_config,
                 lbmpc.Plant.from_config):
        with pytest.raises(lbmpc.ConfigError) as info:
            call(path)
        assert info.value.key == "controller.c" and str(path) in str(info.value)
    path.write_text("[system\n")
    with pytest.raises(lbmpc.ConfigError) as info:
        lbmpc.run(path)
    assert info.value.key == "line 1, column 8" or info.value.key.startswith("line 1")


def test_a_missing_file_is_file_not_found(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="nope.toml"):
        lbmpc.run(tmp_path / "nope.toml")


def test_a_config_of_the_wrong_type_is_a_type_error() -> None:
    with pytest.raises(TypeError, match="config"):
        lbmpc.run(42)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"episodes": 0}, "episodes"), ({"steps": 0}, "steps"), ({"threads": 0}, "threads")],
)
def test_bad_run_arguments_name_the_argument(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=f"^{name}"):
        lbmpc.run(lbmpc.paper_config(), **kwargs)


def test_bad_check_and_sweep_arguments_name_the_argument(tmp_path) -> None:
    with pytest.raises(ValueError, match="^samples"):
        lbmpc.check(lbmpc.paper_config(), samples=0)
    config = lbmpc.paper_config()
    config["sweep"] = {"controller.horizon": [2, 3]}
    with pytest.raises(ValueError, match="^shard"):
        lbmpc.sweep(config, tmp_path, shard="3/2")
    with pytest.raises(ValueError, match="^metric"):
        lbmpc.sweep(config, tmp_path, metric="nope")
    config["sweep"] = {"controller.c": [1.0, 7.0]}
    with pytest.raises(lbmpc.ConfigError, match="controller.c = 7"):
        lbmpc.sweep(config, tmp_path / "bad")


def test_shapes_are_checked_with_the_argument_name() -> None:
    ctrl = lbmpc.Controller(np.eye(2), np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"^x: expected shape \(2,\), got \(3,\)"):
        ctrl.input(np.zeros(3))
    with pytest.raises(ValueError, match=r"^x: expected shape \(2,\), got \(2, 2\)"):
        ctrl.input(np.zeros((2, 2)))
    ctrl.input(np.zeros(2))
    with pytest.raises(ValueError, match=r"^x_next: expected shape \(2,\)"):
        ctrl.observe([1.0])
    with pytest.raises(ValueError, match=r"^B: expected shape \(2, c\), got \(3, 1\)"):
        lbmpc.Plant(A, np.zeros((3, 1)))
    with pytest.raises(ValueError, match=r"^A: expected a square array"):
        lbmpc.Plant(np.zeros((2, 3)), B)
    with pytest.raises(ValueError, match=r"^a_hat: expected a 2-d array"):
        lbmpc.Mpc(np.zeros(2), B)
    with pytest.raises(ValueError, match=r"^r: expected shape \(2, 2\), got \(3, 3\)"):
        lbmpc.Mpc(A, B, r=np.eye(3))
    with pytest.raises(ValueError, match=r"^u: expected shape \(2,\)"):
        lbmpc.Plant(A, B).step([1.0])
    rls = lbmpc.Rls(A, B)
    with pytest.raises(ValueError, match=r"^u: expected shape \(2,\)"):
        rls.update([0.0, 0.0], [0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="^x: cannot convert"):
        ctrl.observe(np.zeros(2))
        ctrl.input(["a", "b"])


def test_non_finite_numbers_are_refused_with_their_position() -> None:
    ctrl = lbmpc.Controller(np.eye(2), np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"^x\[1\] = NaN: must be finite"):
        ctrl.input(np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match=r"^A\[0, 1\] = inf: must be finite"):
        lbmpc.Plant(np.array([[1.0, np.inf], [0.0, 1.0]]), B)
    with pytest.raises(ValueError, match=r"^w\[0\] = -inf"):
        lbmpc.Plant(A, B).step([0.0, 0.0], w=[-np.inf, 0.0])


def test_bad_settings_name_the_setting() -> None:
    with pytest.raises(ValueError, match="c"):
        lbmpc.Controller(np.eye(2), np.zeros((2, 2)), c=7.0)
    with pytest.raises(ValueError, match="horizon"):
        lbmpc.Controller(np.eye(2), np.zeros((2, 2)), horizon=1)
    with pytest.raises(ValueError, match="^kappa"):
        lbmpc.Controller(np.eye(2), np.zeros((2, 2)), kappa=0)
    with pytest.raises(ValueError, match="^solver"):
        lbmpc.Controller(np.eye(2), np.zeros((2, 2)), solver="osqp")
    with pytest.raises(ValueError, match="psi"):
        lbmpc.Rls(A, B, psi=-1.0)
    with pytest.raises(ValueError, match=r"noise\.std\[1\]"):
        lbmpc.Noise.gaussian([1.0, -1.0])
    with pytest.raises(ValueError, match="^noise: has dimension 1"):
        lbmpc.Plant(A, B, noise=lbmpc.Noise.gaussian([1.0]))


def test_calls_out_of_order_are_errors_not_crashes() -> None:
    ctrl = lbmpc.Controller(np.eye(2), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="observe"):
        ctrl.observe([0.0, 0.0])
    ctrl.input([0.0, 0.0])
    with pytest.raises(ValueError, match="input"):
        ctrl.input([0.0, 0.0])
