"""`ControllerConfig`: one training run of a closed-loop controller, validated.

Its JSON form (`to_json`) is what a run directory's state.json stores and
what a resumed run is checked against (`optimizers.rl.controller.train`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from optimizers.common.validation import check_int
from optimizers.rl.controller import algos
from optimizers.rl.controller.heldout import J_STAR

__all__ = ["STARTS", "ControllerConfig"]


#: The starting actions of `ControllerConfig.start`.
STARTS: dict[str, tuple[float, ...]] = {"jstar": J_STAR, "centre": (0.5, 0.5, 0.5)}


@dataclass(frozen=True)
class ControllerConfig:
    """One training run of a controller.

    Attributes:
        algo: "ppo" (shared J), "ppo-agent" (per agent, SharedAgentPolicy) or "sac".
        total_steps: Env steps of training (the budget; whole rollouts).
        eval_every: Env steps between held-out evaluations (rounded up to whole
            rollouts of n_envs x n_steps for PPO, n_envs for SAC).
        out: Run directory.
        seed: Seed of the learner and of the training envs.
        n_envs: Training flocks stepped together.
        heldout_trials: M, the first M held-out seeds of J*'s stream.
        torch_threads: torch.set_num_threads (1 is fastest on a shared 2-core machine).
        env_kwargs: Env / model keywords (tests use small flocks).
        start: Where the deterministic action starts: "jstar" (the constant
            optimum J*, the default: does reacting beat the best constant?) or
            "centre" (0.5 for every weight, the box's centre: the control that
            uses no prior knowledge of J*).
    """

    algo: str = "ppo"
    total_steps: int = 300_000
    eval_every: int = 25_600
    out: Path = Path("runs/rl-controller")
    seed: int = 0
    n_envs: int = 16
    heldout_trials: int = 128
    torch_threads: int = 1
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    start: str = "jstar"

    def __post_init__(self) -> None:
        """Validate the fields (clear errors, no silent defaults)."""
        if self.algo not in algos.ALGOS:
            raise ValueError(f"algo must be one of {algos.ALGOS}, got {self.algo!r}")
        for name in ("total_steps", "eval_every", "n_envs", "heldout_trials", "torch_threads"):
            check_int(name, getattr(self, name), 1)
        check_int("seed", self.seed, 0)
        if self.start not in STARTS:
            raise ValueError(f"start must be one of {tuple(STARTS)}, got {self.start!r}")

    @property
    def j_start(self) -> tuple[float, ...]:
        """(K,) the weights the untrained policy's deterministic action gives."""
        return STARTS[self.start]

    @property
    def env_id(self) -> str:
        """The training and evaluation env id of the algo."""
        return algos.ENV_IDS[self.algo]

    def rollout_steps(self) -> int:
        """Env steps of one `learn` granule: PPO n_steps x n_envs, SAC n_envs."""
        hp = algos.hyperparameters(self.algo, self.n_envs)
        return int(hp.get("n_steps", 1)) * self.n_envs if self.algo != "sac" else self.n_envs

    def to_json(self) -> dict[str, Any]:
        """JSON-able fields."""
        d = asdict(self)
        d["out"] = str(self.out)
        d["env_kwargs"] = dict(self.env_kwargs)
        return d
