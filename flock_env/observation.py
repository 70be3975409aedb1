"""Whole observations of B flocks: gamma samples, events and the frames they happened at.

An observation (SPEC section 1) is `params.n_samples` intervals of
`params.sample_every` frames (80 x 20 = 1600 frames, 8 s) after
`params.warmup_frames` unobserved frames. At the end of each interval the flock
is measured: gamma_t(n) for n = 1..n_max (`flock_env.measures`). By default the
flock keeps flying after a collision or a breaking-up, so that the frequency of
collisions FC and gamma of colliding J can both be measured (Table 3 of the
paper). With `stop_at_event=True` each flock instead stops at the end of the
interval in which its first event happened, as an env episode ends (the
search's evaluations, docs/MODEL.md "Episodes of a search"): the other flocks
of the batch fly on, each with the same numbers as in a batch without it.

`_judge` is the one place where an interval's events are judged (`fly_interval`
simulates an interval and judges it; `advance_interval` also measures the
interval's end, inside the kernel's call except for the hanisch border), and
`warm_up` the one place of the warm-up. The observation driver here and the
Gymnasium envs all call them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numba import njit

from flock_env import measures
from flock_env.dynamics import FrameRun, initial_state, simulate, simulate_measured
from flock_env.measures import Border
from flock_env.params import FlockParams, TopologicalParams

Array = npt.NDArray[np.float64]

__all__ = [
    "Flight",
    "Interval",
    "Observation",
    "advance_interval",
    "fly_interval",
    "run_observation",
    "warm_up",
]


@dataclass(frozen=True)
class Flight:
    """One simulated interval of B flocks and its events, not yet measured.

    Attributes:
        X: (B, N, 3) positions in m at the end of the interval.
        V: (B, N, 3) velocities in m per frame at the end of the interval.
        collided: (B,) a collision was found (SPEC section 5): with
            `event_check="every-frame"` some frame of the interval had a pair
            closer than BL; with "samples" the interval's last frame had.
        broke_up: (B,) likewise, an agent farther than R_break from the centre.
        collision_frame: (B,) the frame of the collision counted from the
            interval's start (1..n_frames): the first such frame ("every-frame")
            or the last frame ("samples"); -1 where none.
        breakup_frame: (B,) likewise for breaking-up.
        min_nn: (B,) smallest nearest-neighbour distance in m over all the
            interval's frames (whatever `event_check` is: a measurement, not the event).
        radius: (B,) largest flock radius in m over all the interval's frames.
    """

    X: Array
    V: Array
    collided: npt.NDArray[np.bool_]
    broke_up: npt.NDArray[np.bool_]
    collision_frame: npt.NDArray[np.int64]
    breakup_frame: npt.NDArray[np.int64]
    min_nn: Array
    radius: Array


@dataclass(frozen=True)
class Interval(Flight):
    """One simulated and measured interval of B flocks: a Flight and its end state measured.

    Attributes:
        gamma: (B, n_max) gamma_t(n), n = 1..n_max, at the end; NaN where dropped.
        measured: Everything measured on the final state in the same compiled
            call as gamma (`flock_env.measures.Snapshot`; gamma is its gamma).
    """

    gamma: Array
    measured: measures.Snapshot


DEFAULT_N_MAX: int = 10
"""gamma_t(n) is measured for n = 1..10 by default (fewer if the flock has fewer others)."""


def default_n_max(n_agents: int) -> int:
    """min(DEFAULT_N_MAX, N - 1): the default largest rank, possible for every N >= 2."""
    return min(DEFAULT_N_MAX, n_agents - 1)


def warm_up(
    X: Array, V: Array, J: npt.ArrayLike, params: FlockParams, r0: Array | None = None
) -> tuple[Array, Array]:
    """Fly the `params.warmup_frames` unobserved frames before an observation's first interval.

    The one warm-up rule (SPEC section 1): the observation driver and the envs'
    first step of an episode call it, with the weights J of that observation or
    step; nothing is measured and no event counts during the warm-up.

    Args:
        X: (B, N, 3) positions in m.
        V: (B, N, 3) velocities in m per frame.
        J: (B, K) or (B, N, K) interaction weights.
        params: The model's parameters.
        r0: (B, N) separation radius base in m; topological model only.

    Returns:
        (X, V) after the warm-up; the inputs themselves if warmup_frames is 0.
    """
    if params.warmup_frames == 0:
        return X, V
    run = simulate(X, V, J, params, params.warmup_frames, r0=r0)
    return run.X, run.V


@njit(cache=True)
def _events(
    min_nn: Array, radius: Array, body_length: float, break_radius: float, last_only: bool
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], Array, Array]:
    """The events of B flocks over F frames (SPEC section 5), in one compiled pass.

    Args:
        min_nn: (B, F) nearest-neighbour distance (m) of the state after each frame.
        radius: (B, F) flock radius (m) of the state after each frame.
        body_length: BL (m): a collision is min_nn < BL.
        break_radius: R_break (m): a breaking-up is radius > R_break.
        last_only: Only the state after the last frame can hold an event
            (event_check "samples"), else every frame's.

    Returns:
        (collision_frame (B,), breakup_frame (B,), min over the F frames of min_nn
        (B,) in m, max of radius (B,) in m); the frames count from 1, -1 where no
        event. One call instead of some twenty numpy calls: the judge runs at
        every env step, and at B = 1 it took 22 us in numpy against 7 us here
        (Zen 3, best of 7 blocks).
    """
    B, F = min_nn.shape
    collision_frame = np.full(B, -1, dtype=np.int64)
    breakup_frame = np.full(B, -1, dtype=np.int64)
    low = np.empty(B)
    high = np.empty(B)
    first = F - 1 if last_only else 0
    for b in range(B):
        lo = np.inf
        hi = -np.inf
        for f in range(F):
            m = min_nn[b, f]
            r = radius[b, f]
            lo = m if m < lo else lo
            hi = r if r > hi else hi
            if f >= first:
                if m < body_length and collision_frame[b] < 0:  # SPEC 5: collision
                    collision_frame[b] = f + 1
                if r > break_radius and breakup_frame[b] < 0:  # SPEC 5: breaking-up
                    breakup_frame[b] = f + 1
        low[b] = lo
        high[b] = hi
    return collision_frame, breakup_frame, low, high


def fly_interval(
    X: npt.ArrayLike,
    V: npt.ArrayLike,
    J: npt.ArrayLike,
    params: FlockParams,
    r0: npt.ArrayLike | None = None,
    n_frames: int | None = None,
) -> Flight:
    """Simulate one interval of B flocks and judge its events.

    The events (SPEC section 5) are judged here and nowhere else, by the rule
    `params.event_check`: "every-frame" (the default) looks at the state after
    every frame of the interval; "samples" (the paper's reading) only
    at the state after its last frame, the gamma sample time, so a pair that
    comes closer than BL and separates again within the interval is not counted.

    Args:
        X: (B, N, 3) positions in m.
        V: (B, N, 3) velocities in m per frame.
        J: (B, K) or (B, N, K) interaction weights.
        params: The model's parameters.
        r0: (B, N) separation radius base in m; topological model only.
        n_frames: Frames in the interval; default `params.sample_every`.

    Returns:
        The Flight.
    """
    frames = params.sample_every if n_frames is None else n_frames
    return _judge(simulate(X, V, J, params, frames, r0=r0), params)


def _judge(run: FrameRun, params: FlockParams) -> Flight:
    """The Flight of a simulated interval: its events judged by `params.event_check`."""
    if run.min_nn.shape[1] == 0:
        raise ValueError("an interval needs at least one frame to be judged")
    collision_frame, breakup_frame, low, high = _events(
        run.min_nn, run.radius, params.body_length, params.break_radius,
        params.event_check == "samples",
    )  # fmt: skip
    return Flight(
        X=run.X,
        V=run.V,
        collided=collision_frame >= 0,
        broke_up=breakup_frame >= 0,
        collision_frame=collision_frame,
        breakup_frame=breakup_frame,
        min_nn=low,
        radius=high,
    )


def advance_interval(
    X: npt.ArrayLike,
    V: npt.ArrayLike,
    J: npt.ArrayLike,
    params: FlockParams,
    r0: npt.ArrayLike | None = None,
    *,
    n_frames: int | None = None,
    n_max: int | None = None,
    border: Border = "none",
    n_neighbours: int = 0,
    count_radius: float | None = None,
) -> Interval:
    """Simulate one interval of B flocks (`fly_interval`) and measure its end.

    Args:
        X: (B, N, 3) positions in m.
        V: (B, N, 3) velocities in m per frame.
        J: (B, K) or (B, N, K) interaction weights.
        params: The model's parameters.
        r0: (B, N) separation radius base in m; topological model only.
        n_frames: Frames in the interval; default `params.sample_every`.
        n_max: Largest neighbour rank n of gamma_t(n); None means
            min(DEFAULT_N_MAX, N - 1).
        border: Border method of gamma: "none", "sphere", "sphere_only" or "hanisch".
        n_neighbours: Neighbour distances and indices per agent to measure on
            the final state as well (the per-agent features; 0 for none).
        count_radius: If given (m), also count each agent's others closer than
            it (see `flock_env.measures.snapshot`).

    Returns:
        The Interval.
    """
    n_max = default_n_max(params.n_agents) if n_max is None else n_max
    if border == "hanisch":  # the hull distances are computed in numpy on the final state
        flight = fly_interval(X, V, J, params, r0, n_frames)
        # The state comes from the kernel (checked, contiguous, finite): no re-check.
        measured = measures.snapshot(
            flight.X, flight.V, n_max, border, n_neighbours=n_neighbours,
            count_radius=count_radius, check=False,
        )  # fmt: skip
    else:  # measured in the kernel's parallel region, by the thread that ran each flock
        frames = params.sample_every if n_frames is None else n_frames
        request = measures.snapshot_request(
            np.shape(X)[1], n_max, border, n_neighbours=n_neighbours, count_radius=count_radius
        )
        run, outputs = simulate_measured(X, V, J, params, frames, r0, request)
        flight = _judge(run, params)
        measured = measures.snapshot_of(outputs)
    fields = {f: getattr(flight, f) for f in flight.__dataclass_fields__}
    return Interval(**fields, gamma=measured.gamma, measured=measured)


@dataclass(frozen=True)
class Observation:
    """The record of one observation of B flocks (B trials).

    Attributes:
        gamma_t: (B, T, n_max) gamma_t(n) per sample, NaN where dropped.
        gamma: (B, n_max) the trial's gamma(n): the mean over its valid samples
            (NaN only if every sample of the trial was dropped).
        dropped: (B, n_max) number of dropped samples.
        collided: (B,) at least one collision during the observation.
        broke_up: (B,) at least one breaking-up during the observation.
        collision_frame: (B,) first colliding frame counted from the start of the
            observation (1..T*sample_every), -1 where none; with
            `event_check="samples"` always the last frame of an interval, a
            multiple of sample_every.
        breakup_frame: (B,) likewise for breaking-up.
        min_nn: (B,) smallest nearest-neighbour distance in m during the observation.
        X: (B, N, 3) final positions in m (with `stop_at_event`, a stopped
            flock's state at its stop).
        V: (B, N, 3) final velocities in m per frame.
        samples: (B,) samples taken: T, or with `stop_at_event` the sample at
            which a flock stopped (gamma_t is NaN after it; those samples are
            not taken, hence not counted in `dropped`).
    """

    gamma_t: Array
    gamma: Array
    dropped: npt.NDArray[np.int64]
    collided: npt.NDArray[np.bool_]
    broke_up: npt.NDArray[np.bool_]
    collision_frame: npt.NDArray[np.int64]
    breakup_frame: npt.NDArray[np.int64]
    min_nn: Array
    X: Array
    V: Array
    samples: npt.NDArray[np.int64]


def run_observation(
    params: FlockParams,
    J: npt.ArrayLike,
    n_flocks: int,
    seed_or_rng: int | np.random.Generator | None,
    *,
    heading: npt.ArrayLike | None = None,
    n_max: int | None = None,
    border: Border = "none",
    state: tuple[Array, ...] | None = None,
    stop_at_event: bool = False,
) -> Observation:
    """Run one observation of B = n_flocks flocks with constant weights J.

    Args:
        params: MetricParams or TopologicalParams.
        J: (K,), (B, K) or (B, N, K) interaction weights, held for the observation.
        n_flocks: B.
        seed_or_rng: Seed or generator of the initial states (ignored with `state`).
        heading: Fixed initial heading, (3,) or (B, 3); None draws one per flock.
        n_max: Largest neighbour rank n of gamma_t(n); None means
            min(DEFAULT_N_MAX, N - 1).
        border: Border method of gamma: "none", "sphere", "sphere_only" or "hanisch".
        state: A given initial state (X, V) or (X, V, r0) instead of drawing one.
        stop_at_event: Stop each flock at the end of the interval of its first
            collision or breaking-up (`sample_intervals`).

    Returns:
        The Observation.
    """
    if state is None:
        rng = np.random.default_rng(seed_or_rng)
        state = initial_state(params, n_flocks, rng, heading=heading)
    X, V = state[0], state[1]
    r0 = state[2] if isinstance(params, TopologicalParams) else None
    B = X.shape[0]
    Jb = np.asarray(J, dtype=np.float64)
    if Jb.ndim == 1:
        Jb = np.broadcast_to(Jb, (B, Jb.shape[0]))
    X, V = warm_up(X, V, Jb, params, r0)
    return sample_intervals(
        X, V, lambda X, V: Jb, params, r0, n_max=n_max, border=border, stop_at_event=stop_at_event
    )


def sample_intervals(
    X: Array,
    V: Array,
    weights: Callable[[Array, Array], Array],
    params: FlockParams,
    r0: Array | None,
    *,
    n_max: int | None = None,
    border: Border = "none",
    on_sample: Callable[[int, Interval], None] | None = None,
    stop_at_event: bool = False,
    n_neighbours: int = 0,
) -> Observation:
    """The sampled part of an observation (SPEC 6): n_samples intervals from (X, V).

    Args:
        X: (B, N, 3) positions after the warm-up, m.
        V: (B, N, 3) velocities after the warm-up, m per frame.
        weights: weights(X, V) -> (B, K) or (B, N, K) interaction weights, read at the
            start of each interval (constant weights: a function returning them).
        params: MetricParams or TopologicalParams.
        r0: (B, N) topological r0 in m, None for the metric model.
        n_max: Largest neighbour rank n of gamma_t(n); None means
            min(DEFAULT_N_MAX, N - 1).
        border: Border method of gamma.
        on_sample: Called as on_sample(t, interval) after sample t (0-based), for
            callers that measure more on the same runs (e.g. other borders).
            Not allowed with `stop_at_event` (its interval would hold only the
            flocks still flying).
        stop_at_event: Stop each flock at the end of the interval of its first
            collision or breaking-up: later intervals simulate only the flocks
            still flying (the kernels compute each flock independently of the
            others, so theirs are the numbers of a run without stops). A stopped
            flock's first event is recorded; an event it would have had later
            (say a breaking-up after its collision) is not.
        n_neighbours: Neighbour distances and indices per agent that each
            interval's snapshot keeps (`advance_interval`), for `on_sample`.

    Returns:
        The Observation: per-sample gamma_t, the trial's gamma(n) (mean of its valid
        samples), the first events (frames counted from the end of the warm-up), the
        final state.
    """
    if stop_at_event and on_sample is not None:
        raise ValueError("sample_intervals: on_sample cannot be combined with stop_at_event")
    B = X.shape[0]
    T, every = params.n_samples, params.sample_every
    n_max = default_n_max(params.n_agents) if n_max is None else n_max
    gamma_t = np.full((B, T, n_max), np.nan)
    collision = np.full(B, -1, dtype=np.int64)
    breakup = np.full(B, -1, dtype=np.int64)
    min_nn = np.full(B, np.inf)
    samples = np.full(B, T, dtype=np.int64)
    flying = np.arange(B)  # the flocks still simulated (all, unless stop_at_event)
    owned = False  # X, V are this function's own arrays (safe to write rows into)
    for t in range(T):
        if flying.size == 0:
            break
        W = weights(X, V)
        if flying.size == B:  # the whole batch: no copies
            iv = advance_interval(
                X, V, W, params, r0, n_max=n_max, border=border, n_neighbours=n_neighbours
            )
            X, V, owned = iv.X, iv.V, True
        else:
            if not owned:
                X, V, owned = X.copy(), V.copy(), True
            iv = advance_interval(
                X[flying], V[flying], np.asarray(W)[flying], params,
                None if r0 is None else r0[flying], n_max=n_max, border=border,
                n_neighbours=n_neighbours,
            )  # fmt: skip
            X[flying], V[flying] = iv.X, iv.V
        gamma_t[flying, t] = iv.gamma
        new = (collision[flying] < 0) & iv.collided
        collision[flying[new]] = t * every + iv.collision_frame[new]
        new = (breakup[flying] < 0) & iv.broke_up
        breakup[flying[new]] = t * every + iv.breakup_frame[new]
        min_nn[flying] = np.minimum(min_nn[flying], iv.min_nn)
        if on_sample is not None:
            on_sample(t, iv)
        if stop_at_event:
            ended = iv.collided | iv.broke_up
            samples[flying[ended]] = t + 1
            flying = flying[~ended]
    valid = np.isfinite(gamma_t)
    n_valid = valid.sum(axis=1)
    total = np.where(valid, gamma_t, 0.0).sum(axis=1)
    gamma = np.divide(total, n_valid, out=np.full_like(total, np.nan), where=n_valid > 0)
    return Observation(
        gamma_t=gamma_t,
        gamma=gamma,
        dropped=(samples[:, None] - n_valid).astype(np.int64),
        collided=collision >= 0,
        broke_up=breakup >= 0,
        collision_frame=collision,
        breakup_frame=breakup,
        min_nn=min_nn,
        X=X,
        V=V,
        samples=samples,
    )
