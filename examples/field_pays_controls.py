"""Controls of the field result (issue 16, item 3): is the phi-dependence needed, and the budget?

    python examples/field_pays_controls.py --field-runs runs/field-pays \
        --heldout-trials 128 --out runs/field-controls \
        [--search field-metric-axi --search metric@0,1 --search field-metric-axi:sa \
         --budget 4000 --seeds 0,1,2,3,4]

Reads the CMA-ES field optima of `examples/benchmark_field_pays.py`
(FIELD_RUNS/seedS.json; `--field-runs none` skips them) and evaluates, on
the same held-out seeds as that example (`heldout_seeds(2000003, trials)`, a
stream of their own):

    constant       J* for every agent (the constant-J optimum)
    field          each seed's field optimum
    axisymmetric   the same field with its m != 0 coefficients set to 0
                   (`optimizers.problems.field.axisymmetric_part`): the weights
                   then depend on theta (from the heading) only, not on phi

and, for each `--search PROBLEM[:METHOD][@SEEDS]` (SEEDS default `--seeds`),
METHOD from J* on that problem (x0 = J* or `FieldObjective.constant(J*)`) at
`--budget` episodes per seed, its recommendation evaluated on the same
seeds: "field-metric-axi" is the symmetric control searched for itself (9
coefficients), "metric" the constant-J search at the same budget from J*.
METHOD is "cmaes" (the default; sigma0 = 0.05 of the box, the example's
settings) or "sa" (simulated annealing, every chain starting at x0, step0
= the same 0.05 of the box, its schedule fitted to the budget).

Each searched field-metric-axi optimum also gets three controls, built from
its coefficients a_{l0,k} (l = 0, 1, 2): "mirrored" (a_10 negated: the same
field with front and back exchanged, J_k(pi - theta)), "swapped" (a_10 and
a_20 exchanged: the shuffled control of the axisymmetric field, its l >= 1
coefficients permuted among its two l >= 1 harmonics) and "a00 only" (the
constant part alone).

Every row gets the paired difference of per-trial gamma(1) against
"constant" (mean, SE, paired t-test and Wilcoxon p; `paired` of the
example); the axisymmetric rows also against their own seed's field.
Searches resume per seed (OUT/search/PROBLEM/seedS.json).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from optimizers.common.registry import make_optimizer
from optimizers.common.types import EvalResult
from optimizers.evaluation.heldout import heldout_seeds
from optimizers.objective import FlockObjective
from optimizers.problems import FieldObjective, make_problem
from optimizers.problems.field import axisymmetric_part
from optimizers.runs.budget import budget_hyperparameters
from optimizers.runs.driver import optimize


def _example() -> Any:
    """examples/benchmark_field_pays.py (J_STAR, HELDOUT_SEED, paired), loaded by path."""
    path = Path(__file__).resolve().with_name("benchmark_field_pays.py")
    spec = importlib.util.spec_from_file_location("benchmark_field_pays", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


FP = _example()


#: The methods a search may use: CMA-ES and simulated annealing.
METHODS = ("cmaes", "sa")


def search(
    problem: str, seed: int, budget: int, trials: int, sigma0: float, out: Path,
    env_kwargs: dict[str, Any], method: str = "cmaes",
) -> dict[str, Any]:  # fmt: skip
    """METHOD from J* on a problem; cached in OUT/search/PROBLEM[-METHOD]/seedS.json.

    CMA-ES: x0 = J*, sigma0 of the box; SA: every chain's first proposal J*,
    step0 = sigma0, n_steps fitted to the budget (`optimizers.runs.budget`).
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    folder = problem if method == "cmaes" else f"{problem}-{method}"
    path = out / "search" / folder / f"seed{seed}.json"
    if path.exists():
        return json.loads(path.read_text())
    obj = make_problem(problem, trials, **env_kwargs)
    x0 = obj.constant(FP.J_STAR) if isinstance(obj, FieldObjective) else np.array(FP.J_STAR)
    if method == "cmaes":
        hp: dict[str, Any] = {"x0": x0.tolist(), "sigma0": sigma0}
    else:
        sa = {"x0": x0.tolist(), "step0": sigma0, "step_min": min(0.01, sigma0)}
        hp = budget_hyperparameters("sa", sa, budget, trials)
    opt = make_optimizer(method, obj.dim, obj.lower, obj.upper, seed, **hp)
    res = optimize(opt, obj, budget, seed, heldout_trials=0)
    rec = {"problem": problem, "method": method, "seed": seed, "x": res.x.tolist(),
           "episodes": res.episodes, "wall_s": res.wall_seconds,
           "best_search": res.best_seen_gamma}  # fmt: skip
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(rec, indent=1))
    return rec


def axisymmetric_controls(c: np.ndarray) -> dict[str, np.ndarray]:
    """The controls of an axisymmetric field: full coefficients (9, K) -> {name: (9, K)}.

    c holds the m = 0 rows Y_00, Y_10, Y_20 (rows 0, 2, 6; the others 0).
    "mirrored": a_10 negated, J_k(pi - theta) (Y_10 is odd about the equator,
    Y_00 and Y_20 even); "swapped": a_10 and a_20 exchanged; "a00 only": the
    constant part.
    """
    mirrored, swapped, a00 = c.copy(), c.copy(), np.zeros_like(c)
    mirrored[2] = -c[2]
    swapped[2], swapped[6] = c[6], c[2]
    a00[0] = c[0]
    return {"mirrored": mirrored, "swapped": swapped, "a00 only": a00}


def _row(r: EvalResult, refs: dict[str, EvalResult]) -> dict[str, Any]:
    """gamma, FC, break-up of a result and its paired statistics against each reference."""
    g = np.asarray(r.gammas)
    bad = np.asarray(r.collided) | np.asarray(r.broke_up)
    row: dict[str, Any] = {
        "gamma": r.fitness,
        "fc": float(np.mean(r.collided)),
        "breakup": float(np.mean(r.broke_up)),
        "breakups": int(sum(r.broke_up)),
    }
    for name, ref in refs.items():
        clean = ~(bad | np.asarray(ref.collided) | np.asarray(ref.broke_up))
        row[f"vs {name}"] = FP.paired(g, np.asarray(ref.gammas), clean)
    return row


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--field-runs", type=Path, default=Path("runs/field-pays"))
    ap.add_argument("--search", action="append", default=[],
                    help="PROBLEM[:METHOD][@S1,S2,...], METHOD cmaes (default) or sa")  # fmt: skip
    ap.add_argument("--budget", type=int, default=4000)
    ap.add_argument("--seeds", default="0,1,2,3,4")
    ap.add_argument("--trials", type=int, default=8)
    ap.add_argument("--sigma0", type=float, default=0.05)
    ap.add_argument("--heldout-trials", type=int, default=128)
    ap.add_argument("--out", type=Path, default=Path("runs/field-controls"))
    ap.add_argument("--env-kwarg", action="append", default=[], help="KEY=INT (tests)")
    a = ap.parse_args(argv)
    kw = {k: int(v) for k, _, v in (e.partition("=") for e in a.env_kwarg)}
    a.out.mkdir(parents=True, exist_ok=True)
    seeds = [int(s) for s in a.seeds.split(",")]
    fields = []
    if str(a.field_runs) != "none":
        fields = sorted(a.field_runs.glob("seed*.json"), key=lambda p: int(p.stem[4:]))
        if not fields:
            raise SystemExit(f"no field optima (seedS.json) in {a.field_runs} "
                             "(--field-runs none to run the searches alone)")  # fmt: skip
    hs = heldout_seeds(FP.HELDOUT_SEED, a.heldout_trials)
    field = make_problem("field-metric", a.trials, **kw)
    const = FlockObjective("Flock-Metric-v0", a.trials, **kw)
    ref = const.evaluate(np.array([FP.J_STAR]), hs)[0]
    rows: dict[str, Any] = {"constant": _row(ref, {})}
    for p in fields:
        rec = json.loads(p.read_text())
        x = np.asarray(rec["x"])
        got, axi = field.evaluate(np.stack([x, axisymmetric_part(x)]), hs)
        rows[f"field seed {rec['seed']}"] = _row(got, {"constant": ref})
        rows[f"axisymmetric seed {rec['seed']}"] = _row(axi, {"constant": ref, "field": got})
    for entry in a.search:
        spec, _, only = entry.partition("@")
        problem, _, method = spec.partition(":")
        method = method or "cmaes"
        if method not in METHODS:
            raise SystemExit(f"--search {entry}: METHOD must be one of {METHODS}")
        label = problem if method == "cmaes" else f"{problem} {method}"
        for s in [int(v) for v in only.split(",")] if only else seeds:
            rec = search(problem, s, a.budget, a.trials, a.sigma0, a.out, kw, method)
            obj = make_problem(problem, a.trials, **kw)
            if isinstance(obj, FieldObjective):  # evaluate as a full field
                c = obj.coefficients(rec["x"])[0]
                res = field.evaluate(c.reshape(1, -1), hs)[0]
            else:
                res = const.evaluate(np.array([rec["x"]]), hs)[0]
            rows[f"{label} search seed {s}"] = {
                **_row(res, {"constant": ref}), "best_search": rec["best_search"],
                "episodes": rec["episodes"], "wall_s": rec["wall_s"], "x": rec["x"]}  # fmt: skip
            if problem == "field-metric-axi":
                ctl = axisymmetric_controls(c)
                got = field.evaluate(np.stack([v.reshape(-1) for v in ctl.values()]), hs)
                for name, r in zip(ctl, got, strict=True):
                    rows[f"{label} search seed {s}, {name}"] = _row(
                        r, {"constant": ref, "field": res}
                    )
    summary = {"J_star": FP.J_STAR, "heldout_trials": a.heldout_trials,
               "heldout_seed": FP.HELDOUT_SEED, "rows": rows}  # fmt: skip
    (a.out / "summary.json").write_text(json.dumps(summary, indent=1))
    print("| row | gamma(1) | FC | break-ups | vs constant: diff +- SE (t p; Wilcoxon p) "
          "| vs its field (or search): diff +- SE (t p) |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for name, r in rows.items():
        cells = []
        for ref_name in ("constant", "field"):
            d = r.get(f"vs {ref_name}")
            cells.append("" if d is None else f"{d['diff_mean']:+.4f} +- {d['diff_sem']:.4f} "
                         f"({d['t_p']:.2g}; {d['wilcoxon_p']:.2g})")  # fmt: skip
        print(f"| {name} | {r['gamma']:.4f} | {r['fc']:.3f} | {r['breakups']} | "
              f"{cells[0]} | {cells[1]} |")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
