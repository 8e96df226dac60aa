"""``lbmpc.run(..., traces=True)``: every episode's trace, equal to the CLI's
``--traces`` files bit for bit, plus the inputs, and their pandas / xarray
views."""

from __future__ import annotations

import numpy as np
import pytest

import lbmpc

from conftest import PAPER

# Episodes that leave the threshold part way (x0 near the origin, |x| ≤ 4):
# some diverge, so the NaN / False padding is compared too.
DIVERGING = PAPER.read_text().replace("x0 = [20.0, -20.0]", "x0 = [0.5, 0.5]\ndivergence_threshold = 4.0")


def cli_traces(cli, config, out, *args) -> dict:
    cli("run", config, "--out", out, "--traces", "--quiet", *args)
    return {name: np.load(out / "traces" / f"{name}.npy") for name in ["x", "x_norm", "est_err", "mpc"]}


@pytest.mark.parametrize("diverging", [False, True])
def test_the_traces_equal_the_cli_files_bit_for_bit(cli, tmp_path, diverging) -> None:
    config = PAPER
    if diverging:
        config = tmp_path / "diverging.toml"
        config.write_text(DIVERGING)
    files = cli_traces(cli, config, tmp_path / "cli", "--episodes", 6, "--steps", 500, "--seed", 5)
    result = lbmpc.run(config, episodes=6, steps=500, seed=5, threads=2, traces=True)
    tr = result.traces
    assert tr is not None
    assert tr.x.shape == (6, 501, 2) and tr.u.shape == (6, 500, 2)
    assert tr.est_err.shape == (6, 501) and tr.mpc.shape == (6, 500) and tr.mpc.dtype == bool
    for name in ["x", "x_norm", "est_err"]:
        ours, theirs = getattr(tr, name), files[name]
        assert ours.dtype == theirs.dtype == np.float64
        # Bit for bit, NaN padding included.
        assert ours.tobytes() == theirs.tobytes(), name
    np.testing.assert_array_equal(tr.mpc, files["mpc"][:, :500])
    diverged = [e["diverged_at"] for e in result.summary["episodes"]]
    assert any(d is not None for d in diverged) == diverging
    for e, at in enumerate(diverged):
        if at is not None:
            assert np.isnan(tr.u[e, at:]).all() and np.isfinite(tr.u[e, :at]).all()
            assert not tr.mpc[e, at:].any()
        else:
            assert np.isfinite(tr.u[e]).all()
    # The inputs respect the bound in every step.
    assert np.nanmax(np.abs(tr.u)) <= 6.0


def test_the_inputs_are_those_of_a_hand_written_loop() -> None:
    config = lbmpc.paper_config()
    config["run"].update(steps=300, episodes=3, seed=7)
    tr = lbmpc.run(config, threads=1, traces=True).traces
    assert tr is not None
    for episode in range(3):
        plant = lbmpc.Plant.from_config(config, episode=episode)
        ctrl = lbmpc.Controller.from_config(config, episode=episode)
        x = plant.state
        for t in range(300):
            np.testing.assert_array_equal(tr.x[episode, t], x)
            u = ctrl.input(x)
            assert tr.mpc[episode, t] == (ctrl.mode == "mpc")
            np.testing.assert_array_equal(tr.u[episode, t], u)
            x = plant.step(u)
            ctrl.observe(x)
        np.testing.assert_array_equal(tr.x[episode, 300], x)


def test_traces_change_no_other_result() -> None:
    plain = lbmpc.run(PAPER, episodes=3, steps=400, seed=2)
    with_traces = lbmpc.run(PAPER, episodes=3, steps=400, seed=2, traces=True)
    assert plain.traces is None
    strip = lambda s: {k: v for k, v in s.items() if k != "timing"}  # noqa: E731
    assert strip(plain.summary) == strip(with_traces.summary)
    assert plain.table.tobytes() == with_traces.table.tobytes()


def test_traces_that_do_not_fit_in_memory_are_refused_naming_the_option() -> None:
    # 2000 episodes of 10⁶ steps: about 98 GB of traces, while the run
    # without them fits (tens of MB: one trace in flight, capped quantiles).
    # The refusal names each argument that alone would make it fit.
    with pytest.raises(
        ValueError,
        match=r"^steps: the run with every episode's trace needs about .*; it would fit with steps ≤ \d+, or episodes ≤ \d+",
    ):
        lbmpc.run(PAPER, episodes=2000, steps=1_000_000, traces=True, threads=1)


def test_to_pandas() -> None:
    pd = pytest.importorskip("pandas")
    result = lbmpc.run(PAPER, episodes=2, steps=50, seed=3, traces=True)
    frame = result.to_pandas()
    assert list(frame.columns) == [c for c in result.columns if c != "t"]
    assert frame.index.name == "t" and len(frame) == 51
    np.testing.assert_array_equal(frame["x_norm_mean"].to_numpy(), result.series["x_norm_mean"])
    long = result.traces.to_pandas()
    assert isinstance(long.index, pd.MultiIndex) and long.index.names == ["episode", "t"]
    assert list(long.columns) == ["x1", "x2", "u1", "u2", "x_norm", "est_err", "mpc"]
    np.testing.assert_array_equal(long.loc[1]["x2"].to_numpy(), result.traces.x[1, :, 1])
    np.testing.assert_array_equal(long.loc[0]["u1"].to_numpy()[:50], result.traces.u[0, :, 0])
    assert np.isnan(long.loc[0]["u1"].iloc[50]) and not long.loc[0]["mpc"].iloc[50]


def test_to_xarray() -> None:
    pytest.importorskip("xarray")
    result = lbmpc.run(PAPER, episodes=2, steps=50, seed=3, traces=True)
    ds = result.to_xarray()
    assert ds["x"].dims == ("episode", "t", "state") and ds["u"].dims == ("episode", "step", "input")
    np.testing.assert_array_equal(ds["u"].values, result.traces.u)
    np.testing.assert_array_equal(ds["x_norm_mean"].values, result.series["x_norm_mean"])
    assert list(ds["state"].values) == ["x1", "x2"]
    assert "x" not in lbmpc.run(PAPER, episodes=2, steps=50).to_xarray()
