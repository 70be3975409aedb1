"""The settings of a registered flock env, as the objective and the run library read them."""

from __future__ import annotations

import inspect
from typing import Any

__all__ = ["env_settings"]


def env_settings(env_id: str, **env_kwargs: Any) -> Any:
    """The validated settings (`flock_env.envs.settings.EnvSettings`) of a registered env.

    Args:
        env_id: A registered gymnasium id, e.g. "Flock-Metric-v0".
        **env_kwargs: Overrides of the spec's kwargs (env arguments or model
            parameters such as n_agents=50).

    Returns:
        The EnvSettings (params, per_agent, reward_n, n_max, border, ...).

    Raises:
        ValueError: If the id is not registered or not a flock env (the message
            lists the flock ids).
        TypeError: On an unknown keyword.
    """
    import gymnasium as gym

    from flock_env.envs.registration import register_envs
    from flock_env.envs.settings import make_settings

    register_envs()  # idempotent; `import flock_env` does it too

    from flock_env.envs.registration import ENTRY_POINT

    known = sorted(k for k, v in gym.registry.items() if v.entry_point == ENTRY_POINT)
    try:
        spec = gym.spec(env_id)
    except gym.error.Error as exc:
        raise ValueError(f"unknown env id {env_id!r}; registered flock envs: {known}") from exc
    if spec.entry_point != ENTRY_POINT:
        # Another env (CartPole-v1, ...) has none of the flock's kwargs: building
        # the default flock under its label would simulate something else.
        raise ValueError(f"{env_id!r} is not a flock env; choose one of {known}")
    kwargs = {**dict(spec.kwargs), **env_kwargs}
    kwargs.pop("render_mode", None)
    try:
        return make_settings(**kwargs)
    except ValueError as exc:
        n_agents = env_kwargs.get("n_agents")
        if str(exc).startswith("n_max") and "n_max" not in env_kwargs and n_agents is not None:
            # The user set n_agents, not n_max (a default): name what they set.
            default = inspect.signature(make_settings).parameters["n_max"].default
            raise ValueError(
                f"n_agents = {n_agents} is too small for n_max = {default} (the env's "
                f"default largest neighbour rank, which needs n_agents >= n_max + 1); "
                f"also pass n_max <= {int(n_agents) - 1} (--env-kwarg n_max=...)"
            ) from exc
        raise
