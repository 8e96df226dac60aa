"""A Gymnasium environment around :class:`lbmpc.Plant` (extra ``[gym]``).

RL agents and Algorithm 1 then run on the same plant and the same noise:
``LbmpcEnv.from_config(config)`` with ``reset(seed=s, options={"episode":
e})`` draws exactly the noise of episode e of seed s of ``lbmpc.run``, and
``lbmpc.Controller.from_config(config, episode=e, seed=s)`` is the
controller of that episode.
"""

from __future__ import annotations

import numbers
from typing import Any, Callable, Dict, Optional, Tuple

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - exercised only without the extra
    raise ImportError("lbmpc.gym needs gymnasium: pip install 'lbmpc[gym]'") from e

from ._config import ConfigLike
from ._lbmpc import Plant

#: The largest ``max_steps``: the range of ``run.steps`` in a config.
_MAX_STEPS = 1_000_000_000

RewardFn = Callable[[np.ndarray, np.ndarray, np.ndarray], float]


def quadratic_cost_reward(x: np.ndarray, u: np.ndarray, x_next: np.ndarray) -> float:
    """The default reward −‖x_{t+1}‖₂²."""
    return -float(x_next @ x_next)


class LbmpcEnv(gymnasium.Env):  # type: ignore[misc]
    """x⁺ = A x + B u + w as a Gymnasium environment.

    Observation: the state x (float64, shape (n,)). Action: u in the box
    [−u_max, u_max]^m (actions outside are clipped: the paper's hard input
    bound). Reward: ``reward_fn(x, u, x_next)``, default −‖x_{t+1}‖₂².
    Episodes are truncated after ``max_steps`` steps; they never terminate.

    ``reset(seed=s)`` restarts the noise stream of episode
    ``options.get("episode", 0)`` of seed ``s`` (the stream ``lbmpc.run``
    uses); ``reset()`` without a seed moves on to the next episode's stream
    of the last seed; ``options={"x0": ...}`` sets the initial state of
    that one episode (Gymnasium's convention: options apply to one reset;
    the next reset starts from the plant's own x0 again).
    """

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        plant: Plant,
        *,
        u_max: float = 6.0,
        max_steps: int = 8000,
        reward_fn: RewardFn = quadratic_cost_reward,
    ) -> None:
        if not (np.isfinite(u_max) and u_max > 0):
            raise ValueError(f"u_max = {u_max}: must be finite and > 0")
        if isinstance(max_steps, bool) or not isinstance(max_steps, numbers.Integral) or not (
            1 <= max_steps <= _MAX_STEPS
        ):
            raise ValueError(f"max_steps = {max_steps!r}: must be an integer in 1..={_MAX_STEPS}")
        self.plant = plant
        self.u_max = float(u_max)
        self.max_steps = int(max_steps)
        self.reward_fn = reward_fn
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(plant.n,), dtype=np.float64)
        self.action_space = spaces.Box(-self.u_max, self.u_max, shape=(plant.m,), dtype=np.float64)
        self._t = 0
        self._episode = 0

    @classmethod
    def from_config(cls, config: ConfigLike, *, reward_fn: RewardFn = quadratic_cost_reward) -> "LbmpcEnv":
        """The plant, noise, x0, u_max and run.steps of a config."""
        from . import load_config

        effective = load_config(config)
        plant = Plant.from_config(config)
        return cls(
            plant,
            u_max=effective["controller"]["u_max"],
            max_steps=effective["run"]["steps"],
            reward_fn=reward_fn,
        )

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        episode: Any = self._episode
        if "episode" in options:
            episode = options["episode"]  # checked by Plant.reset (an integer in range)
        elif seed is not None:
            episode = 0
        elif self._t > 0:
            episode = self._episode + 1
        x = self.plant.reset(seed=seed, episode=episode, x0=options.get("x0"))
        self._episode = int(episode)
        self._t = 0
        return x, {"episode": self._episode}

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        u = np.clip(np.asarray(action, dtype=np.float64), -self.u_max, self.u_max)
        x = self.plant.state
        x_next = self.plant.step(u)
        self._t += 1
        reward = self.reward_fn(x, u, x_next)
        return x_next, reward, False, self._t >= self.max_steps, {"t": self._t}


def make_env(config: Optional[ConfigLike] = None, *, reward_fn: RewardFn = quadratic_cost_reward) -> LbmpcEnv:
    """The environment of ``config`` (default: the paper's experiment,
    :func:`lbmpc.paper_config`): the entry point of the registered ids."""
    from . import paper_config

    return LbmpcEnv.from_config(paper_config() if config is None else config, reward_fn=reward_fn)


#: The ids this module registers with Gymnasium: ``lbmpc/Paper-v0`` (the
#: paper's experiment) and ``lbmpc/Config-v0`` (``config=`` a TOML path or
#: a dict is required), both ``gymnasium.make(id, reward_fn=...)``.
ENV_IDS = ("lbmpc/Paper-v0", "lbmpc/Config-v0")


def _register() -> None:
    for env_id in ENV_IDS:
        if env_id not in gymnasium.registry:
            # The env truncates its own episodes at max_steps (run.steps).
            gymnasium.register(id=env_id, entry_point="lbmpc.gym:make_env", disable_env_checker=False)


_register()
