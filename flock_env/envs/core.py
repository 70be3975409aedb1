"""The batched episode core of the Gymnasium envs: B flocks' state, clock and rewards.

`FlockEnv` is the B = 1 case of `FlockBatch` and `FlockVectorEnv` its B = num_envs
case, so the step logic exists once. The core owns only state (X, V, r0, the
clock, the last action, the running statistics of gamma) and the env settings;
the physics is `flock_env.dynamics` (through `flock_env.observation.fly_interval`,
the one place where an interval is simulated and its events judged, and
`warm_up`) and the measurements are `flock_env.measures`: one compiled
`measures.snapshot` per step (or reset, or both: the vector env's autoreset)
of the m flocks gives the reward's gamma and every feature of the observation,
which is then assembled from the stored values without measuring again.
Random numbers are drawn only at reset, each flock from its own
`numpy.random.Generator`, which the caller (the env) owns.

Shapes: B flocks (or m <= B selected flocks), N agents, K weights (3 metric,
4 topological). X, V (B, N, 3) in m and m per frame; r0 (B, N) in m.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from flock_env import measures
from flock_env.dynamics import initial_state
from flock_env.envs import features
from flock_env.envs.settings import EnvSettings, Params, check_int
from flock_env.measures import ISOTROPIC
from flock_env.observation import Flight, advance_interval, fly_interval, warm_up

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class StepResult:
    """Rewards and episode ends of the stepped flocks (m of them).

    Attributes:
        reward: (m,) float64, always finite.
        terminated: (m,) bool, an event that is checked happened during the step.
        truncated: (m,) bool, the episode reached its last step.
    """

    reward: FloatArray
    terminated: BoolArray
    truncated: BoolArray


class FlockBatch:
    """B independent flock episodes advanced together.

    Args:
        settings: The validated env settings.
        num_flocks: B >= 1.
        max_steps: Steps after which an episode is truncated (default params.n_samples).

    Attributes (all with leading dimension B; read them, do not write):
        X, V: (B, N, 3) positions in m and velocities in m per frame.
        r0: (B, N) separation radius base in m (topological), else None.
        steps: (B,) steps taken in the current episode.
        action: (B, K) or (B, N, K) the last (clipped) action; zeros after reset.
        gamma: (B, n_profile) gamma_t(n) of the current state with dropped samples
            filled (see `step`).
        dropped: (B, n_max) dropped samples of gamma_t(n) in the current episode.
        collided, broke_up: (B,) whether the event happened during the last step.
        min_nn: (B,) smallest nearest-neighbour distance in m over the last step's
            frames (of the initial state after reset).
        radius: (B,) largest flock radius in m over the last step's frames.
        polarization: (B,) polarisation of the current state.
        now: (B, 4) of the current state: min and mean nearest-neighbour distance
            in m, flock radius in m, mean speed in m per frame (the features).
        nn_dist: (B, N, k) distances in m of each agent's k nearest neighbours
            (per-agent observations only, else k = 0); nn_first: (B, N) the index
            of the nearest; count: (B, N) metric neighbours within R (i excluded).
    """

    def __init__(self, settings: EnvSettings, num_flocks: int, max_steps: int | None = None):
        p = settings.params
        self.settings = settings
        self.params: Params = p
        self.num_flocks = check_int(num_flocks, "num_envs", 1, 2**31)
        self.max_steps = (
            p.n_samples if max_steps is None else check_int(max_steps, "max_steps", 1, 2**62)
        )
        B, N = self.num_flocks, p.n_agents
        self.X: FloatArray = np.zeros((B, N, 3))
        self.V: FloatArray = np.zeros((B, N, 3))
        self.r0: FloatArray | None = np.zeros((B, N)) if settings.model == "topological" else None
        self.steps: IntArray = np.zeros(B, dtype=np.int64)
        self.action: FloatArray = np.zeros((B, *settings.action_shape))
        self.gamma: FloatArray = np.full((B, settings.n_profile), ISOTROPIC)
        self.dropped: IntArray = np.zeros((B, settings.n_max), dtype=np.int64)
        self.collided: BoolArray = np.zeros(B, dtype=bool)
        self.broke_up: BoolArray = np.zeros(B, dtype=bool)
        self.min_nn: FloatArray = np.zeros(B)
        self.radius: FloatArray = np.zeros(B)
        self.polarization: FloatArray = np.zeros(B)
        self.now: FloatArray = np.zeros((B, 4))
        # Per-agent features: neighbour distances, the nearest's index, metric count.
        self._n_neighbours = features.n_agent_neighbours(settings) if settings.per_agent else 0
        self._count_radius = features.agent_count_radius(settings) if settings.per_agent else None
        self.nn_dist: FloatArray = np.zeros((B, N, self._n_neighbours))
        self.nn_first: IntArray = np.zeros((B, N), dtype=np.int64)
        self.count: IntArray = np.zeros((B, N), dtype=np.int64)
        # Running sum and count of the valid gamma_t(n) samples of the episode.
        self._gamma_sum: FloatArray = np.zeros((B, settings.n_profile))
        self._gamma_count: IntArray = np.zeros((B, settings.n_profile), dtype=np.int64)

    def _sel(self, idx: npt.NDArray[np.intp]) -> npt.NDArray[np.intp] | slice:
        """idx, or a slice when it is every flock in order (views, no gathers)."""
        if idx.size == self.num_flocks and (idx.size == 1 or np.all(np.diff(idx) == 1)):
            return slice(None)
        return idx

    def _measure(self, k: npt.NDArray[np.intp] | slice) -> measures.Snapshot:
        """One compiled measurement (`measures.snapshot`) of the current state of the flocks k."""
        s = self.settings
        return measures.snapshot(
            self.X[k], self.V[k], s.n_profile, s.border,
            n_neighbours=self._n_neighbours, count_radius=self._count_radius, check=False,
        )  # fmt: skip

    def _store(self, k: npt.NDArray[np.intp] | slice, snap: measures.Snapshot) -> None:
        """Keep the features of a fresh measurement of the flocks k."""
        self.polarization[k] = snap.polarization
        self.now[k, 0] = snap.min_nn
        self.now[k, 1] = snap.mean_nn
        self.now[k, 2] = snap.radius
        self.now[k, 3] = snap.mean_speed
        if self._n_neighbours:
            self.nn_dist[k] = snap.nn_dist
            self.nn_first[k] = snap.nn_idx[..., 0]
            self.count[k] = snap.count

    # ------------------------------------------------------------------ reset

    def reset(
        self,
        idx: npt.NDArray[np.intp],
        rngs: Sequence[np.random.Generator],
        heading: FloatArray | None = None,
    ) -> None:
        """Start new episodes for the flocks idx.

        Flock idx[j] is drawn by `initial_state(params, 1, rngs[j], heading[j])`,
        so it depends only on its own generator (not on B or on the other flocks).

        Args:
            idx: (m,) flock indices, distinct.
            rngs: m generators, one per flock.
            heading: None or (m, 3) fixed initial headings.
        """
        self._draw(idx, rngs, heading)
        k = self._sel(idx)
        self._begin(k, self._measure(k))

    def _draw(
        self,
        idx: npt.NDArray[np.intp],
        rngs: Sequence[np.random.Generator],
        heading: FloatArray | None = None,
    ) -> None:
        """Draw the initial states of the flocks idx (not measured yet)."""
        p = self.params
        for j, k in enumerate(idx):
            h = None if heading is None else heading[j]
            state = initial_state(p, 1, rngs[j], heading=h)
            self.X[k] = state[0][0]
            self.V[k] = state[1][0]
            if self.r0 is not None:
                self.r0[k] = state[2][0]

    def _begin(self, k: npt.NDArray[np.intp] | slice, snap: measures.Snapshot) -> None:
        """Zero the episode records of the flocks k, whose initial state snap measured."""
        self.steps[k] = 0
        self.action[k] = 0.0
        self._gamma_sum[k] = 0.0
        self._gamma_count[k] = 0
        self.dropped[k] = 0
        self.collided[k] = False
        self.broke_up[k] = False
        self.min_nn[k] = snap.min_nn
        self.radius[k] = snap.radius
        self._store(k, snap)
        # The initial state is not one of the episode's samples: a dropped value
        # is shown as 1/3 and not counted.
        self.gamma[k] = measures.fill_dropped(snap.gamma)

    # ------------------------------------------------------------------ step

    def step(self, idx: npt.NDArray[np.intp], J: FloatArray) -> StepResult:
        """Advance the flocks idx by one step (params.sample_every frames) and score it.

        One `simulate` call covers all m flocks and one `measures.snapshot` call
        measures them. On the first step of an episode `params.warmup_frames`
        frames are flown first with the same J, unobserved
        (`flock_env.observation.warm_up`, as `run_observation` does).

        Reward: gamma_t(reward_n) of the state at the end of the step, measured with
        the settings' border method. A dropped sample (NaN, SPEC section 6) is
        replaced by the mean of the episode's earlier valid samples of that rank
        (1/3 if there is none) and counted in `dropped`. A terminated step gets
        `termination_reward` instead.

        Args:
            idx: (m,) flock indices, distinct.
            J: (m, K) or (m, N, K) checked weights in [0, 1].

        Returns:
            StepResult for the m flocks.
        """
        k = self._sel(idx)
        flight, snap = self._fly(k, J, measure=True)
        return self._score(k, J, flight, self._measure(k) if snap is None else snap)

    def step_and_reset(
        self,
        step_idx: npt.NDArray[np.intp],
        J: FloatArray,
        reset_idx: npt.NDArray[np.intp],
        rngs: Sequence[np.random.Generator],
    ) -> StepResult:
        """`step` the flocks step_idx and `reset` the flocks reset_idx, measured in one call.

        The vector env's step with autoreset: the stepped flocks are simulated
        by one `simulate` call, the reset ones drawn, and the end states of both
        measured by one `measures.snapshot` call (of all B flocks, without a
        gather, when the two cover the batch). The results are those of `step`
        followed by `reset`.

        Args:
            step_idx: (m,) flocks to step, ascending; may be empty.
            J: (m, K) or (m, N, K) their checked weights.
            reset_idx: (r,) flocks to reset, ascending, disjoint from step_idx.
            rngs: r generators, one per reset flock.

        Returns:
            StepResult for the m stepped flocks.
        """
        if reset_idx.size == 0:
            return self.step(step_idx, J)
        if step_idx.size == 0:
            self.reset(reset_idx, rngs)
            empty = np.zeros(0, dtype=bool)
            return StepResult(reward=np.zeros(0), terminated=empty, truncated=empty.copy())
        ks = self._sel(step_idx)
        flight = self._fly(ks, J, measure=False)[0]
        self._draw(reset_idx, rngs)
        both = np.union1d(step_idx, reset_idx).astype(np.intp)
        snap = self._measure(self._sel(both))
        # Rows of the two groups in the joint measurement (both is sorted).
        self._begin(reset_idx, snap.rows(np.searchsorted(both, reset_idx)))
        return self._score(ks, J, flight, snap.rows(np.searchsorted(both, step_idx)))

    def _fly(
        self, k: npt.NDArray[np.intp] | slice, J: FloatArray, measure: bool
    ) -> tuple[Flight, measures.Snapshot | None]:
        """Simulate one step of the flocks k (the warm-up first where an episode starts).

        With measure (and a border other than hanisch), the end state is measured
        inside the same compiled call (`observation.advance_interval`); else the
        Snapshot is None and the caller measures.
        """
        p, s = self.params, self.settings
        X, V = self.X[k], self.V[k]
        r0 = None if self.r0 is None else self.r0[k]
        if p.warmup_frames > 0:
            first = self.steps[k] == 0
            if first.any():
                X, V = X.copy(), V.copy()  # k may be a slice: do not write the state yet
                X[first], V[first] = warm_up(
                    X[first], V[first], J[first], p, None if r0 is None else r0[first]
                )
        snap = None
        if measure and s.border != "hanisch":
            iv = advance_interval(
                X, V, J, p, r0, n_max=s.n_profile, border=s.border,
                n_neighbours=self._n_neighbours, count_radius=self._count_radius,
            )  # fmt: skip
            flight, snap = iv, iv.measured
        else:
            flight = fly_interval(X, V, J, p, r0)
        self.X[k], self.V[k] = flight.X, flight.V
        return flight, snap

    def _score(
        self,
        k: npt.NDArray[np.intp] | slice,
        J: FloatArray,
        flight: Flight,
        snap: measures.Snapshot,
    ) -> StepResult:
        """Record the step of the flocks k (its flight, its end measured by snap) and score it."""
        s = self.settings
        self.steps[k] += 1
        self.action[k] = J
        self.collided[k] = flight.collided
        self.broke_up[k] = flight.broke_up
        self.min_nn[k] = flight.min_nn
        self.radius[k] = flight.radius
        self._store(k, snap)

        g = snap.gamma
        valid = np.isfinite(g)
        if valid.all():  # the common case: nothing dropped, nothing to fill
            filled = g
            self._gamma_sum[k] += g
            self._gamma_count[k] += 1
        else:
            count = self._gamma_count[k]
            running = np.divide(
                self._gamma_sum[k], count, out=np.full(g.shape, ISOTROPIC), where=count > 0
            )
            filled = np.where(valid, g, running)
            self._gamma_sum[k] += np.where(valid, g, 0.0)
            self._gamma_count[k] += valid
            self.dropped[k] += ~valid[:, : s.n_max]
        self.gamma[k] = filled

        terminated = (s.check_collision & flight.collided) | (s.check_breakup & flight.broke_up)
        reward = np.where(terminated, s.termination_reward, filled[:, s.reward_n - 1])
        truncated = self.steps[k] >= self.max_steps
        return StepResult(
            reward=reward.astype(np.float64),
            terminated=np.asarray(terminated, dtype=bool),
            truncated=np.asarray(truncated, dtype=bool),
        )

    # ------------------------------------------------------------------ reports

    def infos(self, idx: npt.NDArray[np.intp]) -> dict[str, np.ndarray]:
        """The info arrays of the flocks idx (fresh copies, leading dimension m).

        Keys: "gamma" (m, n_max) gamma_t(n) at the end of the last step (dropped
        samples filled as in `step`, so never NaN); "collided", "broke_up" (m,)
        bool, the event happened during the last step (by the rule
        params.event_check, see `advance_interval`); "min_nn_distance" (m,) the
        smallest nearest-neighbour distance in m over the last step's frames
        (with "every-frame", collided iff < BL); "flock_radius" (m,) the largest
        flock radius in m over the last step's frames (broke_up iff > R_break); "polarization" (m,);
        "dropped" (m, n_max) int64, dropped samples of gamma_t(n) so far in the
        episode. After reset they describe the initial state.
        """
        n_max = self.settings.n_max  # <= n_profile, see EnvSettings.n_profile
        return {
            "gamma": self.gamma[idx, :n_max].copy(),
            "collided": self.collided[idx].copy(),
            "broke_up": self.broke_up[idx].copy(),
            "min_nn_distance": self.min_nn[idx].copy(),
            "flock_radius": self.radius[idx].copy(),
            "polarization": self.polarization[idx].copy(),
            "dropped": self.dropped[idx].copy(),
        }

    def observations(self, idx: npt.NDArray[np.intp]) -> npt.NDArray[np.float32]:
        """Fresh float32 observations of the flocks idx: (m, 12 + K) or (m, N, 11 + n_nn).

        See `flock_env.envs.features` for the entries and their bounds.
        """
        s = self.settings
        k = self._sel(idx)
        if s.per_agent:
            r0 = None if self.r0 is None else self.r0[k]
            return features.agent_features(
                s, self.X[k], self.V[k], r0, self.nn_dist[k], self.nn_first[k], self.count[k]
            )
        return features.shared_features(
            s, self.gamma[k], self.polarization[k], self.now[k], self.steps[k], self.action[k]
        )

    def state(self, k: int) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """Copies of flock k's (X (N, 3), V (N, 3), r0 (N,) or None)."""
        r0 = None if self.r0 is None else self.r0[k].copy()
        return self.X[k].copy(), self.V[k].copy(), r0
