"""The constant-J optimum J*, its held-out seeds, and flying a controller on them.

J* and the held-out stream are those of docs/COMPARISON.md's "Does an
agent-dependent field pay?" (examples/benchmark_field_pays.py, whose
`J_STAR` and `HELDOUT_SEED` these are; tests check that they agree): J* =
(0.255, 0.763, 1), the best constant J of the metric comparison, scaled to a
largest weight of 0.98 (only ratios matter, SPEC section 2), and the trials
`heldout_seeds(2_000_003, M)` (a stream no search or training uses). So a
controller's held-out numbers pair trial by trial with J*'s there.

A trial is sub-env t of one vector env reset with seed seeds[t], the same
initial flock as `FlockObjective.evaluate` draws for that seed, and events
do not end it (check_collision = check_breakup = False): it flies its full
8 s and its collisions and break-ups are recorded, as in the held-out
evaluations of every optimiser. Its gamma(n) is the mean over its T samples
of the env's gamma_t(n) (a dropped sample filled as the env's reward does;
with no dropped sample this is exactly the objective's per-trial gamma).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.common.seeds import heldout_seeds

__all__ = ["HELDOUT_SEED", "J_STAR", "Flight", "constant_controller", "fly", "paired_test"]

#: The constant-J optimum of docs/COMPARISON.md (examples/benchmark_field_pays.py).
J_STAR: tuple[float, float, float] = (0.255 * 0.98, 0.763 * 0.98, 0.98)
#: Entropy of the held-out stream J* is evaluated on there.
HELDOUT_SEED = 2_000_003

Controller = Callable[[npt.NDArray[np.float32]], npt.ArrayLike]


def heldout_trial_seeds(trials: int) -> list[int]:
    """The first `trials` held-out seeds of J*'s stream, `heldout_seeds(HELDOUT_SEED, trials)`."""
    return heldout_seeds(HELDOUT_SEED, trials)


@dataclass(frozen=True)
class Flight:
    """M held-out trials flown by one controller.

    Attributes:
        seeds: (M,) the trial seeds.
        gamma: (M, n_max) per-trial gamma(n), the mean of the T samples' gamma_t(n).
        collided: (M,) some frame of the trial had a collision.
        broke_up: (M,) some frame had a breaking-up.
        actions: (T, M, *action_shape) float32, the weights set at each step,
            clipped to [0, 1] as the env clips them (None unless recorded).
        gamma_t: (T, M) gamma_t(reward_n) after each step (None unless recorded).
    """

    seeds: tuple[int, ...]
    gamma: npt.NDArray[np.float64]
    collided: npt.NDArray[np.bool_]
    broke_up: npt.NDArray[np.bool_]
    actions: npt.NDArray[np.float32] | None = None
    gamma_t: npt.NDArray[np.float64] | None = None

    def summary(self, n: int = 1) -> dict[str, float]:
        """Mean and standard error of gamma(n) over trials, FC and the break-up rate."""
        g = self.gamma[:, n - 1]
        sem = float(g.std(ddof=1) / math.sqrt(g.size)) if g.size > 1 else 0.0
        return {
            "gamma": float(g.mean()),
            "gamma_sem": sem,
            "fc": float(self.collided.mean()),
            "breakup": float(self.broke_up.mean()),
        }


def constant_controller(J: Sequence[float]) -> Controller:
    """A controller that holds J (K,) for every trial (broadcast to per-agent shapes)."""
    Jarr = np.asarray(J, dtype=np.float64)

    def act(obs: npt.NDArray[np.float32]) -> npt.NDArray[np.float64]:
        lead = obs.shape[:-1] if obs.ndim == 3 else obs.shape[:1]
        return np.broadcast_to(Jarr, (*lead, Jarr.size)).copy()

    return act


def fly(
    env_id: str,
    seeds: Sequence[int],
    controller: Controller,
    env_kwargs: dict[str, Any] | None = None,
    *,
    record: bool = False,
) -> Flight:
    """Fly the trials `seeds` with `controller` setting J every step (module docstring).

    Args:
        env_id: A registered flock id (shared or per agent).
        seeds: M trial seeds.
        controller: callable(raw observations (M, *obs_shape) float32) ->
            weights (M, *action_shape); clipped to [0, 1] here, as the env does.
        env_kwargs: Env / model keywords.
        record: Keep the weights of every step and the per-step gamma_t.

    Returns:
        The Flight.
    """
    import gymnasium as gym

    import flock_env  # noqa: F401  (registers the ids)

    seeds = [int(s) for s in seeds]
    venv = gym.make_vec(
        env_id,
        num_envs=len(seeds),
        vectorization_mode="vector_entry_point",
        check_collision=False,
        check_breakup=False,
        **dict(env_kwargs or {}),
    )
    rn = int(venv.settings.reward_n)
    obs, _ = venv.reset(seed=seeds)
    shape = (len(seeds), *venv.single_action_space.shape)
    gam: list[npt.NDArray[np.float64]] = []
    acts: list[npt.NDArray[np.float32]] = []
    coll = np.zeros(len(seeds), dtype=bool)
    brk = np.zeros(len(seeds), dtype=bool)
    while True:
        a = np.clip(np.asarray(controller(obs), dtype=np.float64).reshape(shape), 0.0, 1.0)
        if record:
            acts.append(a.astype(np.float32))
        obs, _r, term, trunc, info = venv.step(a)
        gam.append(np.asarray(info["gamma"], dtype=np.float64).copy())
        coll |= np.asarray(info["collided"], dtype=bool)
        brk |= np.asarray(info["broke_up"], dtype=bool)
        if np.all(term | trunc):
            break
    venv.close()
    G = np.stack(gam)  # (T, M, n_max)
    return Flight(
        seeds=tuple(seeds),
        gamma=G.mean(axis=0),
        collided=coll,
        broke_up=brk,
        actions=np.stack(acts) if record else None,
        gamma_t=G[:, :, rn - 1].copy() if record else None,
    )


def paired_test(a: Flight, ref: Flight, n: int = 1) -> dict[str, float]:
    """Paired comparison of flight a against ref on the same trials.

    gamma(n): mean difference, its standard error, the paired t-test and the
    Wilcoxon signed-rank p-values. Collisions and break-ups: the exact McNemar
    test (a two-sided binomial test on the discordant trials).

    Raises:
        ValueError: If the two flights were not flown on the same seeds.
    """
    from scipy import stats

    if a.seeds != ref.seeds:
        raise ValueError("a paired test needs both flights on the same trial seeds")
    g, r = a.gamma[:, n - 1], ref.gamma[:, n - 1]
    d = g - r
    m = d.size
    out = {
        "trials": float(m),
        "diff": float(d.mean()),
        "diff_sem": float(d.std(ddof=1) / math.sqrt(m)) if m > 1 else 0.0,
        "t_p": float(stats.ttest_rel(g, r).pvalue) if m > 1 and np.any(d != 0) else 1.0,
        "wilcoxon_p": float(stats.wilcoxon(g, r).pvalue) if np.any(d != 0) else 1.0,
    }
    for name, x, y in (("fc", a.collided, ref.collided), ("breakup", a.broke_up, ref.broke_up)):
        b, c = int(np.sum(x & ~y)), int(np.sum(~x & y))
        out[f"{name}_only_a"] = float(b)
        out[f"{name}_only_ref"] = float(c)
        out[f"{name}_mcnemar_p"] = float(stats.binomtest(b, b + c).pvalue) if b + c else 1.0
    return out
