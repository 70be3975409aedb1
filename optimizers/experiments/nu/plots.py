"""Figures of a nu run: nu(>= gamma), its density, the trials study, and the phase diagram.

Files written into the run directory:
- nu_survival.png: nu(>= g) with its 95% bootstrap band and gamma_c marked.
- nu_density.png: the density nu(g) (a histogram normalised to the feasible
  fraction) with its 95% bootstrap band.
- nu_trials.png: feasible fraction and gamma_c against T' (prefixes of the trials).
- phase.png: the samples on the plane (J1/J3, J2/J3): outcome (collides /
  breaks up / flies) and gamma(1) where it flies; the paper's three GA optima
  marked (Case 3, the one the paper analyses, as a star). For K = 4
  (topological) one column per tertile of J4/J3 (slices).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from optimizers.experiments.nu.stats import Analysis, Samples

#: The paper's GA optima (Table GA_result), scaled to J3 = 1: (J1/J3, J2/J3).
PAPER_OPTIMA: tuple[tuple[str, float, float], ...] = (
    ("Case 1", 0.270, 0.640),
    ("Case 2", 0.234, 0.699),
    ("Case 3", 0.190, 0.895),
)
#: Outcome classes of a J over its trials, in drawing order.
OUTCOMES: tuple[tuple[str, str], ...] = (
    ("collides", "tab:red"),
    ("breaks up", "tab:orange"),
    ("flies", "tab:blue"),
)
RATIO_LIM = (1e-2, 1e2)

__all__ = ["PAPER_OPTIMA", "draw_all", "outcome"]


def _subplots(
    *args: int, figsize: tuple[float, float], layout: str | None = None, **kwargs: Any
) -> tuple[Figure, Any]:
    """A figure and its axes outside pyplot (no backend chosen, no global state)."""
    fig = Figure(figsize=figsize, layout=layout)
    return fig, fig.subplots(*args, **kwargs)


def outcome(s: Samples) -> npt.NDArray[np.int64]:
    """(M,) 0 = some trial collided, 1 = none collided but some broke up, 2 = flies (feasible)."""
    coll = s.collided.any(axis=1)
    brk = s.broke_up.any(axis=1)
    return np.where(coll, 0, np.where(brk, 1, 2)).astype(np.int64)


def _title(config: Any, M: int) -> str:
    kw = ", ".join(f"{k}={v}" for k, v in config.env_kwargs.items())
    part = "" if M == config.samples else f" (partial: {M} of {config.samples})"
    return (
        f"{config.env_id}{' (' + kw + ')' if kw else ''}: M = {M}{part}, "
        f"T = {config.trials}, {config.support}"
    )


def _resolution_key(a: Analysis) -> str | None:
    keys = [k for k, v in a.gamma_c.items() if v["value"] is not None and v["resolvable"]]
    return keys[0] if keys else None


def _survival(path: Path, config: Any, a: Analysis) -> None:
    fig, ax = _subplots(figsize=(6, 4))
    g = np.asarray(a.grid)
    ax.fill_between(g, a.nu_ge_low, a.nu_ge_high, step=None, alpha=0.3, label="95% bootstrap")
    ax.plot(g, a.nu_ge, "k-", lw=1.2, label="nu(>= gamma)")
    for k, v in a.gamma_c.items():
        if v["value"] is None:
            continue
        ax.axhline(v["resolution"], color="grey", lw=0.6, ls=":")
        b = v["bootstrap_both"]
        if b["ci_low"] is not None:
            ax.axvspan(b["ci_low"], b["ci_high"], color="tab:red", alpha=0.12)
        ax.axvline(v["value"], color="tab:red", lw=0.9, label=f"gamma_c (r = {float(k):g})")
    ax.axvline(1 / 3, color="grey", ls="--", lw=0.8, label="isotropy 1/3")
    ax.set_yscale("log")
    floor = 0.5 / max(1, a.M)
    ax.set_ylim(floor, 1.0)
    ax.set_xlim(0.2, 1.0)
    ax.set_xlabel("gamma(1)")
    ax.set_ylabel("nu(>= gamma): share of the support")
    ax.set_title(_title(config, a.M), fontsize=8)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _density(path: Path, config: Any, a: Analysis) -> None:
    fig, ax = _subplots(figsize=(6, 4))
    e = np.asarray(a.edges)
    mid = 0.5 * (e[1:] + e[:-1])
    ax.fill_between(
        mid, a.density_low, a.density_high, step="mid", alpha=0.3, label="95% bootstrap"
    )
    ax.step(mid, a.density, where="mid", color="k", lw=1.2, label="nu(gamma)")
    ax.axvline(1 / 3, color="grey", ls="--", lw=0.8, label="isotropy 1/3")
    ax.set_xlim(0.2, 1.0)
    ax.set_xlabel("gamma(1)")
    ax.set_ylabel("nu(gamma) (integrates to the feasible fraction)")
    ax.set_title(_title(config, a.M), fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _trials(path: Path, config: Any, a: Analysis) -> None:
    rows = a.by_trials
    if not rows:
        return
    T = [r["trials"] for r in rows]
    fig, (ax1, ax2) = _subplots(1, 2, figsize=(9, 3.6))
    p = [r["feasible"]["p"] for r in rows]
    lo = [r["feasible"]["p"] - r["feasible"]["ci_low"] for r in rows]
    hi = [r["feasible"]["ci_high"] - r["feasible"]["p"] for r in rows]
    ax1.errorbar(T, p, yerr=[lo, hi], fmt="o-", capsize=3)
    ax1.set_xscale("log", base=2)
    ax1.set_xlabel("trials per J, T'")
    ax1.set_ylabel("feasible fraction (Wilson 95%)")
    for k in rows[0]["gamma_c"]:
        xs, ys, el, eh = [], [], [], []
        for r in rows:
            v = r["gamma_c"][k]
            b = v["bootstrap_both"]
            if v["value"] is None or b["ci_low"] is None:
                continue
            xs.append(r["trials"])
            ys.append(v["value"])
            el.append(max(0.0, v["value"] - b["ci_low"]))
            eh.append(max(0.0, b["ci_high"] - v["value"]))
        if xs:
            ax2.errorbar(xs, ys, yerr=[el, eh], fmt="o-", capsize=3, label=f"r = {float(k):g}")
    ax2.set_xscale("log", base=2)
    ax2.set_xlabel("trials per J, T'")
    ax2.set_ylabel("gamma_c (95% bootstrap)")
    ax2.legend(fontsize=7)
    fig.suptitle(_title(config, a.M) + " (prefixes of the same trials)", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _mark_optima(ax: Axes) -> None:
    for name, x, y in PAPER_OPTIMA:
        star = name == "Case 3"
        ax.plot(
            x,
            y,
            marker="*" if star else "P",
            ms=13 if star else 8,
            mfc="gold" if star else "white",
            mec="k",
            ls="none",
            label=f"paper GA {name}" + (" (analysed)" if star else ""),
        )


def _phase_panels(
    axes: tuple[Axes, Axes], s: Samples, sel: npt.NDArray[np.bool_], mark: bool
) -> Any:
    """Outcome (left) and gamma(1) of the flying J (right) on (J1/J3, J2/J3)."""
    J = s.J[sel]
    x = np.clip(J[:, 0] / J[:, 2], *RATIO_LIM)
    y = np.clip(J[:, 1] / J[:, 2], *RATIO_LIM)
    oc = outcome(s)[sel]
    g, _ = s.gamma_stats()
    g = g[sel]
    ax_o, ax_g = axes
    for c, (name, colour) in enumerate(OUTCOMES):
        m = oc == c
        ax_o.scatter(x[m], y[m], s=5, c=colour, lw=0, label=f"{name} ({m.sum()})")
    fly = oc == 2
    ax_g.scatter(x[~fly], y[~fly], s=4, c="lightgrey", lw=0, label="collides or breaks up")
    # From isotropy to the run's best flying gamma (all J of the run, not this slice),
    # so that a model whose flocks stay near 1/3 still shows its structure.
    top = float(np.nanmax(np.where(outcome(s) == 2, s.gamma_stats()[0], np.nan), initial=0.4))
    sc = ax_g.scatter(
        x[fly], y[fly], s=7, c=g[fly], cmap="viridis", vmin=1 / 3, vmax=max(0.4, top), lw=0
    )
    for ax in axes:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(*RATIO_LIM)
        ax.set_ylim(*RATIO_LIM)
        ax.set_xlabel("J1 / J3 (cohesion / separation)")
        ax.set_ylabel("J2 / J3 (alignment / separation)")
        if mark:
            _mark_optima(ax)
    return sc


def _phase(path: Path, config: Any, s: Samples) -> None:
    K = s.J.shape[1]
    if K == 3:
        fig, axes = _subplots(1, 2, figsize=(11, 5), layout="constrained")
        sc = _phase_panels((axes[0], axes[1]), s, np.ones(s.M, dtype=bool), mark=True)
        axes[0].legend(fontsize=7, loc="lower right", markerscale=1.5)
        axes[0].set_title("outcome over the T trials", fontsize=9)
        axes[1].set_title("gamma(1) where it flies", fontsize=9)
        fig.colorbar(sc, ax=axes[1], label="gamma(1)")
    else:
        # Topological: slices by tertiles of J4/J3 (global cohesion / separation).
        r4 = s.J[:, 3] / s.J[:, 2]
        cuts = np.quantile(r4, [0.0, 1 / 3, 2 / 3, 1.0])
        fig, axes = _subplots(2, 3, figsize=(15, 9), squeeze=False, layout="constrained")
        sc = None
        for c in range(3):
            hi_ok = r4 <= cuts[c + 1] if c == 2 else r4 < cuts[c + 1]
            sel = (r4 >= cuts[c]) & hi_ok
            sc = _phase_panels((axes[0, c], axes[1, c]), s, sel, mark=False)
            span = f"J4/J3 in [{cuts[c]:.2g}, {cuts[c + 1]:.2g}]"
            axes[0, c].set_title(f"{span}: outcome", fontsize=9)
            axes[1, c].set_title("gamma(1) where it flies", fontsize=9)
            axes[0, c].legend(fontsize=7, loc="lower right", markerscale=1.5)
        fig.colorbar(sc, ax=list(axes[1]), label="gamma(1)")
    fig.suptitle(_title(config, s.M), fontsize=9)
    fig.savefig(path, dpi=110, bbox_inches="tight")


def draw_all(out: Path, config: Any, s: Samples, a: Analysis) -> list[Path]:
    """Draw every figure of the run into `out`.

    Args:
        out: Directory.
        config: The NuConfig.
        s: The samples.
        a: Their analysis.

    Returns:
        The files written.
    """
    paths = [out / n for n in ("nu_survival.png", "nu_density.png", "nu_trials.png", "phase.png")]
    _survival(paths[0], config, a)
    _density(paths[1], config, a)
    _trials(paths[2], config, a)
    if s.J.shape[1] >= 3:
        _phase(paths[3], config, s)
    return [p for p in paths if p.exists()]
