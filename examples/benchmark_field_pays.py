"""Does an agent-dependent field J_k(theta, phi) beat the best constant J? (issue 16, item 3)

    python examples/benchmark_field_pays.py --budget 4000 --seeds 0,1 \
        --heldout-trials 128 --out runs/field-pays

CMA-ES searches the field problem (`optimizers.problems`, "field-metric":
9 real harmonics x 3 weights) from the constant optimum J* (x0 =
`FieldObjective.constant(J*)`, sigma0 = 0.05 of the box width), so it has to
find agent-dependent deviations that pay. Then, on the same held-out seeds
(a stream of their own, `heldout_seeds(HELDOUT_SEED, trials)`):

    constant      J* for every agent (the constant-J optimum of docs/COMPARISON.md)
    field         each seed's recommendation (the incumbent)
    field-a00     its constant part only (l >= 1 coefficients set to 0)
    shuffled      its l >= 1 coefficients permuted among the 8 harmonics of each
                  weight (a control: same amplitude, wrong shape)

with the paired difference of per-trial gamma(1) against "constant" (mean,
standard error, paired t-test and Wilcoxon signed-rank p-values), FC and
break-up rates, and the maps J_k(theta, phi) of the best field (fig_maps.png).
Runs resume per seed (OUT/seedS.json).
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from flock_env.field import N_COEFFS, real_harmonics, squash
from optimizers.common.registry import make_optimizer
from optimizers.evaluation.heldout import heldout_seeds
from optimizers.evaluation.objective import FlockObjective
from optimizers.problems import make_problem
from optimizers.runs.driver import optimize

#: The best constant J of the metric comparison, (0.255, 0.763, 1), scaled to a
#: largest weight of 0.98 (only ratios matter) so that it lies inside the squash range.
J_STAR = (0.255 * 0.98, 0.763 * 0.98, 0.98)
HELDOUT_SEED = 2_000_003


def search(
    seed: int, budget: int, trials: int, sigma0: float, out: Path, env_kwargs: dict[str, Any]
) -> dict[str, Any]:
    """CMA-ES on the field from J*; cached in OUT/seedS.json."""
    path = out / f"seed{seed}.json"
    if path.exists():
        return json.loads(path.read_text())
    obj = make_problem("field-metric", trials, **env_kwargs)
    x0 = obj.constant(J_STAR)
    opt = make_optimizer("cmaes", obj.dim, obj.lower, obj.upper, seed, x0=x0.tolist(),
                         sigma0=sigma0)  # fmt: skip
    res = optimize(opt, obj, budget, seed, heldout_trials=0)
    rec = {
        "seed": seed,
        "x": res.x.tolist(),
        "episodes": res.episodes,
        "wall_s": res.wall_seconds,
        "best_search": res.best_seen_gamma,
        "restarts": getattr(opt, "restarts", None),
    }
    path.write_text(json.dumps(rec, indent=1))
    return rec


def shuffled(x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The control: l >= 1 coefficients of each weight permuted among the 8 harmonics."""
    a = x.reshape(N_COEFFS, -1).copy()
    for k in range(a.shape[1]):
        a[1:, k] = rng.permutation(a[1:, k])
    return a.reshape(-1)


def paired(g: np.ndarray, ref: np.ndarray, clean: np.ndarray) -> dict[str, float]:
    """Paired statistics of per-trial gamma g against ref on the same trials.

    Also on the "clean" trials only (neither flock collided or broke up), so that
    a gain made by trials that break up is seen as such.
    """
    d = g - ref
    dc = d[clean]
    return {
        "diff_mean": float(d.mean()),
        "diff_sem": float(d.std(ddof=1) / math.sqrt(d.size)),
        "t_p": float(stats.ttest_rel(g, ref).pvalue),
        "wilcoxon_p": float(stats.wilcoxon(g, ref).pvalue) if np.any(d != 0) else 1.0,
        "clean_trials": int(clean.sum()),
        "clean_diff_mean": float(dc.mean()) if dc.size else math.nan,
        "clean_diff_sem": float(dc.std(ddof=1) / math.sqrt(dc.size)) if dc.size > 1 else math.nan,
        "clean_t_p": float(stats.ttest_rel(g[clean], ref[clean]).pvalue)
        if dc.size > 1
        else math.nan,
    }


def plot_maps(x: np.ndarray, path: Path) -> None:
    """J_k(theta, phi) of a field on a (theta, phi) grid, and the share J_k / sum J."""
    from matplotlib.figure import Figure

    th = np.linspace(0, np.pi, 91)
    ph = np.linspace(-np.pi, np.pi, 181)
    T, P = np.meshgrid(th, ph, indexing="ij")
    # Direction components (x, y, z) = (d.s, d.u, d.h): polar axis the heading.
    d = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1)
    J = squash(real_harmonics(d) @ x.reshape(N_COEFFS, -1))  # (91, 181, 3)
    share = J / J.sum(axis=-1, keepdims=True)
    names = ("cohesion J1", "alignment J2", "separation J3")
    fig = Figure(figsize=(15, 3.8))  # saved only: no pyplot, no backend
    axes = fig.subplots(1, 3)
    for k, ax in enumerate(axes):
        im = ax.imshow(share[..., k], origin="lower", aspect="auto",
                       extent=(-180, 180, 0, 180), cmap="viridis")  # fmt: skip
        ax.set_title(f"{names[k]} / sum J")
        ax.set_xlabel("phi (deg), azimuth about the heading from s")
        ax.set_ylabel("theta (deg) from the heading")
        fig.colorbar(im, ax=ax)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=4000)
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--trials", type=int, default=8)
    ap.add_argument("--sigma0", type=float, default=0.05)
    ap.add_argument("--heldout-trials", type=int, default=128)
    ap.add_argument("--out", type=Path, default=Path("runs/field-pays"))
    ap.add_argument("--env-kwarg", action="append", default=[], help="KEY=INT (tests)")
    a = ap.parse_args(argv)
    kw = {k: int(v) for k, _, v in (e.partition("=") for e in a.env_kwarg)}
    a.out.mkdir(parents=True, exist_ok=True)
    seeds = [int(s) for s in a.seeds.split(",")]
    recs = [search(s, a.budget, a.trials, a.sigma0, a.out, kw) for s in seeds]
    hs = heldout_seeds(HELDOUT_SEED, a.heldout_trials)
    field = make_problem("field-metric", a.trials, **kw)
    const = FlockObjective("Flock-Metric-v0", a.trials, **kw)
    rows: dict[str, Any] = {}
    ref = const.evaluate(np.array([J_STAR]), hs)[0]
    g_ref = np.asarray(ref.gammas)
    ok_ref = ~(np.asarray(ref.collided) | np.asarray(ref.broke_up))
    rows["constant"] = {"gamma": ref.fitness, "fc": float(np.mean(ref.collided)),
                        "breakup": float(np.mean(ref.broke_up))}  # fmt: skip
    rng = np.random.default_rng(0)
    for rec in recs:
        x = np.asarray(rec["x"])
        a00 = x.reshape(N_COEFFS, -1).copy()
        a00[1:] = 0.0
        cands = {"field": x, "field-a00": a00.reshape(-1), "shuffled": shuffled(x, rng)}
        res = field.evaluate(np.stack(list(cands.values())), hs)
        for (name, _), r in zip(cands.items(), res, strict=True):
            g = np.asarray(r.gammas)
            clean = ok_ref & ~(np.asarray(r.collided) | np.asarray(r.broke_up))
            rows[f"{name} seed {rec['seed']}"] = {
                "gamma": r.fitness,
                "fc": float(np.mean(r.collided)),
                "breakup": float(np.mean(r.broke_up)),
                **paired(g, g_ref, clean),
            }
    best = max(recs, key=lambda r: rows[f"field seed {r['seed']}"]["gamma"])
    plot_maps(np.asarray(best["x"]), a.out / "fig_maps.png")
    summary = {"J_star": J_STAR, "heldout_trials": a.heldout_trials, "runs": recs, "rows": rows}
    (a.out / "summary.json").write_text(json.dumps(summary, indent=1))
    print("| controller | gamma(1) | FC | break-up | diff vs constant +- SE | t-test p | "
          "Wilcoxon p | clean trials: diff +- SE (n, t-test p) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for name, r in rows.items():
        extra = (f"{r['diff_mean']:+.4f} +- {r['diff_sem']:.4f} | {r['t_p']:.3g} | "
                 f"{r['wilcoxon_p']:.3g} | {r['clean_diff_mean']:+.4f} +- "
                 f"{r['clean_diff_sem']:.4f} ({r['clean_trials']}, {r['clean_t_p']:.3g})"
                 if "diff_mean" in r else " | | |")  # fmt: skip
        print(f"| {name} | {r['gamma']:.4f} | {r['fc']:.3f} | {r['breakup']:.3f} | {extra} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
