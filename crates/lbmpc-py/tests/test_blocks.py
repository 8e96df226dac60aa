"""The building blocks against reference values and against numpy."""

from __future__ import annotations

import numpy as np
import pytest

import lbmpc

C = np.sqrt(0.5)
A = np.array([[C, C], [-C, C]])
B = np.array([[1.0, 0.2], [-0.3, 1.0]])


def test_paper_state_gives_the_reference_mpc_value() -> None:
    # docs/spec.md: at θ* and x = [0.5, −0.3], Y_MPC = 0.6545354119622.
    for solver in ("fast", "clarabel"):
        mpc = lbmpc.Mpc(A, B, kappa=1, q=1.0, r=0.1, horizon=5, bound=3.0, solver=solver)
        sol = mpc.solve(np.array([0.5, -0.3]))
        assert sol.status == "solved" and sol.ok
        assert sol.u.shape == (5, 2)
        assert np.all(np.abs(sol.u) <= 3.0)
        assert sol.value == pytest.approx(0.6545354119622, abs=1e-9)
        assert sol.value <= sol.y_db
        assert np.log(sol.value) == pytest.approx(sol.log_value, abs=1e-12)


def test_evaluate_matches_the_cli(cli, paper) -> None:
    py = lbmpc.evaluate(paper, [0.5, -0.3])
    assert py == cli.json("evaluate", paper, "--state", "0.5,-0.3")
    assert py["mpc"]["value"] == pytest.approx(0.6545354119622, abs=1e-9)


def test_mpc_solution_is_the_deadbeat_sequence_cost_or_better() -> None:
    mpc = lbmpc.Mpc(A, B, r=np.array([0.1, 0.2]), horizon=4)
    x = np.array([3.0, -1.0])
    sol = mpc.solve(x)
    assert sol.y_db == pytest.approx(mpc.deadbeat_cost(x))
    assert mpc.lower_bound(x) <= sol.value <= sol.y_db
    assert sol.u.shape == (4, 2) and mpc.horizon == 4 and mpc.input_dim == 2


def test_deadbeat_is_the_saturated_pseudo_inverse_law() -> None:
    law = lbmpc.Deadbeat(A, B, kappa=1, radius=3.0)
    gain = np.linalg.pinv(B) @ A
    np.testing.assert_allclose(law.gain, gain, rtol=1e-12, atol=1e-14)
    small = np.array([0.1, 0.2])
    np.testing.assert_allclose(law.input(small), -gain @ small, rtol=1e-12)
    big = np.array([50.0, -20.0])
    u = law.input(big)
    assert np.linalg.norm(u) == pytest.approx(3.0, rel=1e-12)
    np.testing.assert_allclose(u / np.linalg.norm(u), -gain @ big / np.linalg.norm(gain @ big), rtol=1e-12)


def test_rls_matches_the_batch_formula() -> None:
    rng = np.random.default_rng(4)
    psi = 0.1
    rls = lbmpc.Rls(np.eye(2), np.zeros((2, 2)), psi=psi, refactor_every=7)
    np.testing.assert_array_equal(rls.theta, np.hstack([np.eye(2), np.zeros((2, 2))]))
    x = np.array([1.0, -2.0])
    zs, xs = [], []
    for _ in range(50):
        u = rng.uniform(-3, 3, 2)
        x_next = A @ x + B @ u + rng.normal(size=2)
        rls.update(x, u, x_next)
        zs.append(np.concatenate([x, u]))
        xs.append(x_next)
        x = x_next
    z, xn = np.array(zs), np.array(xs)
    theta = (xn.T @ z) @ np.linalg.inv(z.T @ z + psi * np.eye(4))
    np.testing.assert_allclose(rls.theta, theta, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(rls.a_hat, theta[:, :2], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(rls.b_hat, theta[:, 2:], rtol=1e-10, atol=1e-12)
    assert rls.samples == 50
    rls.reset()
    assert rls.samples == 0


def test_plant_steps_the_linear_model() -> None:
    plant = lbmpc.Plant(A, B, x0=[1.0, 2.0])
    x = plant.step([0.5, -0.5], w=[0.1, 0.0])
    np.testing.assert_allclose(x, A @ [1.0, 2.0] + B @ [0.5, -0.5] + [0.1, 0.0], rtol=1e-15)
    np.testing.assert_array_equal(plant.state, x)
    np.testing.assert_array_equal(plant.A, A)
    np.testing.assert_array_equal(plant.B, B)
    assert plant.reachability_index() == 1
    # Without noise and without w the step is deterministic.
    np.testing.assert_allclose(plant.step([0.0, 0.0]), A @ x, rtol=1e-15)


def test_plant_noise_streams_are_reproducible() -> None:
    def draws(seed: int, episode: int) -> np.ndarray:
        plant = lbmpc.Plant(np.zeros((2, 2)), np.zeros((2, 1)), noise=lbmpc.Noise.gaussian([1.0, 2.0]),
                            seed=seed, episode=episode)
        return np.array([plant.step([0.0]) for _ in range(2000)])

    w = draws(1, 0)
    np.testing.assert_array_equal(w, draws(1, 0))
    assert not np.array_equal(w, draws(1, 1))
    assert not np.array_equal(w, draws(2, 0))
    # With A = 0, B = 0 the states are the draws: N(0, diag(1, 4)).
    assert np.abs(w.mean(axis=0)).max() < 0.15
    np.testing.assert_allclose(w.std(axis=0), [1.0, 2.0], rtol=0.06)


def test_noise_models() -> None:
    assert lbmpc.Noise.uniform([1.0, 2.0]).dim == 2
    np.testing.assert_allclose(lbmpc.Noise.uniform([3.0]).covariance_diag(), [3.0])
    assert lbmpc.Noise.rademacher([2.0]).sub_gaussian_sigma() == pytest.approx(2.0)
    assert lbmpc.Noise.student_t(3.0, [1.0]).sub_gaussian_sigma() is None


def test_plant_reset_x0_applies_to_that_reset_only() -> None:
    plant = lbmpc.Plant(np.eye(2), np.eye(2), x0=[1.0, 2.0])
    np.testing.assert_array_equal(plant.reset(x0=[5.0, 5.0]), [5.0, 5.0])
    np.testing.assert_array_equal(plant.state, [5.0, 5.0])
    np.testing.assert_array_equal(plant.reset(), [1.0, 2.0])
    np.testing.assert_array_equal(plant.reset(seed=3, episode=1), [1.0, 2.0])


def test_a_refused_state_leaves_the_plant_as_it_was() -> None:
    plant = lbmpc.Plant(np.eye(2), np.eye(2), x0=[1.0, 2.0])
    with pytest.raises(ValueError, match=r"^x0\[1\] = NaN"):
        plant.reset(x0=[0.0, float("nan")])
    np.testing.assert_array_equal(plant.state, [1.0, 2.0])
    with pytest.raises(ValueError, match=r"^state\[0\] = inf"):
        plant.state = [float("inf"), 0.0]
    np.testing.assert_array_equal(plant.state, [1.0, 2.0])
