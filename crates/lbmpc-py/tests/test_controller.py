"""Algorithm 1 step by step from Python, against the Rust runner."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import lbmpc


def short_paper(steps: int = 400, episodes: int = 1) -> dict:
    config = lbmpc.paper_config()
    config["run"].update(steps=steps, episodes=episodes, seed=7)
    return config


def hand_loop(config: dict, episode: int) -> dict:
    """One episode written by hand with input/observe around lbmpc.Plant."""
    plant = lbmpc.Plant.from_config(config, episode=episode)
    ctrl = lbmpc.Controller.from_config(config, episode=episode)
    theta_star = plant.theta
    steps = config["run"]["steps"]
    xs, est, mpc, max_abs_u = [], [], [], 0.0
    x = plant.state
    for _ in range(steps):
        xs.append(x)
        est.append(np.linalg.norm(ctrl.theta - theta_star, 2))
        u = ctrl.input(x)
        mpc.append(ctrl.mode == "mpc")
        max_abs_u = max(max_abs_u, float(np.abs(u).max()))
        x = plant.step(u)
        ctrl.observe(x)
    xs.append(x)
    est.append(np.linalg.norm(ctrl.theta - theta_star, 2))
    mpc.append(ctrl.mode == "mpc")
    return {"x": np.array(xs), "est": np.array(est), "mpc": np.array(mpc, dtype=float),
            "max_abs_u": max_abs_u, "ctrl": ctrl}


def test_a_hand_written_loop_reproduces_the_rust_episode_step_by_step() -> None:
    config = short_paper(steps=400)
    result = lbmpc.run(config, threads=1)
    loop = hand_loop(config, episode=0)
    s = result.series
    # One episode: the ensemble mean of x_t is x_t itself, bit for bit.
    np.testing.assert_array_equal(s["x1_mean"], loop["x"][:, 0])
    np.testing.assert_array_equal(s["x2_mean"], loop["x"][:, 1])
    np.testing.assert_array_equal(s["mpc_fraction"], loop["mpc"])
    # ‖θ̂ − θ*‖₂ by numpy's SVD vs the runner's closed form: round-off only.
    np.testing.assert_allclose(s["est_err_mean"], loop["est"], rtol=1e-12, atol=1e-15)
    ep = result.episodes[0]
    assert ep["max_abs_input"] == loop["max_abs_u"]
    assert ep["switches"] == loop["ctrl"].stats["switches"]
    assert ep["mpc_fraction"] == loop["mpc"][:-1].mean()
    assert result.summary["controller"] == loop["ctrl"].stats


def test_any_episode_of_an_ensemble_is_reproduced() -> None:
    config = short_paper(steps=300, episodes=3)
    result = lbmpc.run(config, threads=2)
    loop = hand_loop(config, episode=2)
    ep = result.episodes[2]
    assert ep["final_state_norm"] == pytest.approx(np.linalg.norm(loop["x"][-1]), rel=1e-15)
    assert ep["max_abs_input"] == loop["max_abs_u"]
    assert ep["mpc_fraction"] == loop["mpc"][:-1].mean()
    assert ep["final_estimation_error"] == pytest.approx(loop["est"][-1], rel=1e-12)


def test_keyword_construction_equals_the_config_controller() -> None:
    config = short_paper(steps=200)
    by_config = lbmpc.Controller.from_config(config, episode=0)
    by_keywords = lbmpc.Controller(np.eye(2), np.zeros((2, 2)), kappa=1, u_max=6.0, c=3.0, q=1.0, r=0.1,
                                   horizon=5, c_mpc=200.0, c_db=100.0, c3=50.0, psi=0.1, seed=7)
    plant = lbmpc.Plant.from_config(config)
    x = plant.state
    for _ in range(200):
        u1, u2 = by_config.input(x), by_keywords.input(x)
        np.testing.assert_array_equal(u1, u2)
        x = plant.step(u1)
        by_config.observe(x)
        by_keywords.observe(x)
    np.testing.assert_array_equal(by_config.theta, by_keywords.theta)


def test_read_only_state_of_the_controller() -> None:
    ctrl = lbmpc.Controller(np.eye(2), np.zeros((2, 2)), seed=1)
    assert ctrl.mode == "deadbeat" and ctrl.last_decision is None and ctrl.time == 0
    assert (ctrl.n, ctrl.m, ctrl.kappa) == (2, 2, 1)
    u = ctrl.input(np.array([0.1, 0.1]))
    assert np.abs(u).max() <= 6.0
    d = ctrl.last_decision
    assert d is not None and d["tau"] == 0 and d["mode"] in ("deadbeat", "mpc")
    assert set(d) >= {"y_db", "log_y_db", "y_mpc", "status", "iterations", "fallback", "shortcut"}
    with pytest.raises(AttributeError):
        ctrl.mode = "mpc"  # type: ignore[misc]
    ctrl.observe(np.array([0.2, 0.0]))
    assert ctrl.time == 1 and ctrl.stats["steps"] == 1
    np.testing.assert_array_equal(ctrl.lifted_input, u)
    ctrl.reset()
    assert ctrl.time == 0 and ctrl.stats["steps"] == 0
    np.testing.assert_array_equal(ctrl.input(np.array([0.1, 0.1])), u)


def test_the_input_bound_holds_in_every_step_under_heavy_tails() -> None:
    config = short_paper(steps=2000)
    config["noise"] = {"kind": "student_t", "dof": 1.5, "scale": 3.0}
    plant = lbmpc.Plant.from_config(config)
    ctrl = lbmpc.Controller.from_config(config)
    x = plant.state
    worst = 0.0
    for _ in range(2000):
        u = ctrl.input(x)
        worst = max(worst, float(np.abs(u).max()))
        x = plant.step(u)
        ctrl.observe(x)
    assert worst <= 6.0


def test_controllers_work_from_several_python_threads() -> None:
    config = short_paper(steps=100)
    results = {}

    def work(e: int) -> None:
        plant = lbmpc.Plant.from_config(config, episode=e)
        ctrl = lbmpc.Controller.from_config(config, episode=e)
        x = plant.state
        for _ in range(100):
            x = plant.step(ctrl.input(x))
            ctrl.observe(x)
        results[e] = x

    threads = [threading.Thread(target=work, args=(e,)) for e in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for e in range(3):
        np.testing.assert_array_equal(results[e], hand_loop(config, e)["x"][-1])


def test_the_plan_is_the_applied_mpc_input_and_rolls_out_under_the_estimate() -> None:
    # A tiny excitation level, so that the applied input is π_MPC(x̄) to 1e-9.
    c = 1e-9
    config = short_paper(steps=600)
    plant = lbmpc.Plant.from_config(config)
    ctrl = lbmpc.Controller(np.eye(2), np.zeros((2, 2)), c=c, horizon=6, seed=3)
    assert ctrl.plan is None
    x, checked, deadbeat = plant.state, 0, 0
    for _ in range(600):
        u = ctrl.input(x)
        plan, d = ctrl.plan, ctrl.last_decision
        if d["mode"] == "deadbeat":
            assert plan is None
            deadbeat += 1
        else:
            checked += 1
            assert plan["u"].shape == (6, 2) and plan["x"].shape == (7, 2)
            assert np.abs(u - plan["u"][0]).max() <= c
            np.testing.assert_array_equal(plan["x"][0], x)
            a, b = ctrl.a_hat, ctrl.b_hat
            for i in range(6):
                np.testing.assert_allclose(plan["x"][i + 1], a @ plan["x"][i] + b @ plan["u"][i], rtol=1e-12, atol=1e-12)
            assert plan["value"] == d["y_mpc"] and plan["log_value"] == d["log_y_mpc"]
            assert np.abs(plan["u"]).max() <= 6.0 - c
        x = plant.step(u)
        ctrl.observe(x)
    assert checked > 100 and deadbeat > 0


def test_the_plan_of_a_lifted_decision_uses_the_lifted_model() -> None:
    a = np.array([[1.0, 0.1], [0.0, 1.0]])
    b = np.array([[0.0], [1.0]])
    ctrl = lbmpc.Controller(a, b, kappa=2, r=0.1, horizon=4, seed=1)
    x = np.array([0.3, -0.2])
    ctrl.input(x)
    plan = ctrl.plan
    assert ctrl.last_decision["mode"] == "mpc" and plan is not None
    lifted_b = np.hstack([a @ b, b])  # R_2(A, B) = [A B, B]: u_{κτ} first
    assert plan["u"].shape == (4, 2)
    for i in range(4):
        np.testing.assert_allclose(plan["x"][i + 1], a @ a @ plan["x"][i] + lifted_b @ plan["u"][i],
                                   rtol=1e-12, atol=1e-12)
    # Mid-block (no decision) the plan stays that of the decision.
    ctrl.observe(a @ x)
    ctrl.input(a @ x)
    np.testing.assert_array_equal(ctrl.plan["x"][0], x)


@pytest.mark.parametrize("forced", ["mpc", "deadbeat"])
def test_a_forced_mode_holds_at_every_decision(forced) -> None:
    config = short_paper(steps=300)
    plant = lbmpc.Plant.from_config(config)
    ctrl = lbmpc.Controller.from_config(config)
    assert ctrl.forced_mode is None
    ctrl.forced_mode = forced
    ctrl.reset()
    assert ctrl.forced_mode == forced
    x = plant.state
    for _ in range(300):
        u = ctrl.input(x)
        d = ctrl.last_decision
        assert d["mode"] == ("deadbeat" if d["fallback"] else forced)
        assert np.abs(u).max() <= 6.0
        x = plant.step(u)
        ctrl.observe(x)
    s = ctrl.stats
    assert s["solves"] == (300 if forced == "mpc" else 0)
    assert s["mpc_decisions"] == (300 - s["solver_failures"] if forced == "mpc" else 0)
    with pytest.raises(ValueError, match=r'^forced_mode: "auto" is none of "mpc", "deadbeat", None$'):
        ctrl.forced_mode = "auto"


def test_releasing_the_forced_mode_reproduces_the_run() -> None:
    config = short_paper(steps=300)
    result = lbmpc.run(config, threads=1, traces=True)
    plant = lbmpc.Plant.from_config(config)
    ctrl = lbmpc.Controller.from_config(config)
    ctrl.forced_mode = "deadbeat"
    ctrl.forced_mode = None
    x = plant.state
    for t in range(300):
        u = ctrl.input(x)
        np.testing.assert_array_equal(u, result.traces.u[0, t])
        x = plant.step(u)
        ctrl.observe(x)


def test_column_vectors_are_taken_wherever_a_vector_is() -> None:
    config = short_paper(steps=50)
    flat = lbmpc.Controller.from_config(config)
    column = lbmpc.Controller.from_config(config)
    plant = lbmpc.Plant.from_config(config)
    x = plant.state
    for _ in range(50):
        u = flat.input(x)
        np.testing.assert_array_equal(column.input(x.reshape(-1, 1)), u)
        x = plant.step(u.reshape(-1, 1))
        flat.observe(x)
        column.observe([[v] for v in x])
    np.testing.assert_array_equal(flat.theta, column.theta)
    with pytest.raises(ValueError, match=r"^x: expected shape \(2,\), got \(2, 2\)"):
        flat.input(np.ones((2, 2)))


def test_kappa_auto_is_the_reachability_index_of_the_initial_estimate() -> None:
    a = np.array([[1.0, 0.1], [0.0, 1.0]])
    b = np.array([[0.0], [1.0]])  # reachable in 2 steps, not in 1
    auto = lbmpc.Controller(a, b, kappa="auto")
    assert auto.kappa == lbmpc.Plant(a, b).reachability_index() == 2
    fixed = lbmpc.Controller(a, b, kappa=2)
    x = np.array([0.3, -0.2])
    np.testing.assert_array_equal(auto.input(x), fixed.input(x))
    assert lbmpc.Controller(np.eye(2), np.eye(2), kappa="auto").kappa == 1
    with pytest.raises(ValueError, match=r"^kappa = 'auto': \(a0, b0\) is not reachable"):
        lbmpc.Controller(np.eye(2), np.zeros((2, 2)), kappa="auto")
    with pytest.raises(ValueError, match=r"^kappa = 'fast': must be an integer in 1\.\.=64"):
        lbmpc.Controller(a, b, kappa="fast")
