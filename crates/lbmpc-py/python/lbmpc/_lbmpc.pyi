"""Type stubs of the extension module ``lbmpc._lbmpc`` (the Rust binding)."""

from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

from ._config import ConfigLike

ArrayLike = Union[npt.ArrayLike, Sequence[float]]
Array1 = npt.NDArray[np.float64]
Array2 = npt.NDArray[np.float64]

__version__: str

class ConfigError(ValueError):
    """A configuration value is missing, malformed or out of range."""

    key: Optional[str]
    """The key path, e.g. ``"controller.c"`` (``"line L, column C"`` for TOML syntax errors)."""
    file: str
    """The config file, or ``"<dict>"``."""

@final
class Noise:
    """A process-noise model w_t; build it with one of the static methods."""

    @staticmethod
    def gaussian(std: ArrayLike) -> Noise: ...
    @staticmethod
    def uniform(half_width: ArrayLike) -> Noise: ...
    @staticmethod
    def rademacher(scale: ArrayLike) -> Noise: ...
    @staticmethod
    def student_t(dof: float, scale: ArrayLike) -> Noise: ...
    @property
    def dim(self) -> int: ...
    def covariance_diag(self) -> Array1: ...
    def sub_gaussian_sigma(self) -> Optional[float]: ...

@final
class Plant:
    """The plant x⁺ = A x + B u + w with its own noise stream."""

    def __init__(
        self,
        a: Any,
        b: Optional[ArrayLike] = None,
        noise: Optional[Noise] = None,
        x0: Optional[ArrayLike] = None,
        seed: int = 0,
        episode: int = 0,
    ) -> None: ...
    @staticmethod
    def from_config(config: ConfigLike, episode: int = 0, seed: Optional[int] = None) -> Plant: ...
    def step(self, u: ArrayLike, w: Optional[ArrayLike] = None) -> Array1: ...
    def reset(
        self, x0: Optional[ArrayLike] = None, seed: Optional[int] = None, episode: Optional[int] = None
    ) -> Array1: ...
    state: Array1
    @property
    def A(self) -> Array2: ...
    @property
    def B(self) -> Array2: ...
    @property
    def theta(self) -> Array2: ...
    @property
    def n(self) -> int: ...
    @property
    def m(self) -> int: ...
    @property
    def noise(self) -> Optional[Noise]: ...
    def reachability_index(self) -> Optional[int]: ...

@final
class Rls:
    """Regularized least squares θ̂_t (eq. RLS), recursive."""

    def __init__(self, a0: ArrayLike, b0: ArrayLike, psi: float = 0.1, refactor_every: int = 256) -> None: ...
    def update(self, x: ArrayLike, u: ArrayLike, x_next: ArrayLike) -> None: ...
    def reset(self) -> None: ...
    @property
    def theta(self) -> Array2: ...
    @property
    def a_hat(self) -> Array2: ...
    @property
    def b_hat(self) -> Array2: ...
    @property
    def gram(self) -> Array2: ...
    @property
    def samples(self) -> int: ...

@final
class Deadbeat:
    """The saturated deadbeat law π_DB (eq. controllaw_sat)."""

    def __init__(self, a_hat: ArrayLike, b_hat: ArrayLike, kappa: int = 1, radius: float = 3.0) -> None: ...
    def input(self, x: ArrayLike) -> Array1: ...
    @property
    def gain(self) -> Array2: ...
    @property
    def radius(self) -> float: ...

@final
class MpcSolution:
    """One solve of :class:`Mpc`."""

    @property
    def u(self) -> Array2:
        """û_0, …, û_{N−1} as an (N, κm) array."""
    @property
    def value(self) -> float:
        """Y_MPC (inf where it exceeds f64; see ``log_value``)."""
    @property
    def log_value(self) -> float:
        """ln Y_MPC."""
    @property
    def y_db(self) -> float:
        """Y_DB(θ̂, x) (eq. ``eq:Y2hat``)."""
    @property
    def log_y_db(self) -> float:
        """ln Y_DB."""
    @property
    def status(self) -> str:
        """``"solved"``, ``"value_overflow"``, ``"max_iterations"``, …"""
    @property
    def iterations(self) -> int:
        """Newton or interior-point iterations."""
    @property
    def ok(self) -> bool: ...

@final
class Mpc:
    """The MPC problem P_N (eq. MPCProblem) with the fast or Clarabel solver."""

    def __init__(
        self,
        a_hat: ArrayLike,
        b_hat: ArrayLike,
        kappa: int = 1,
        q: float = 1.0,
        r: Optional[Union[float, ArrayLike]] = None,
        horizon: int = 5,
        bound: float = 3.0,
        solver: str = "fast",
    ) -> None: ...
    def set_model(self, a_hat: ArrayLike, b_hat: ArrayLike) -> None: ...
    def solve(self, x: ArrayLike) -> MpcSolution: ...
    def deadbeat_cost(self, x: ArrayLike) -> float: ...
    def lower_bound(self, x: ArrayLike) -> float: ...
    def reset(self) -> None: ...
    @property
    def horizon(self) -> int: ...
    @property
    def input_dim(self) -> int: ...
    @property
    def solver(self) -> str: ...

@final
class Controller:
    """Algorithm 1 step by step: ``u = ctrl.input(x)``, then ``ctrl.observe(x_next)``."""

    def __init__(
        self,
        a0: ArrayLike,
        b0: ArrayLike,
        *,
        kappa: Union[int, Literal["auto"]] = 1,
        u_max: float = 6.0,
        c: float = 3.0,
        q: float = 1.0,
        r: Optional[Union[float, ArrayLike]] = None,
        horizon: int = 5,
        c_mpc: float = 200.0,
        c_db: float = 100.0,
        c3: float = 50.0,
        psi: float = 0.1,
        refactor_every: int = 256,
        solver: str = "fast",
        seed: int = 0,
        episode: int = 0,
    ) -> None: ...
    @staticmethod
    def from_config(config: ConfigLike, episode: int = 0, seed: Optional[int] = None) -> Controller: ...
    def input(self, x: ArrayLike) -> Array1: ...
    def observe(self, x_next: ArrayLike) -> None: ...
    def reset(self, seed: Optional[int] = None, episode: Optional[int] = None) -> None: ...
    @property
    def mode(self) -> str: ...
    @property
    def theta(self) -> Array2: ...
    @property
    def a_hat(self) -> Array2: ...
    @property
    def b_hat(self) -> Array2: ...
    @property
    def lifted_input(self) -> Array1: ...
    @property
    def time(self) -> int: ...
    @property
    def n(self) -> int: ...
    @property
    def m(self) -> int: ...
    @property
    def kappa(self) -> int: ...
    @property
    def last_decision(self) -> Optional[Dict[str, Any]]:
        """The last decision, or None before the first: ``tau``, ``mode``,
        ``y_db``, ``log_y_db``, ``y_mpc``, ``log_y_mpc`` (None without a
        solve), ``status``, ``iterations`` (None without a solve),
        ``fallback``, ``shortcut``."""
    forced_mode: Optional[str]
    """None (Algorithm 1's switch), or ``"mpc"`` / ``"deadbeat"``: every
    later decision takes that mode (``"mpc"`` still falls back to the
    deadbeat law when a solve fails). Kept by ``reset``."""
    @property
    def plan(self) -> Optional[Dict[str, Any]]:
        """The MPC plan of the last decision, or None before the first and
        after a deadbeat one: ``u`` (N, κm) the predicted lifted inputs
        (``u[0]`` the applied ``lifted_input`` before the excitation), ``x``
        (N+1, n) the predicted states under θ̂ from x̄_τ, ``value`` and
        ``log_value`` (Y_MPC of ``u``)."""
    @property
    def stats(self) -> Dict[str, int]: ...

def platform() -> str: ...
def validate(config: ConfigLike) -> Tuple[str, str]: ...
def run(
    config: ConfigLike,
    episodes: Optional[int] = None,
    steps: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    progress: bool = False,
    traces: bool = False,
) -> Tuple[str, List[str], Array2, Optional[Dict[str, Any]]]: ...
def bounds(config: ConfigLike) -> str: ...
def check(config: ConfigLike, samples: Optional[int] = None, seed: Optional[int] = None) -> str: ...
def evaluate(config: ConfigLike, state: ArrayLike, solver: Optional[str] = None) -> str: ...
def sweep(
    config: ConfigLike,
    out: Optional[str],
    shard: Optional[str] = None,
    episodes: Optional[int] = None,
    steps: Optional[int] = None,
    threads: Optional[int] = None,
    metric: str = "mean_state_norm_second_half",
    progress: bool = False,
) -> Tuple[str, str, Optional[str]]: ...
