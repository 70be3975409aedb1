"""The figures of a run and of a comparison, built as matplotlib Figures (Agg, never shown).

Each function builds one Figure and returns it; the caller saves and closes it
(`save`). Keeping the drawing here, apart from the bookkeeping of
`optimizers.runs.rundir` and `optimizers.experiments.compare`, lets the tests read back what a
figure holds: one labelled line per optimiser it names, the held-out marker
outside the legend, whole-number generation ticks.

    run_convergence_figure   best feasible search gamma(1) against episodes,
                             and the recommendation's held-out gamma
    ga_generation_figures    the GA's min / mean / max gamma(1) and best J per generation
    compare_convergence_figure  median best feasible gamma(1) over seeds per optimiser
    evaluation_figures       gamma(n), R^3(n) and the angular map of one weight vector
                             (`flock-opt evaluate`)

This is the only module of the optimiser side that imports matplotlib, and
only inside its functions; it builds `matplotlib.figure.Figure` objects
directly, so it never selects a backend or touches pyplot's global state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.evaluation.stats import ISOTROPIC

__all__ = [
    "compare_convergence_figure",
    "evaluation_figures",
    "ga_generation_figures",
    "run_convergence_figure",
    "save",
]


def _figure(figsize: tuple[float, float]) -> Any:
    """A Figure outside pyplot: no backend is chosen, no window, no global state."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize)


def _subplots(figsize: tuple[float, float]) -> tuple[Any, Any]:
    fig = _figure(figsize)
    return fig, fig.add_subplot(111)


def save(fig: Any, path: Path, **kwargs: Any) -> Path:
    """Write the figure (legends outside the axes included) as PNG; nothing to close.

    Args:
        fig: A Figure of this module.
        path: The file.
        **kwargs: Further `savefig` arguments (default dpi=110, bbox_inches="tight").
    """
    fig.savefig(path, **{"dpi": 110, "bbox_inches": "tight", **kwargs})
    return path


def _legend_outside(ax: Any) -> None:
    """The legend to the right of the axes, where it hides no data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)


def run_convergence_figure(
    episodes: Sequence[int],
    best: Sequence[float],
    heldout: tuple[float, float] | None,
    title: str,
) -> Any:
    """Best feasible search fitness so far against episodes, and the held-out headline.

    Args:
        episodes: (m,) episodes after each search evaluation since the first feasible one.
        best: (m,) best feasible fitness gamma(1) so far at those episodes.
        heldout: (gamma, sem) of the recommendation on held-out trials, drawn at
            the last episode with a 95% interval; None to leave it out.
        title: Title prefix.

    Returns:
        The Figure.
    """
    fig, ax = _subplots((6, 4))
    if len(episodes):
        ax.step(episodes, best, where="post", label="best feasible search gamma(1)")
    else:
        ax.plot([], [], label="no feasible search evaluation")
    if heldout is not None and math.isfinite(heldout[0]):
        x = episodes[-1] if len(episodes) else 0
        ax.errorbar(
            [x],
            [heldout[0]],
            yerr=[1.96 * heldout[1]],
            fmt="o",
            color="C3",
            capsize=3,
            label="recommendation, held-out (95% CI)",
        )
    ax.axhline(ISOTROPIC, color="grey", lw=0.8, ls="--", label="isotropy 1/3")
    ax.set_xlabel("simulated episodes")
    ax.set_ylabel("gamma(1)")
    ax.set_title(f"{title} convergence".strip(), fontsize=10)
    _legend_outside(ax)
    return fig


def ga_generation_figures(generations: Sequence[dict[str, Any]], title: str) -> tuple[Any, Any]:
    """The GA's per-generation records: (gamma figure, best-J figure).

    Args:
        generations: Records with keys "generation", "min", "mean", "max"
            (fitness of U) and "best_x" (the best J of U).
        title: Title prefix.

    Returns:
        (fig_gamma, fig_weights), with whole-number generation ticks.
    """
    from matplotlib.ticker import MaxNLocator

    g = [int(d["generation"]) for d in generations]
    fig_g, ax = _subplots((6, 4))
    for key, style in (("max", "-"), ("mean", "--"), ("min", ":")):
        ax.plot(g, [float(d[key]) for d in generations], style, marker=".", label=f"{key} of U")
    ax.set_xlabel("generation (0 = after the initialisation)")
    ax.set_ylabel("gamma(1)")
    ax.set_title(f"{title} gamma per generation".strip(), fontsize=10)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    _legend_outside(ax)

    best_x = np.array([np.asarray(d["best_x"], dtype=float) for d in generations])
    scaled = best_x / np.max(best_x, axis=1, keepdims=True)
    fig_w, ax = _subplots((6, 4))
    ax.plot(g, [float(d["max"]) for d in generations], "k-", marker=".", label="maximum gamma")
    for k in range(scaled.shape[1]):
        ax.plot(g, scaled[:, k], marker=".", label=f"J{k + 1} (max J = 1)")
    ax.set_xlabel("generation (0 = after the initialisation)")
    ax.set_ylabel("value")
    ax.set_title(f"{title} best J of U per generation".strip(), fontsize=10)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    _legend_outside(ax)
    return fig_g, fig_w


def compare_convergence_figure(
    curves: Sequence[tuple[str, npt.NDArray[np.float64], npt.NDArray[np.float64]]],
    grid: npt.NDArray[np.float64],
    threshold: float,
    title: str,
) -> Any:
    """Best feasible search gamma(1) against episodes, one colour per optimiser.

    Every optimiser gets a legend entry and at least one line: the median over
    its seeds (thick) where at least half of them had a feasible evaluation,
    and each seed's own curve (thin) so that an optimiser whose median is
    undefined (e.g. 1 of 2 seeds never feasible) is still drawn. An optimiser
    with no feasible evaluation at all is named in the legend as such.

    Args:
        curves: (label, per-run curves (m, g) with -inf before the first
            feasible evaluation and NaN beyond the run's last evaluation,
            last episode of each run (m,)) per optimiser.
        grid: (g,) the episode grid.
        threshold: gamma of the threshold line.
        title: Title.

    Returns:
        The Figure.
    """
    fig, ax = _subplots((7, 4.5))
    for i, (label, runs, _last) in enumerate(curves):
        color = f"C{i % 10}"
        finite = np.where(np.isfinite(runs), runs, np.nan)
        n_feasible = int(np.sum(np.any(np.isfinite(runs), axis=1)))
        m = runs.shape[0]
        if n_feasible == 0:
            ax.plot([], [], color=color, label=f"{label} ({m} seeds): no feasible evaluation")
            continue
        for row in finite:
            ax.plot(grid, row, color=color, lw=0.7, alpha=0.45)
        with np.errstate(invalid="ignore"):
            med = np.percentile(np.where(np.isnan(runs), -np.inf, runs), 50, axis=0)
        med = np.where(np.isfinite(med) & np.any(~np.isnan(runs), axis=0), med, np.nan)
        note = "" if n_feasible == m else f", {n_feasible}/{m} seeds feasible"
        ax.plot(grid, med, color=color, lw=2.0, label=f"{label} (median of {m} seeds{note})")
    ax.axhline(ISOTROPIC, color="grey", ls="--", lw=0.8, label="isotropy 1/3")
    ax.axhline(threshold, color="grey", ls=":", lw=0.8, label=f"threshold {threshold:g}")
    ax.set_xlabel("simulated episodes (1600-frame observations)")
    ax.set_ylabel("best feasible search gamma(1) so far")
    ax.set_title(f"{title}: thin lines = seeds, thick = median", fontsize=10)
    _legend_outside(ax)
    return fig


def evaluation_figures(stats: Any, title: str) -> dict[str, Any]:
    """The figures of `flock-opt evaluate` for one weight vector.

    Args:
        stats: optimizers.evaluation.objective.WeightStats (n, gamma, gamma_sem, r3: (n_max,);
            X, V: final states (M, N, 3) in m and m per frame).
        title: Title of the gamma(n) and R^3(n) plots.

    Returns:
        {"gamma_n": gamma(n) with 95% CI bars, "r3": R^3(n) in m^3,
        "angular_map": Mollweide map of nearest-neighbour directions}.
    """
    from flock_env import measures

    n = stats.n
    fig_g, ax = _subplots((6, 4))
    ax.errorbar(n, stats.gamma, yerr=1.96 * stats.gamma_sem, fmt="o-", capsize=3,
                label="gamma(n), 95% CI")  # fmt: skip
    ax.axhline(ISOTROPIC, color="grey", ls="--", lw=0.8, label="isotropy 1/3")
    ax.set_xlabel("n (n-th nearest neighbour)")
    ax.set_ylabel("gamma(n)")
    ax.set_title(title, fontsize=9)
    ax.legend()
    fig_g.tight_layout()

    fig_r, ax = _subplots((6, 4))
    ax.plot(n, stats.r3, "o-")
    ax.set_xlabel("n")
    ax.set_ylabel("R^3(n) (m^3), final states")
    ax.set_title(title, fontsize=9)
    fig_r.tight_layout()

    phi, alpha = measures.angular_map(stats.X, stats.V)  # degrees, (M, N)
    fig_a = _figure((7, 4))
    ax = fig_a.add_subplot(111, projection="mollweide")
    ax.scatter(np.radians(alpha.ravel()), np.radians(phi.ravel()), s=2, alpha=0.3)
    ax.grid(True)
    ax.set_title(
        f"nearest-neighbour directions (x = heading), {stats.trials} trials' final states",
        fontsize=9,
    )
    fig_a.tight_layout()
    return {"gamma_n": fig_g, "r3": fig_r, "angular_map": fig_a}
