"""Gymnasium environments of the flock: Flock-Metric-v0, Flock-Topological-v0 and per-agent ids.

`import flock_env` registers the ids (`flock_env.envs.registration`). The env
classes are imported lazily, so that registering does not load the simulation:

    FlockEnv        the single env (flock_env.envs.flock_env)
    FlockVectorEnv  the native vector env (flock_env.envs.vector)
    FlockRenderer, save_gif, record_gif  rendering (flock_env.envs.render)
"""

from __future__ import annotations

import importlib
from typing import Any

from flock_env.envs.registration import ENV_IDS, register_envs

_LAZY = {
    "FlockEnv": "flock_env.envs.flock_env",
    "FlockVectorEnv": "flock_env.envs.vector",
    "FlockRenderer": "flock_env.envs.render",
    "save_gif": "flock_env.envs.render",
    "record_gif": "flock_env.envs.render",
}

__all__ = [
    "ENV_IDS",
    "FlockEnv",
    "FlockRenderer",
    "FlockVectorEnv",
    "record_gif",
    "register_envs",
    "save_gif",
]


def __getattr__(name: str) -> Any:
    """Import the env classes on first use."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
