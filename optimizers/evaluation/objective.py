"""The flock objective: a batch of candidate weights x trials in one batched simulation.

`FlockObjective(env_id)` reads the registered env's keyword arguments
(`gymnasium.spec(env_id).kwargs`, plus any overrides) through the envs' own
`make_settings`, so the model, its parameters, the border method and the
reward's neighbour rank are exactly the env's. It does not step a Gymnasium
vector env; it calls `flock_env.observation.run_observation` (through a
backend, `optimizers.evaluation.backends`) with all n x trials flocks as one batch.
Both go through `flock_env.observation.advance_interval` and the one kernel
of `flock_env.dynamics`, and every flock is simulated independently of the
others, so the result of a trial equals the env's:

    env.reset(seed=s), then 80 steps holding the action J constant
    (with the env's termination on events switched off)

gives the same per-sample gamma_t, the same collision and breaking-up flags,
as trial seed s of `evaluate` (tests/optimizers/test_objective.py checks it
against `gymnasium.make_vec(env_id, ...)`). In particular the initial state of
trial t is `initial_state(params, 1, np.random.default_rng(seeds[t]))`, which
is what `reset(seed=seeds[t])` draws (gymnasium seeds `np_random` with
`Generator(PCG64(SeedSequence(seed)))`, which is `default_rng(seed)`).

Fitness (maximised): the mean over trials of the trial's gamma(n_r), n_r the
env's `reward_n` (1 by default, as in the paper), each trial's gamma being the
mean of its valid samples. A trial whose samples were all dropped (M irregular
at every sample, SPEC section 6) has no measurable anisotropy: its gamma is set
to 1/3, the isotropic value, so the fitness is always finite. A candidate is
feasible iff none of its trials collided or broke up (SPEC section 8).

Candidates are the weights J in [0.001, 0.999]^K (SPEC section 8), K = 3
(metric) or 4 (topological); for the per-agent envs a candidate is the
flattened (N, K) matrix J^(i) (row i = agent i), d = N K.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.common.base import GENE_LOWER, GENE_UPPER
from optimizers.common.types import EvalResult
from optimizers.common.validation import check_int, is_int
from optimizers.evaluation.backends import Backend, BatchOutcome, BatchTask, make_backend
from optimizers.evaluation.batch import tile_trials, trial_states
from optimizers.evaluation.envspec import env_settings
from optimizers.evaluation.plain_callable import PlainCallable
from optimizers.evaluation.stats import dropped_as_isotropic
from optimizers.evaluation.weight_stats import WeightStats, weight_stats

__all__ = ["FlockObjective", "WeightStats", "env_settings"]


class FlockObjective(PlainCallable):
    """The Objective (optimizers.common.types) of a registered flock env, to be MAXIMISED.

    Args:
        env_id: Registered env id ("Flock-Metric-v0", "Flock-Topological-v0",
            "Flock-Metric-PerAgent-v0", "Flock-Topological-PerAgent-v0").
        trials: Trials per evaluation (the driver passes this many seeds).
        n_max: Largest neighbour rank n of the per-n statistics (default
            min(10, N - 1)).
        border: Border method of gamma; None uses the env's (normally "none").
        backend: "local", "process", "ray", or a Backend object.
        workers: Worker processes ("process", default 2) or chunks per batch
            ("ray", default the cluster's CPU count).
        address: Ray address ("ray"; None starts a local Ray).
        stop_at_event: If True, `evaluate` ends each trial at the end of the
            interval (0.1 s) of its first collision or breaking-up, as an env
            episode ends, instead of flying the whole observation. A feasible
            candidate's result is the same either way, and so are every
            candidate's feasibility and violated trials (what every optimiser
            here reads); an infeasible one's fitness becomes the mean over the
            samples before its events, and a trial keeps only its first event.
            The search's episodes cost less (docs/MODEL.md "Episodes of a
            search"). `simulate` and `evaluate_weights` always fly the whole
            observation. Default False.
        **env_kwargs: Overrides of the env's kwargs, e.g. n_agents=30 or
            warmup_frames=400 (the same keywords `gymnasium.make` takes).

    Attributes:
        dim, lower, upper: Candidate dimension and bounds (0.001, 0.999).
        params: The model parameters (the env's).
        episodes: Episodes simulated so far by this object.
        evaluations: Candidate evaluations so far.
    """

    def __init__(
        self,
        env_id: str,
        trials: int = 8,
        n_max: int | None = None,
        border: str | None = None,
        backend: str | Backend = "local",
        *,
        workers: int | None = None,
        address: str | None = None,
        stop_at_event: bool = False,
        **env_kwargs: Any,
    ) -> None:
        check_int("trials", trials, 1)
        if not isinstance(stop_at_event, bool):
            raise ValueError(f"stop_at_event must be True or False, got {stop_at_event!r}")
        self.stop_at_event = stop_at_event
        self.env_id = env_id
        self.env_kwargs = dict(env_kwargs)
        self.settings = env_settings(env_id, **env_kwargs)
        self.params = self.settings.params
        n_agents = self.params.n_agents
        if n_max is None:  # the default: 10, as far as the flock has neighbours
            n_max = min(10, n_agents - 1)
        if not is_int(n_max):
            raise ValueError(f"n_max must be an integer, got {n_max!r}")
        if not 1 <= n_max <= n_agents - 1:
            # Name what the user set: usually n_agents, n_max being a default.
            raise ValueError(
                f"n_agents = {n_agents} is too small for n_max = {n_max} (the largest "
                f"neighbour rank measured needs n_agents >= n_max + 1); raise n_agents "
                f"or lower n_max (flock-opt evaluate --nmax)"
            )
        from flock_env import measures

        self.border = self.settings.border if border is None else border
        if self.border not in measures.BORDERS:
            raise ValueError(f"border must be one of {measures.BORDERS}, got {border!r}")
        self.reward_n = int(self.settings.reward_n)
        self.trials = int(trials)
        self.n_max = int(n_max)
        self.n_weights = int(self.params.n_weights)
        self.weight_shape: tuple[int, ...] = (
            (n_agents, self.n_weights) if self.settings.per_agent else (self.n_weights,)
        )
        self.dim = int(np.prod(self.weight_shape))
        self.lower = np.full(self.dim, GENE_LOWER)
        self.upper = np.full(self.dim, GENE_UPPER)
        self.backend: Backend = (
            make_backend(backend, workers=workers, address=address)
            if isinstance(backend, str)
            else backend
        )
        self.episodes = 0
        self.evaluations = 0

    # ------------------------------------------------------------------ helpers

    def initial_states(self, seeds: Sequence[int]) -> tuple[npt.NDArray[np.float64], ...]:
        """The trials' initial states, one flock per seed (`evaluation.batch.trial_states`)."""
        return trial_states(self.params, seeds)

    def _weights(self, candidates: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Candidates (n, d) as weights (n, K) or (n, N, K); ValueError if malformed."""
        C = np.asarray(candidates, dtype=np.float64)
        if C.ndim == 1 and C.size == self.dim:
            C = C[None, :]
        if C.ndim != 2 or C.shape[1] != self.dim or C.shape[0] < 1:
            raise ValueError(f"candidates must have shape (n, {self.dim}), got {C.shape}")
        if not np.all(np.isfinite(C)):
            raise ValueError("candidates must be finite")
        if np.any(C < 0):
            raise ValueError("candidate weights must be >= 0")
        return C.reshape((C.shape[0], *self.weight_shape))

    def simulate(
        self,
        candidates: npt.ArrayLike,
        seeds: Sequence[int],
        *,
        n_max: int | None = None,
        keep_state: bool = False,
        stop_at_event: bool = False,
    ) -> BatchOutcome:
        """Simulate every candidate on every trial seed in one batch.

        Flock b = i * len(seeds) + t is candidate i on trial t.

        Args:
            candidates: (n, d) candidates.
            seeds: The trial seeds shared by all candidates.
            n_max: Largest rank of gamma(n) (default the objective's).
            keep_state: Keep the final states in the outcome.
            stop_at_event: End each flock at the interval of its first event
                (`BatchTask.stop_at_event`).

        Returns:
            The outcome of the n x trials flocks.
        """
        J = self._weights(candidates)
        seeds = list(seeds)
        if not seeds:
            raise ValueError("at least one trial seed is needed")
        Jb, tiled = tile_trials(J, self.initial_states(seeds))
        task = BatchTask(
            params=self.params,
            J=Jb,
            state=tiled,
            n_max=self.n_max if n_max is None else int(n_max),
            border=self.border,
            keep_state=keep_state,
            stop_at_event=stop_at_event,
        )
        out = self.backend.run(task)
        self.episodes += Jb.shape[0]
        return out

    # ------------------------------------------------------------------ Objective

    def evaluate(self, candidates: npt.ArrayLike, seeds: Sequence[int]) -> list[EvalResult]:
        """Evaluate (n, d) candidates on the trials `seeds` (common random numbers).

        Args:
            candidates: (n, d) weights inside [lower, upper].
            seeds: Trial seeds; trial t of every candidate starts from the state
                drawn from `np.random.default_rng(seeds[t])`.

        Returns:
            One EvalResult per candidate (fitness = mean over trials of the
            trial's gamma(reward_n), all-dropped trials counted as 1/3;
            feasible = no trial collided or broke up; episodes = trials).
        """
        seeds = [int(s) for s in seeds]
        # Only gamma(reward_n) is needed: measuring the higher ranks costs time.
        out = self.simulate(
            candidates, seeds, n_max=self.reward_n, stop_at_event=self.stop_at_event
        )
        m = len(seeds)
        g = out.gamma[:, self.reward_n - 1].reshape(-1, m)
        g = dropped_as_isotropic(g)
        coll = out.collided.reshape(-1, m)
        brk = out.broke_up.reshape(-1, m)
        results = [
            EvalResult(
                fitness=float(np.mean(g[i])),
                feasible=not bool(coll[i].any() or brk[i].any()),
                gammas=tuple(g[i].tolist()),
                collided=tuple(coll[i].tolist()),
                broke_up=tuple(brk[i].tolist()),
                seeds=tuple(seeds),
                episodes=m,
            )
            for i in range(g.shape[0])
        ]
        self.evaluations += len(results)
        return results

    def evaluate_weights(
        self,
        J: npt.ArrayLike,
        trials: int | None = None,
        seeds: Sequence[int] | None = None,
        n_max: int | None = None,
    ) -> WeightStats:
        """Full per-n statistics of one weight vector (`flock-opt evaluate`).

        Args:
            J: Weights (K,), (N, K) for per-agent envs, or the flat (d,) candidate.
                Only ratios matter; they are used as given (not clipped to the
                gene range) but must be >= 0.
            trials: Number of trials M (default len(seeds), else the objective's).
            seeds: Trial seeds (default: 0..M-1).
            n_max: Largest rank n (default the objective's).

        Returns:
            The WeightStats.
        """
        Jarr = np.asarray(J, dtype=np.float64)
        if Jarr.size != self.dim:
            raise ValueError(
                f"{self.env_id} needs {self.dim} weights (shape {self.weight_shape}), "
                f"got {Jarr.size}"
            )
        if seeds is None:
            seeds = list(range(int(trials) if trials is not None else self.trials))
        seeds = [int(s) for s in seeds]
        if trials is not None and len(seeds) != trials:
            raise ValueError(f"got {len(seeds)} seeds for trials={trials}")
        nm = self.n_max if n_max is None else int(n_max)
        if not 1 <= nm <= self.params.n_agents - 1:
            raise ValueError(f"n_max must be in [1, {self.params.n_agents - 1}], got {nm}")
        out = self.simulate(Jarr.reshape(1, -1), seeds, n_max=nm, keep_state=True)
        return weight_stats(out, Jarr.reshape(self.weight_shape), seeds, nm)

    def close(self) -> None:
        """Release the backend's workers."""
        self.backend.close()

    def __repr__(self) -> str:
        return (
            f"FlockObjective({self.env_id!r}, trials={self.trials}, n_max={self.n_max}, "
            f"border={self.border!r}, backend={self.backend.name!r}"
            + "".join(f", {k}={v!r}" for k, v in self.env_kwargs.items())
            + ")"
        )
