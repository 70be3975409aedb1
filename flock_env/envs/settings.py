"""Settings of the flock envs: validated constructor arguments, actions and reset options.

`make_settings` turns the env's keyword arguments into an `EnvSettings` (the
model's frozen parameters plus the env-level choices); `check_action` and
`parse_heading` validate what step and reset receive. Shared by `FlockEnv` and
`FlockVectorEnv`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from flock_env import measures
from flock_env.observation import default_n_max
from flock_env.params import FlockParams, MetricParams, TopologicalParams

FloatArray = npt.NDArray[np.float64]
Params = MetricParams | TopologicalParams
Model = Literal["metric", "topological"]

MODELS: dict[str, type[MetricParams] | type[TopologicalParams]] = {
    "metric": MetricParams,
    "topological": TopologicalParams,
}
"""The neighbour models and their parameter classes."""

N_GAMMA_OBS: int = 6
"""gamma_t(n) for n = 1..N_GAMMA_OBS enters the shared-J observation."""

ISOTROPIC: float = 1.0 / 3.0
"""gamma of isotropic neighbour directions; the fill value before any valid sample."""

ENV_KWARGS: tuple[str, ...] = (
    "model",
    "params",
    "per_agent",
    "reward_n",
    "n_max",
    "border",
    "check_collision",
    "check_breakup",
    "termination_reward",
    "render_mode",
)
"""The env-level keyword arguments; every other keyword overrides a model parameter."""


@dataclass(frozen=True)
class EnvSettings:
    """Everything that fixes an env's behaviour, validated (see `make_settings`).

    Attributes:
        params: The model's parameters (MetricParams or TopologicalParams).
        per_agent: If True the action gives each agent its own weights, shape (N, K).
        reward_n: The neighbour rank n of the reward gamma_t(n).
        n_max: info["gamma"] holds gamma_t(n) for n = 1..n_max.
        border: Border method of gamma: "none", "sphere" or "hanisch".
        check_collision: Terminate when a collision happened during a step.
        check_breakup: Terminate when the flock broke up during a step.
        termination_reward: The reward of a terminated step (replaces its gamma_t).
    """

    params: Params
    per_agent: bool
    reward_n: int
    n_max: int
    border: str
    check_collision: bool
    check_breakup: bool
    termination_reward: float

    @property
    def model(self) -> Model:
        """The model name, "metric" or "topological"."""
        return "topological" if isinstance(self.params, TopologicalParams) else "metric"

    @property
    def n_weights(self) -> int:
        """K, the number of interaction weights (3 metric, 4 topological)."""
        return int(self.params.n_weights)

    @property
    def action_shape(self) -> tuple[int, ...]:
        """(K,) for shared weights, (N, K) for per-agent weights."""
        if self.per_agent:
            return (self.params.n_agents, self.n_weights)
        return (self.n_weights,)

    @property
    def n_profile(self) -> int:
        """Number of ranks n = 1..n_profile measured per step (covers obs, info, reward)."""
        return min(max(self.n_max, self.reward_n, N_GAMMA_OBS), self.params.n_agents - 1)


def _check_rank(value: object, name: str, n_agents: int) -> int:
    """A neighbour rank in [1, n_agents - 1]; a too large one names n_agents too."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if int(value) > n_agents - 1 >= 1:
        raise ValueError(
            f"{name} = {value} needs n_agents >= {int(value) + 1}, got n_agents = {n_agents}; "
            f"pass {name} <= {n_agents - 1}"
        )
    return check_int(value, name, 1, n_agents - 1)


def _check_small_flock(params: Params, overrides: Mapping[str, Any]) -> None:
    """Name n_agents when it is too small for a default the user did not set (n_c)."""
    n_agents = overrides.get("n_agents")
    if (
        isinstance(params, TopologicalParams)
        and "n_c" not in overrides
        and isinstance(n_agents, int | np.integer)
        and not isinstance(n_agents, bool)
        and 2 <= n_agents <= params.n_c
    ):
        raise ValueError(
            f"n_agents = {n_agents} is too small for the topological model's n_c = "
            f"{params.n_c} neighbours (needs n_agents >= {params.n_c + 1}); "
            f"pass n_c <= {int(n_agents) - 1}"
        )


def check_int(value: object, name: str, low: int, high: int) -> int:
    """Return value as int, or raise ValueError naming it unless it is an int in [low, high]."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if not low <= int(value) <= high:
        raise ValueError(f"{name} must be in [{low}, {high}], got {value}")
    return int(value)


def _check_bool(value: object, name: str) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be a bool, got {value!r}")
    return bool(value)


def make_settings(
    model: str = "metric",
    *,
    params: FlockParams | None = None,
    per_agent: bool = False,
    reward_n: int = 1,
    n_max: int | None = None,
    border: str = "none",
    check_collision: bool = True,
    check_breakup: bool = True,
    termination_reward: float | None = None,
    **overrides: Any,
) -> EnvSettings:
    """Validate the env arguments and build the model parameters.

    Args:
        model: "metric" or "topological".
        params: Optional full parameter object of the model; None means the
            paper's defaults (Table 1 or Table 5).
        per_agent: Per-agent weights J^(i) instead of one shared J.
        reward_n: Rank n of the reward gamma_t(n), 1 <= reward_n <= N - 1.
        n_max: Ranks n = 1..n_max reported in info["gamma"], 1 <= n_max <= N - 1;
            None means min(10, N - 1) (`observation.default_n_max`), so a small flock (n_agents = 2
            or 3) works without it.
        border: "none", "sphere" or "hanisch".
        check_collision: Terminate on a collision.
        check_breakup: Terminate on a breaking-up.
        termination_reward: Reward of a terminated step; None means
            -float(params.n_samples) (-80 by default), which keeps the return of
            every terminated episode below that of every completed one.
        **overrides: Model parameters to change (`params.replace(**overrides)`),
            e.g. n_agents=50, eta=1.5, R0=1.2, n_c=7, breakup_radius=15.0.

    Returns:
        The validated EnvSettings.

    Raises:
        TypeError: An unknown keyword (neither an env argument nor a parameter).
        ValueError: A bad value; the message names it.
    """
    if model not in MODELS:
        raise ValueError(f"model must be one of {sorted(MODELS)}, got {model!r}")
    cls = MODELS[model]
    if params is None:
        params = cls()
    elif type(params) is not cls:
        raise ValueError(f"params must be a {cls.__name__} for model={model!r}, got {type(params)}")
    if overrides:
        names = {f for f in params.__dataclass_fields__ if params.__dataclass_fields__[f].init}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise TypeError(
                f"unknown keyword argument(s) {unknown}: neither an env argument "
                f"{list(ENV_KWARGS)} nor a {cls.__name__} field {sorted(names)}"
            )
        _check_small_flock(params, overrides)
        params = params.replace(**overrides)
    assert isinstance(params, MetricParams | TopologicalParams)
    n_agents = params.n_agents
    reward_n = _check_rank(reward_n, "reward_n", n_agents)
    n_max = default_n_max(n_agents) if n_max is None else n_max
    n_max = _check_rank(n_max, "n_max", n_agents)
    if not isinstance(border, str) or border not in measures.BORDERS:
        raise ValueError(f"border must be one of {measures.BORDERS}, got {border!r}")
    if termination_reward is None:
        termination_reward = -float(params.n_samples)
    if isinstance(termination_reward, bool) or not isinstance(
        termination_reward, int | float | np.integer | np.floating
    ):
        raise ValueError(f"termination_reward must be a number, got {termination_reward!r}")
    if not math.isfinite(float(termination_reward)):
        raise ValueError(f"termination_reward must be finite, got {termination_reward!r}")
    return EnvSettings(
        params=params,
        per_agent=_check_bool(per_agent, "per_agent"),
        reward_n=reward_n,
        n_max=n_max,
        border=border,
        check_collision=_check_bool(check_collision, "check_collision"),
        check_breakup=_check_bool(check_breakup, "check_breakup"),
        termination_reward=float(termination_reward),
    )


def check_action(action: npt.ArrayLike, shape: tuple[int, ...], name: str = "action") -> FloatArray:
    """Validate an action and clip it to the Box [0, 1].

    Args:
        action: The weights J, array-like of the given shape.
        shape: The expected shape, e.g. (3,), (N, 3) or (B, 3).
        name: What to call it in error messages.

    Returns:
        float64 copy of the action clipped to [0, 1].

    Raises:
        ValueError: Not numeric, wrong shape, or NaN/inf entries (named by index).
    """
    try:
        a = np.array(action, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be numeric array-like of shape {shape}: {err}") from None
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    bad = ~np.isfinite(a)
    if bad.any():
        where = [tuple(int(i) for i in ix) for ix in np.argwhere(bad)[:5]]
        raise ValueError(
            f"{name} contains NaN or inf ({int(bad.sum())} entries, first at {where}); "
            "weights must be finite"
        )
    # Values outside the Box are clipped (documented in the model card): only the
    # ratios of J matter, and negative weights are outside the model.
    return np.clip(a, 0.0, 1.0)


def parse_heading(
    options: Mapping[str, Any] | None, n: int, allowed: Sequence[str] = ()
) -> FloatArray | None:
    """The "heading" reset option as (n, 3) unit vectors, or None.

    Args:
        options: The `options` of reset (None or a dict).
        n: Number of flocks being reset.
        allowed: Further option keys the caller handles itself.

    Returns:
        None (a random heading per flock) or an (n, 3) float array.

    Raises:
        ValueError: Unknown option keys, or a heading that is not (3,)/(n, 3),
            not finite, or zero.
    """
    if options is None:
        return None
    if not isinstance(options, Mapping):
        raise ValueError(f"options must be a dict or None, got {type(options)}")
    unknown = sorted(set(options) - {"heading", *allowed})
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; known: ['heading', *{list(allowed)}]")
    heading = options.get("heading")
    if heading is None:
        return None
    try:
        h = np.array(heading, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"options['heading'] must be 3 numbers: {err}") from None
    if h.shape == (3,):
        h = np.broadcast_to(h, (n, 3)).copy()
    if h.shape != (n, 3):
        raise ValueError(f"options['heading'] must have shape (3,) or ({n}, 3), got {h.shape}")
    norms = np.linalg.norm(h, axis=1)
    if not np.all(np.isfinite(h)) or np.any(norms == 0):
        raise ValueError(f"options['heading'] must be finite and non-zero, got {heading!r}")
    return h / norms[:, None]
