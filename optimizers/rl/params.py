"""The hyperparameters of the stable-baselines3 policy searches, a frozen dataclass."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from optimizers.common.params import Params
from optimizers.common.validation import check_float, check_int

__all__ = ["SB3Params", "SharedPolicyParams"]


@dataclass(frozen=True)
class SB3Params(Params):
    """Hyperparameters of `SB3PolicySearch` (PPO and SAC).

    Attributes:
        n_envs: Training envs stepped together (an SB3 DummyVecEnv) (2).
        eval_episodes: Deterministic evaluation episodes that give x (4).
        checkpoint_episodes: Episodes between checkpoints (for --resume) (32).
        learning_rate: The SB3 optimiser's learning rate (3e-4).
        net_arch: Hidden layer sizes of the policy (and value/critic) networks ((64, 64)).
        algo_kwargs: Further keyword arguments of the SB3 algorithm (e.g.
            {"n_steps": 160} for PPO, {"buffer_size": 10000} for SAC).
    """

    n_envs: int = 2
    eval_episodes: int = 4
    checkpoint_episodes: int = 32
    learning_rate: float = 3e-4
    net_arch: tuple[int, ...] | list[int] = (64, 64)
    algo_kwargs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._set("n_envs", check_int("n_envs", self.n_envs))
        self._set("eval_episodes", check_int("eval_episodes", self.eval_episodes))
        self._set("checkpoint_episodes", check_int("checkpoint_episodes", self.checkpoint_episodes))
        lr = check_float("learning_rate", self.learning_rate, 0.0, low_open=True)
        self._set("learning_rate", lr)
        self._set("net_arch", tuple(check_int("net_arch[i]", int(h)) for h in self.net_arch))
        self._set("algo_kwargs", _dict("algo_kwargs", self.algo_kwargs))


@dataclass(frozen=True)
class SharedPolicyParams(SB3Params):
    """`SB3Params` plus the shared per-agent policy's own arguments.

    Attributes:
        policy_kwargs: Further SharedAgentPolicy arguments, e.g.
            {"action_bias_init": [0.19, 0.895, 0.999], "log_std_init": -2.0}.
    """

    policy_kwargs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        super().__post_init__()
        self._set("policy_kwargs", _dict("policy_kwargs", self.policy_kwargs))
        if "policy_kwargs" in self.algo_kwargs:
            # The shared policy's arguments have their own hyperparameter.
            raise ValueError("give the policy's arguments as policy_kwargs, not in algo_kwargs")


def _dict(name: str, value: Any) -> dict[str, Any]:
    """A copy of a dict argument (None -> {}); ValueError for anything else."""
    if value is not None and not isinstance(value, dict):
        raise ValueError(f"{name} must be a dict, got {value!r}")
    return dict(value or {})
