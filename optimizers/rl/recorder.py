"""History rows of an RL run: one per finished training episode and per evaluation episode.

Training rows: stage "search", phase "train", J = the episode's mean action,
fitness = its mean gamma_t(reward_n) from info["gamma"], feasible = no
collision or breaking-up, seeds = -1 (autoreset episodes are drawn from the
env's running generator). Evaluation rows: phase "eval", with their seed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.common.eval_result import EvalResult
from optimizers.evaluation.stats import dropped_as_isotropic

__all__ = ["EpisodeRecorder"]


class EpisodeRecorder:
    """Turns finished training episodes into history rows (and progress updates)."""

    def __init__(
        self,
        name: str,
        reward_n: int,
        rundir: Any,
        progress: Callable[[int], None] | None,
        steps_per_episode: int,
    ) -> None:
        self.name = name
        self.reward_n = reward_n
        self.rundir = rundir
        self.progress = progress
        self.T = steps_per_episode
        self.timesteps = 0  # training steps so far (for progress in budget episodes)
        self.evals = 0  # evaluation episodes recorded
        self.rows = 0  # training rows recorded
        self.episodes = 0
        self._acc: dict[int, dict[str, Any]] = {}
        self._wall0 = 0.0
        self._t0 = 0.0

    def restore(self, train_rows: int) -> None:
        """Keep the first `train_rows` training rows of history.csv, drop the rest."""
        self._t0 = time.perf_counter()
        if self.rundir is None:
            return
        rows = self.rundir.read_history()
        kept = [r for r in rows if r.stage == "search" and r.phase == "train"][:train_rows]
        if len(kept) != len(rows):
            self.rundir.rewrite_history(kept)
        self.rows = len(kept)
        self.episodes = kept[-1].episodes if kept else 0
        self._wall0 = kept[-1].wall_seconds if kept else 0.0

    def _wall(self) -> float:
        return self._wall0 + time.perf_counter() - self._t0

    def _write(
        self, phase: str, ask: int, x: npt.NDArray[np.float64], gamma: float,
        collided: bool, broke_up: bool, seed: int,
    ) -> None:  # fmt: skip
        self.episodes += 1
        if self.rundir is None:
            return
        from optimizers.runs.rundir import HistoryRow

        g = float(dropped_as_isotropic(gamma))
        res = EvalResult(
            fitness=g,
            feasible=not (collided or broke_up),
            gammas=(g,),
            collided=(collided,),
            broke_up=(broke_up,),
            seeds=(seed,),
            episodes=1,
        )
        row = HistoryRow(
            optimizer=self.name,
            stage="search",
            ask=ask,
            index=0,
            generation=0,
            phase=phase,
            x=np.asarray(x, dtype=np.float64),
            result=res,
            episodes=self.episodes,
            wall_seconds=self._wall(),
        )
        self.rundir.append_history([row])

    def record_eval(
        self, e: int, x: npt.NDArray[np.float64], gamma: float,
        collided: bool, broke_up: bool, seed: int,
    ) -> None:  # fmt: skip
        """Record evaluation episode e."""
        self._write("eval", self.rows + e, x, gamma, collided, broke_up, seed)
        if self.progress is not None:
            self.evals = e + 1
            self.progress(self.budget_episodes())

    def budget_episodes(self) -> int:
        """Episodes spent so far in the budget currency (training steps / T + evaluations).

        Not the number of training episodes: those that end early on a
        collision are shorter than T steps.
        """
        return math.ceil(self.timesteps / self.T) + self.evals

    def callback(self) -> Any:
        """An SB3 callback that records every finished training episode."""
        from stable_baselines3.common.callbacks import BaseCallback

        rec = self

        class _Cb(BaseCallback):
            def _on_step(self) -> bool:
                loc = self.locals
                actions = loc.get("clipped_actions", loc.get("actions"))
                infos, dones = loc["infos"], loc["dones"]
                space = self.training_env.action_space
                acts = np.clip(
                    np.asarray(actions, dtype=np.float64).reshape(len(infos), -1),
                    np.asarray(space.low, dtype=np.float64).reshape(-1),
                    np.asarray(space.high, dtype=np.float64).reshape(-1),
                )
                n = rec.reward_n
                for i, info in enumerate(infos):
                    a = rec._acc.setdefault(i, {"sum": 0.0, "n": 0, "g": 0.0, "c": 0, "b": 0})
                    a["sum"] = a["sum"] + acts[i]
                    a["n"] += 1
                    a["g"] += float(np.asarray(info["gamma"])[n - 1])
                    a["c"] |= bool(info["collided"])
                    a["b"] |= bool(info["broke_up"])
                    if dones[i]:
                        rec._write(
                            "train", rec.rows, a["sum"] / a["n"], a["g"] / a["n"],
                            bool(a["c"]), bool(a["b"]), -1,
                        )  # fmt: skip
                        rec.rows += 1
                        rec._acc.pop(i)
                        rec.timesteps = int(self.num_timesteps)
                        if rec.progress is not None:
                            rec.progress(rec.budget_episodes())
                return True

        return _Cb()
