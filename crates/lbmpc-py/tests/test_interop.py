"""python-control systems and the Gymnasium environment."""

from __future__ import annotations

import numpy as np
import pytest

import lbmpc

control = pytest.importorskip("control", reason="python-control is installed by `cargo xtask test`")
gymnasium = pytest.importorskip("gymnasium", reason="gymnasium is installed by `cargo xtask test`")
from gymnasium.utils.env_checker import check_env  # noqa: E402

from lbmpc.gym import LbmpcEnv  # noqa: E402

C = np.sqrt(0.5)
A = np.array([[C, C], [-C, C]])
B = np.array([[1.0, 0.2], [-0.3, 1.0]])


def test_a_discrete_state_space_is_a_plant() -> None:
    sys = control.ss(A, B, np.eye(2), np.zeros((2, 2)), dt=True)
    plant = lbmpc.Plant(sys, noise=lbmpc.Noise.gaussian([1.0, 1.0]), seed=3)
    np.testing.assert_array_equal(plant.A, A)
    np.testing.assert_array_equal(plant.B, B)
    sampled = control.ss(A, B, np.eye(2), np.zeros((2, 2)), dt=0.1)
    np.testing.assert_array_equal(lbmpc.Plant(sampled).B, B)
    np.testing.assert_array_equal(lbmpc.system_matrices(sys)[0], A)


def test_a_continuous_system_is_refused_with_advice() -> None:
    sys = control.ss(-np.eye(2), B, np.eye(2), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="discretize"):
        lbmpc.Plant(sys)
    with pytest.raises(TypeError, match="attributes A and B"):
        lbmpc.Plant(object())


@pytest.mark.parametrize("dt", [-1, -0.1, float("nan"), float("inf"), "0.1"])
def test_a_sample_time_that_is_not_a_positive_number_is_refused(dt: object) -> None:
    from types import SimpleNamespace

    sys = SimpleNamespace(A=A, B=B, dt=dt)
    with pytest.raises(ValueError, match=r"dt = .*: the sample time must be True or a finite number > 0"):
        lbmpc.Plant(sys)


def test_a_discretized_system_runs_in_closed_loop() -> None:
    # A damped oscillator, sampled at 0.5 s; one input, so κ = 2.
    cont = control.ss([[0.0, 1.0], [-1.0, -0.2]], [[0.0], [1.0]], np.eye(2), np.zeros((2, 1)))
    sys = control.c2d(cont, 0.5)
    plant = lbmpc.Plant(sys, noise=lbmpc.Noise.gaussian([0.1, 0.1]), x0=[5.0, 0.0])
    ctrl = lbmpc.Controller(np.eye(2), np.zeros((2, 1)), kappa=2, r=0.1, seed=1)
    x = plant.state
    norms = []
    for _ in range(600):
        u = ctrl.input(x)
        assert abs(u[0]) <= 6.0
        x = plant.step(u)
        ctrl.observe(x)
        norms.append(np.linalg.norm(x))
    np.testing.assert_allclose(ctrl.a_hat, sys.A, atol=0.02)
    np.testing.assert_allclose(ctrl.b_hat, sys.B, atol=0.02)
    assert np.mean(norms[300:]) < 2.0 and ctrl.stats["mpc_decisions"] > 0


# The checker's advice (normalized action box, finite observation bounds)
# does not fit a physical plant with a hard input bound.
@pytest.mark.filterwarnings("ignore:.*Box (action|observation) space:UserWarning")
def test_the_gym_environment_draws_the_runner_noise() -> None:
    config = lbmpc.paper_config()
    config["run"].update(steps=150, episodes=2, seed=5)
    env = LbmpcEnv.from_config(config)
    assert env.action_space.shape == (2,) and env.observation_space.shape == (2,)
    # Algorithm 1 inside the environment reproduces episode 1 of lbmpc.run.
    ctrl = lbmpc.Controller.from_config(config, episode=1)
    x, info = env.reset(seed=5, options={"episode": 1})
    assert info["episode"] == 1
    truncated, rewards = False, []
    while not truncated:
        u = ctrl.input(x)
        x, reward, terminated, truncated, _ = env.step(u)
        ctrl.observe(x)
        assert not terminated
        rewards.append(reward)
    assert len(rewards) == 150 and rewards[-1] == -float(x @ x)
    result = lbmpc.run(config)
    assert result.episodes[1]["final_state_norm"] == pytest.approx(np.linalg.norm(x), rel=1e-15)
    # Actions outside the box are clipped to the paper's hard bound.
    env.reset(seed=5)
    x0 = env.plant.state
    x1, *_ = env.step(np.array([100.0, -100.0]))
    plain = lbmpc.Plant.from_config(config)
    np.testing.assert_array_equal(x1, plain.step([6.0, -6.0]))
    assert np.array_equal(x0, [20.0, -20.0])
    check_env(LbmpcEnv.from_config(config), skip_render_check=True)


def test_a_system_with_an_output_map_is_refused_not_dropped() -> None:
    # C ≠ I or D ≠ 0 would be silently ignored: the controller measures x.
    for c, d, words in [
        (np.array([[1.0, 0.0]]), np.zeros((1, 2)), "C has shape"),
        (2.0 * np.eye(2), np.zeros((2, 2)), "C has shape"),
        (np.eye(2), np.ones((2, 2)), "D is not zero"),
    ]:
        sys = control.ss(A, B, c, d, dt=True)
        with pytest.raises(ValueError, match=words):
            lbmpc.Plant(sys)
        with pytest.raises(ValueError, match=words):
            lbmpc.system_matrices(sys)
    # C = I, D = 0: the full state is measured, the system is the plant.
    np.testing.assert_array_equal(lbmpc.Plant(control.ss(A, B, np.eye(2), np.zeros((2, 2)), dt=True)).A, A)


@pytest.mark.filterwarnings("ignore:.*Box (action|observation) space:UserWarning")
def test_env_reset_options_apply_to_one_reset_and_the_run_is_reproduced_after_an_x0_reset() -> None:
    config = lbmpc.paper_config()
    config["run"].update(steps=120, episodes=1, seed=1)
    env = LbmpcEnv.from_config(config)
    x, _ = env.reset(seed=1, options={"x0": [3.0, -4.0]})
    np.testing.assert_array_equal(x, [3.0, -4.0])
    env.step(np.zeros(2))
    # Gymnasium's convention: the next reset starts from the config's x0 again.
    x, info = env.reset(seed=1, options={"episode": 0})
    np.testing.assert_array_equal(x, config["run"]["x0"])
    assert info["episode"] == 0
    ctrl = lbmpc.Controller.from_config(config)
    truncated = False
    while not truncated:
        u = ctrl.input(x)
        x, _, _, truncated, _ = env.step(u)
        ctrl.observe(x)
    result = lbmpc.run(config)
    assert result.series["x1_mean"][-1] == x[0] and result.series["x2_mean"][-1] == x[1]
    with pytest.raises(ValueError, match=r"^episode = 1\.5: must be an integer"):
        env.reset(seed=1, options={"episode": 1.5})
    with pytest.raises(ValueError, match=r"^max_steps = 0: must be an integer in 1\.\.="):
        LbmpcEnv(env.plant, max_steps=0)



def test_gymnasium_make_builds_the_registered_environments() -> None:
    gymnasium = pytest.importorskip("gymnasium")
    # The module:id form imports lbmpc.gym, which registers the ids.
    env = gymnasium.make("lbmpc.gym:lbmpc/Paper-v0")
    assert "lbmpc/Config-v0" in gymnasium.registry
    config = lbmpc.paper_config()
    config["run"].update(steps=20, seed=3)
    direct = lbmpc.gym.LbmpcEnv.from_config(config)
    made = gymnasium.make("lbmpc/Config-v0", config=config)
    x1, _ = direct.reset(seed=3)
    x2, _ = made.reset(seed=3)
    np.testing.assert_array_equal(x1, x2)
    u = np.array([0.5, -0.25])
    for t in range(20):
        a, b = direct.step(u), made.step(u)
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:4] == b[1:4]
    assert b[3] is True  # truncated at run.steps
    assert env.unwrapped.max_steps == 8000


def test_a_state_space_inside_a_dict_config_is_its_system_table() -> None:
    config = lbmpc.paper_config()
    config["run"].update(steps=100, episodes=2)
    a, b = np.array(config["system"]["a"]), np.array(config["system"]["b"])
    by_matrices = lbmpc.run(config)
    config["system"] = control.ss(a, b, np.eye(2), np.zeros((2, 2)), dt=True)
    by_state_space = lbmpc.run(config)
    assert by_state_space.table.tobytes() == by_matrices.table.tobytes()
    assert lbmpc.load_config(config)["system"]["a"] == a.tolist()
    config["system"] = control.ss(a, b, np.eye(2), np.zeros((2, 2)))  # continuous time
    with pytest.raises(ValueError):
        lbmpc.load_config(config)
