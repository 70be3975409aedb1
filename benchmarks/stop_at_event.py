"""What a search saves by ending each trial at its first event (`FlockObjective.stop_at_event`).

    .venv/bin/python -m benchmarks.stop_at_event [--model topological] [--optimizers ga,cmaes,sa]

For each optimiser, one run of reproduce's search (`reproduce.ga.run_ga`: seed
0, full settings, the topological model's collision-free reading; CMA-ES and
SA at `--budget` episodes, the GA's own count by default) with whole trials and
with stops, in this process, alternating. Printed per run: the share of the
search's frames that come after a trial's first event (from the whole run's
event frames), the search's wall seconds with each flag and their ratio, and
whether the two result dicts are identical (wall times aside).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from optimizers.evaluation import objective as objective_module
from optimizers.evaluation.task import BatchOutcome
from optimizers.experiments.reproduce.ga import run_ga
from optimizers.experiments.reproduce.settings import Settings

ENV = {"metric": ("Flock-Metric-v0", {}),
       "topological": ("Flock-Topological-v0", {"reading": "collision-free"})}  # fmt: skip


def _run(
    model: str, optimizer: str, budget: int | None, stop: bool
) -> tuple[dict[str, Any], dict[str, float]]:
    """One run with `stop_at_event=stop`: its result dict and its search's seconds and frames."""
    spent = {"search_s": 0.0, "frames": 0.0, "after": 0.0}
    cls = objective_module.FlockObjective
    real_init, real_simulate = cls.__init__, cls.simulate

    def init(self: Any, *args: Any, **kwargs: Any) -> None:
        real_init(self, *args, **{**kwargs, "stop_at_event": stop})

    def simulate(self: Any, *args: Any, **kwargs: Any) -> BatchOutcome:
        t = time.perf_counter()
        out: BatchOutcome = real_simulate(self, *args, **kwargs)
        if kwargs.get("stop_at_event", False) == stop and kwargs.get("n_max") == self.reward_n:
            spent["search_s"] += time.perf_counter() - t
            p = self.params
            total = p.warmup_frames + p.frames_per_observation
            frames = np.stack([out.collision_frame, out.breakup_frame])
            first = np.where(frames > 0, frames, np.iinfo(np.int64).max).min(axis=0)
            hit = first < np.iinfo(np.int64).max
            # A stopped trial flies to the end of its first event's interval.
            kept = np.where(hit, p.warmup_frames + -(-first // p.sample_every) * p.sample_every,
                            total)  # fmt: skip
            spent["frames"] += total * first.size
            spent["after"] += float((total - kept).sum())
        return out

    cls.__init__, cls.simulate = init, simulate  # type: ignore[method-assign]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            env_id, ov = ENV[model]
            settings = Settings(out=Path(tmp), progress=False)
            res = run_ga(env_id, settings, 0, ov, optimizer=optimizer, budget=budget)
    finally:
        cls.__init__, cls.simulate = real_init, real_simulate  # type: ignore[method-assign]
    res.pop("wall_seconds")
    return res, spent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", choices=sorted(ENV), default="topological")
    ap.add_argument("--optimizers", default="ga,cmaes,sa")
    ap.add_argument("--budget", type=int, default=None,
                    help="episodes of the non-GA runs (default: the GA run's)")  # fmt: skip
    args = ap.parse_args()
    budget = args.budget
    print(f"{'optimizer':10s} {'episodes':>8s} {'after 1st event':>15s} "
          f"{'whole s':>8s} {'stopped s':>9s} {'ratio':>6s}  identical")  # fmt: skip
    for name in args.optimizers.split(","):
        b = None if name == "ga" else budget
        if name != "ga" and b is None:
            ap.error(f"{name} needs --budget (or the GA first in --optimizers)")
        whole, sw = _run(args.model, name, b, False)
        stopped, ss = _run(args.model, name, b, True)
        if name == "ga" and budget is None:
            budget = int(whole["episodes"])
        same = json.dumps(whole, sort_keys=True, default=str) == json.dumps(
            stopped, sort_keys=True, default=str
        )
        print(f"{name:10s} {whole['episodes']:8d} {sw['after'] / sw['frames']:14.1%} "
              f"{sw['search_s']:8.1f} {ss['search_s']:9.1f} "
              f"{ss['search_s'] / sw['search_s']:6.2f}  {same}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
