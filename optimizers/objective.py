"""Old path of `optimizers.evaluation.objective` (moved; kept for code that imports it)."""

from optimizers.evaluation.objective import FlockObjective, WeightStats, env_settings

__all__ = ["FlockObjective", "WeightStats", "env_settings"]
