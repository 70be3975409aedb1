"""The figure helpers of the targets: a PNG per figure, Mollweide maps, gamma(n) curves.

Figures are `matplotlib.figure.Figure` objects saved to files: no pyplot
state and no backend chosen (a PNG needs none), so importing a target opens
no window and changes no global matplotlib setting.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from optimizers.evaluation.stats import ISOTROPIC
from optimizers.experiments.reproduce.settings import STARLING, Settings

__all__ = [
    "errorbars",
    "figure",
    "mark_starlings",
    "mollweide",
    "plot_best_weights",
    "plot_gamma_n",
    "plot_generations",
    "plot_r3",
    "plot_structure",
]


@contextmanager
def figure(
    settings: Settings,
    name: str,
    *args: Any,
    written: list[str] | None = None,
    figsize: tuple[float, float] | None = None,
    **kwargs: Any,
) -> Iterator[tuple[Figure, Any]]:
    """Context manager: a new figure with subplots, saved as `<out>/<name>.png`.

    Args:
        settings: The run's settings (output directory).
        name: File stem of the PNG.
        *args: nrows, ncols of `Figure.subplots`.
        written: If given, the file name is appended to it.
        figsize: (width, height) in inches.
        **kwargs: Passed to `Figure.subplots` (sharex, squeeze, subplot_kw, ...).

    Yields:
        (fig, axes).
    """
    settings.out.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=figsize)
    axes = fig.subplots(*args, **kwargs)
    yield fig, axes
    fig.savefig(settings.out / f"{name}.png", dpi=110, bbox_inches="tight")
    if written is not None:
        written.append(f"{name}.png")


def mollweide(ax: Axes, phi: npt.ArrayLike, alpha: npt.ArrayLike, title: str) -> None:
    """Draw nearest-neighbour directions as a density map on a Mollweide axes.

    Args:
        ax: An axes made with projection="mollweide".
        phi: Latitudes in degrees (any shape).
        alpha: Longitudes in degrees, (phi, alpha) = (0, 0) the direction of motion.
        title: Axes title.
    """
    p = np.radians(np.ravel(phi))
    a = np.radians(np.ravel(alpha))
    # Equal-area bins (uniform in sin phi), so a uniform sphere gives a flat map.
    lon_edges = np.linspace(-np.pi, np.pi, 37)
    lat_edges = np.arcsin(np.linspace(-1.0, 1.0, 19))
    h, _, _ = np.histogram2d(a, p, bins=(lon_edges, lat_edges))
    density = h / max(h.mean(), 1e-300)  # 1 = isotropic
    mesh = ax.pcolormesh(lon_edges, lat_edges, density.T, cmap="viridis", shading="flat")
    ax.grid(True, alpha=0.3)
    # pad: clear of the 75-degree latitude label drawn above the map's top.
    ax.set_title(title, fontsize=9, pad=16)
    ax.tick_params(labelsize=6)
    ax.figure.colorbar(mesh, ax=ax, shrink=0.6, pad=0.02, label="density / isotropic")


def mark_starlings(ax: Axes) -> None:
    """Mark the empirical starling behaviour (SPEC section 7) on a gamma(n) plot."""
    n_c, sd = STARLING["n_c"], STARLING["n_c_sd"]
    ax.axvspan(n_c - sd, n_c + sd, color="tab:orange", alpha=0.12, lw=0)
    ax.plot(
        [1],
        [STARLING["gamma1_min"]],
        marker="^",
        color="tab:orange",
        ls="none",
        label="starlings: gamma(1) > 0.8; > 1/3 up to n = 6; n_c = 6.5 +- 0.9 (band)",
    )


def plot_gamma_n(ax: Axes, n: Sequence[int], curves: Sequence[tuple[str, Any, Any]]) -> None:
    """gamma(n) curves with error bars, the isotropic 1/3 line and the starling marks.

    Args:
        ax: Target axes.
        n: Ranks.
        curves: (label, gamma (len(n),), sem (len(n),)) per curve.
    """
    for label, g, e in curves:
        ax.errorbar(n, g, yerr=e, marker="o", ms=3, capsize=2, label=label)
    ax.axhline(ISOTROPIC, color="k", ls="--", lw=1, label="isotropic 1/3")
    mark_starlings(ax)
    ax.set_xlabel("neighbour rank n")
    ax.set_ylabel("gamma(n)")
    ax.legend(fontsize=7)


def errorbars(
    ax: Axes, y: Sequence[float], sem: Sequence[float], label: str, n: Sequence[float] | None = None
) -> None:
    """Y +- sem against n (default the ranks 1..len(y)), in the targets' one marker style."""
    x = list(range(1, len(y) + 1)) if n is None else n
    ax.errorbar(x, y, yerr=sem, marker="o", ms=3, capsize=2, label=label)


def plot_r3(
    ax: Axes,
    curves: Sequence[tuple[str, Any, Any]],
    title: str,
    *,
    legend_size: float = 8,
    title_size: float = 9,
) -> None:
    """R^3(n) curves (label, r3 (n_max,) in m^3, sem (n_max,)) of final states."""
    for label, r3, sem in curves:
        errorbars(ax, r3, sem, label)
    ax.set_xlabel("neighbour rank n")
    ax.set_ylabel("R^3(n) [m^3]")
    ax.legend(fontsize=legend_size)
    ax.set_title(title, fontsize=title_size)


def plot_structure(
    a0: Axes, a1: Axes, curves: Sequence[tuple[str, dict[str, Any]]], xlabel: str = "r [m]"
) -> None:
    """Gamma(r) on a0 and g(r) on a1 of (label, structure dict with r, Gamma, g and SEMs)."""
    for label, s in curves:
        a0.errorbar(s["r"], s["Gamma"], yerr=s["Gamma_sem"], ms=2, marker="o", label=label)
        a1.errorbar(s["r"], s["g"], yerr=s["g_sem"], ms=2, marker="o", label=label)
    a0.set_ylabel("Gamma(r) [m^-3]")
    a1.set_ylabel("g(r) [m^-3]")
    for a in (a0, a1):
        a.set_xlabel(xlabel)
        a.legend(fontsize=7)


def plot_generations(ax: Any, run: dict[str, Any], label: str) -> None:
    """Min / mean / max population fitness per generation of one run."""
    gens = run["generations"]
    g = [r["generation"] for r in gens]
    ax.fill_between(g, [r["min"] for r in gens], [r["max"] for r in gens], alpha=0.2)
    ax.plot(g, [r["max"] for r in gens], "-", label=f"{label} max")
    ax.plot(g, [r["mean"] for r in gens], "--", label=f"{label} mean")
    ax.plot(g, [r["min"] for r in gens], ":", label=f"{label} min")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def plot_best_weights(ax: Any, run: dict[str, Any], names: tuple[str, ...]) -> None:
    """The best J (scaled to max 1) and the max fitness per generation of one run."""
    gens = run["generations"]
    g = [r["generation"] for r in gens]
    ax.plot(g, [r["max"] for r in gens], "k-", lw=2, label="max gamma")
    for k, nm in enumerate(names):
        ax.plot(g, [r["best_J"][k] for r in gens], marker=".", label=nm)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
