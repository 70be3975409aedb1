"""flock-opt's flock: the 3D BOIDS of Makiguchi & Inoue as a batched simulation and Gymnasium envs.

Importing the package registers the environment ids (see `flock_env.envs`).
"""

from flock_env.envs.registration import register_envs as _register_envs
from flock_env.params import FlockParams, MetricParams, TopologicalParams

__all__ = ["FlockParams", "MetricParams", "TopologicalParams"]
__version__ = "0.1.0"

_register_envs()
