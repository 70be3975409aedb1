"""Env steps per second against the kernel's own rate for the same flocks (the env overhead).

Prints, for `Flock-Metric-v0` (or --env):
  * single env: `gym.make(id)` steps/s, Case 3 weights, autoreset by hand;
  * vector env: `gym.make_vec(id, num_envs=B, vectorization_mode="vector_entry_point")`
    env-steps/s (B sub-env steps per call);
  * the kernel's own rate for the same flocks: `dynamics.simulate` of one step's
    frames (sample_every = 20) for B = 1 and B flocks, alone and followed by the
    step's compiled measurement (the env's own `measures.snapshot` call, the
    ranks and features it needs), as steps/s; the ratio env / kernel is the
    share of the time spent in the kernels (1.0 = no overhead);
  * the measurement's cost as a percentage of the time of the 20 frames before
    it (issue 10 asks for at most 20 %).
The load average is printed before and after; every rate is the best of
--repeats blocks (the least disturbed by other processes on the machine), by
the wall clock or, with --clock cpu, by this process's CPU time (steadier on a
loaded machine; with NUMBA_NUM_THREADS=1 it is the work done, while with more
threads it also counts the threads' waiting).

    .venv/bin/python -m benchmarks.env_steps [--env Flock-Metric-v0] [--num-envs 16]
        [--clock wall|cpu] [--n-agents N] [--n-max N_MAX]
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np

import flock_env  # noqa: F401  (registers the ids)
from flock_env.dynamics import simulate
from flock_env.observation import advance_interval

CASE3 = {3: [0.190, 0.895, 1.0], 4: [0.3, 0.9, 1.0, 0.1]}
CLOCK: Callable[[], float] = time.perf_counter


def best_rate(block: Callable[[], int], repeats: int) -> float:
    """Best over `repeats` calls of block() (which returns its work count) of work per second."""
    block()  # compile and warm up
    best = 0.0
    for _ in range(repeats):
        t = CLOCK()
        n = block()
        best = max(best, n / max(CLOCK() - t, 1e-9))
    return best


def single_env_rate(env_id: str, steps: int, repeats: int, **kwargs: object) -> float:
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    a = np.asarray(CASE3[env.action_space.shape[-1]], dtype=np.float32)
    a = np.broadcast_to(a, env.action_space.shape).copy()

    def block() -> int:
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        return steps

    return best_rate(block, repeats)


def vector_env_rate(
    env_id: str, num_envs: int, steps: int, repeats: int, **kwargs: object
) -> float:
    env = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                       **kwargs)  # fmt: skip
    env.reset(seed=0)
    k = env.single_action_space.shape[-1]
    a = np.broadcast_to(np.asarray(CASE3[k], dtype=np.float32), env.action_space.shape).copy()

    def block() -> int:
        for _ in range(steps):
            env.step(a)
        return steps * num_envs

    return best_rate(block, repeats)


def kernel_rates(
    env_id: str, num_flocks: int, steps: int, repeats: int, **kwargs: object
) -> tuple[float, float]:
    """(frames only, frames + measurement) in flock-steps/s for the env's own flocks.

    The measurement is the env's own: `advance_interval` with the ranks and
    features that its reward, observation and info need, the frames and the
    measurement in one compiled call (one parallel region), as the env's step
    runs them.
    """
    env = gym.make_vec(env_id, num_envs=num_flocks, vectorization_mode="vector_entry_point",
                       **kwargs)  # fmt: skip
    env.reset(seed=0)
    base = env.unwrapped
    core, p, s = base._core, base.params, base.settings
    r0 = None if core.r0 is None else core.r0.copy()
    J = np.tile(np.asarray(CASE3[s.n_weights]), (num_flocks, 1))
    if s.per_agent:
        J = np.broadcast_to(J[:, None, :], (num_flocks, p.n_agents, s.n_weights)).copy()
    measure = {"n_max": s.n_profile, "border": s.border, "n_neighbours": core._n_neighbours,
               "count_radius": core._count_radius}  # fmt: skip

    def block() -> tuple[float, float]:
        """(time of the frames, time of frames + measurement) of `steps` steps each.

        The flocks fly on from step to step, as in the env (a flock that
        contracts costs more per frame than its initial state); the two are
        timed step by step in the same loop, so they see the same load.
        """
        t_frames = t_both = 0.0
        X, V = core.X.copy(), core.V.copy()
        for _ in range(steps):
            t0 = CLOCK()
            simulate(X, V, J, p, p.sample_every, r0=r0)
            t1 = CLOCK()
            iv = advance_interval(X, V, J, p, r0, **measure)  # type: ignore[arg-type]
            t2 = CLOCK()
            X, V = iv.X, iv.V
            t_frames += t1 - t0
            t_both += t2 - t1
        return t_frames, t_both

    block()  # compile and warm up
    times = [block() for _ in range(repeats)]
    f = min(t[0] for t in times)  # the least disturbed of each
    m = min(t[1] for t in times)
    n = steps * num_flocks
    return n / max(f, 1e-9), n / max(m, 1e-9)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env", default="Flock-Metric-v0")
    parser.add_argument("--num-envs", type=int, default=16)
    parser.add_argument("--steps", type=int, default=200, help="env steps per timed block")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--clock", choices=("wall", "cpu"), default="wall")
    parser.add_argument("--n-agents", type=int, default=None, help="N (default the paper's 100)")
    parser.add_argument("--n-max", type=int, default=None, help="info ranks (default the env's)")
    args = parser.parse_args()
    kw = {} if args.n_agents is None else {"n_agents": args.n_agents}
    if args.n_max is not None:
        kw["n_max"] = args.n_max
    global CLOCK
    CLOCK = time.process_time if args.clock == "cpu" else time.perf_counter
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    B, st, rep = args.num_envs, args.steps, args.repeats
    single = single_env_rate(args.env, st, rep, **kw)
    k1_frames, k1_all = kernel_rates(args.env, 1, st, rep, **kw)
    vec = vector_env_rate(args.env, B, max(st // B, 10), rep, **kw)
    kb_frames, kb_all = kernel_rates(args.env, B, max(st // B, 10), rep, **kw)
    print(f"{args.env} {kw or ''}, sample_every frames per step, {args.clock} clock")
    print(f"{'':32s}{'steps/s':>10s}{'kernel frames':>15s}{'+ measure':>11s}{'env/kernel':>12s}")
    print(f"{'single env':32s}{single:10.0f}{k1_frames:15.0f}{k1_all:11.0f}{single / k1_all:12.2f}")
    name = f"make_vec {B} envs (env-steps/s)"
    print(f"{name:32s}{vec:10.0f}{kb_frames:15.0f}{kb_all:11.0f}{vec / kb_all:12.2f}")
    m1, mb = k1_frames / k1_all - 1.0, kb_frames / kb_all - 1.0
    print(f"measurement time / time of the 20 frames: B=1 {100 * m1:.1f} %, B={B} {100 * mb:.1f} %")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
