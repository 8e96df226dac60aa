"""Ensembles, bounds, checks and sweeps from Python equal the CLI's outputs."""

from __future__ import annotations

import json
import re
import threading
import time

import numpy as np
import pytest

import lbmpc

from conftest import CONFIGS, read_csv_columns


def without_timing(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k != "timing"}


def test_run_equals_the_cli_summary_and_csv_to_the_last_digit(cli, paper, tmp_path) -> None:
    out = tmp_path / "cli"
    cli("run", paper, "--out", out, "--episodes", 4, "--steps", 600, "--seed", 3, "--threads", 2, "--quiet")
    from_cli = json.loads((out / "summary.json").read_text())
    result = lbmpc.run(paper, episodes=4, steps=600, seed=3, threads=1)
    assert without_timing(result.summary) == without_timing(from_cli)
    assert result.summary["timing"]["threads"] == 1
    csv = read_csv_columns(out / "ensemble.csv")
    assert result.columns == list(csv)
    for name, column in csv.items():
        np.testing.assert_array_equal(result.series[name], np.array(column), err_msg=name)
    assert result.table.shape == (601, len(csv))
    assert result.series["t"][-1] == 600


def test_run_variances_are_numpys_over_the_full_traces(cli, paper, tmp_path) -> None:
    # The streamed per-step sample variances (ensemble.csv's *_var columns)
    # against numpy's two-pass var(ddof=1) over the traces of the same run.
    out = tmp_path / "traces"
    cli("run", paper, "--out", out, "--episodes", 5, "--steps", 300, "--seed", 4, "--traces", "--quiet")
    result = lbmpc.run(paper, episodes=5, steps=300, seed=4)
    csv = read_csv_columns(out / "ensemble.csv")
    traces = {name: np.load(out / "traces" / f"{name}.npy") for name in ["x_norm", "x", "est_err"]}
    quantities = {"x_norm": traces["x_norm"], "est_err": traces["est_err"]}
    quantities.update({f"x{i + 1}": traces["x"][:, :, i] for i in range(traces["x"].shape[2])})
    eps = np.finfo(float).eps
    for name, values in quantities.items():
        ours, reference = result.series[f"{name}_var"], np.var(values, axis=0, ddof=1)
        np.testing.assert_array_equal(ours, np.array(csv[f"{name}_var"]), err_msg=name)
        # Rounding of the running means (≈ ε·|mean|) enters M2 at first order
        # (≈ ε·|mean|·σ) and, for a constant column (σ = 0), at second order.
        mean = np.abs(values.mean(axis=0))
        tol = 64 * eps * (reference + mean * np.sqrt(reference) + eps * mean**2)
        assert np.all(np.abs(ours - reference) <= tol), name
    # summary.json's ensemble_var: the per-episode numbers' sample variances.
    for key, value in result.summary["ensemble_var"].items():
        column = np.array([e[key] for e in result.summary["episodes"]], dtype=float)
        np.testing.assert_allclose(value, np.var(column, ddof=1), rtol=1e-12, atol=1e-300, err_msg=key)


def test_a_dict_config_runs_like_its_toml_file(paper) -> None:
    from_file = lbmpc.run(paper, episodes=2, steps=200)
    from_dict = lbmpc.run(lbmpc.paper_config(), episodes=2, steps=200)
    assert without_timing(from_file.summary) == without_timing(from_dict.summary)
    np.testing.assert_array_equal(from_file.table, from_dict.table)
    # numpy arrays inside a dict are accepted.
    config = lbmpc.paper_config()
    config["system"]["b"] = np.array(config["system"]["b"])
    config["run"]["x0"] = np.array([20.0, -20.0])
    np.testing.assert_array_equal(lbmpc.run(config, episodes=2, steps=200).table, from_dict.table)


def test_load_config_fills_in_the_defaults() -> None:
    config = lbmpc.load_config({"system": {"a": [[1.0]], "b": [[1.0]]}})
    assert config["controller"]["u_max"] == 6.0 and config["run"]["episodes"] == 20


def test_run_releases_the_gil() -> None:
    # While `run` works in Rust, a Python thread keeps counting.
    ticks = []
    stop = threading.Event()

    def count() -> None:
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    done = {}

    def work() -> None:
        start = time.perf_counter()
        lbmpc.run(lbmpc.paper_config(), episodes=2, steps=20000, threads=1)
        done["span"] = (start, time.perf_counter())

    worker = threading.Thread(target=work)
    counter = threading.Thread(target=count)
    counter.start()
    worker.start()
    worker.join()
    stop.set()
    counter.join()
    start, end = done["span"]
    during = [t for t in ticks if start < t < end]
    # Holding the GIL for the whole run would leave at most a tick or two
    # inside the span (the switch interval is 5 ms).
    assert end - start > 0.05
    assert len(during) >= 10, f"{len(during)} ticks during a {end - start:.3f} s run"


def test_bounds_equal_the_cli(cli, paper) -> None:
    assert lbmpc.bounds(paper) == cli.json("bounds", paper)


def test_check_equals_the_cli(cli) -> None:
    config = CONFIGS / "integrator.toml"
    py = lbmpc.check(config, samples=50, seed=2)
    assert py == cli.json("check", config, "--samples", 50, "--seed", 2)
    assert {item["verdict"] for item in py["items"]} <= {"holds", "violated", "not_applicable"}


def test_sweep_writes_what_the_cli_writes(cli, tmp_path) -> None:
    config = lbmpc.paper_config()
    config["name"] = "tiny"
    config["sweep"] = {"controller.horizon": [2, 5]}
    path = tmp_path / "tiny.toml"
    path.write_text(
        (CONFIGS / "paper.toml").read_text() + '\n[sweep]\n"controller.horizon" = [2, 5]\n'
    )
    py = lbmpc.sweep(path, tmp_path / "py", episodes=2, steps=100, threads=1)
    cli("sweep", path, "--out", tmp_path / "cli", "--episodes", 2, "--steps", 100, "--quiet")
    assert py.complete and len(py.table) == 2
    assert (tmp_path / "py" / "sweep.csv").read_text() == (tmp_path / "cli" / "sweep.csv").read_text()
    assert [row["controller.horizon"] for row in py.table] == [2.0, 5.0]
    from_dict = lbmpc.sweep(config, tmp_path / "dict", episodes=2, steps=100)
    assert from_dict.complete and len(from_dict.table) == 2
    # Each combination records the platform it ran on, the one
    # `lbmpc.platform()` and `lbmpc platform` name.
    result = json.loads((tmp_path / "py" / "runs" / "0" / "result.json").read_text())
    assert result["platform"] == lbmpc.platform() == cli("platform").strip()
    assert re.fullmatch(r"\S+-\S+ \S+ math [0-9a-f]{16}", lbmpc.platform()), lbmpc.platform()
    # Half a grid is reported as incomplete.
    half = lbmpc.sweep(path, tmp_path / "half", shard="0/2", episodes=2, steps=100)
    assert not half.complete and half.table == []
