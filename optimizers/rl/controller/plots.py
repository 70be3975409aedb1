"""Figures of the controller: learning curves and J(t) over held-out episodes."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from optimizers.rl.controller.heldout import Flight

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_j_t", "plot_learning_curves"]

_NAMES = ("J1 cohesion", "J2 alignment", "J3 separation")


def _figure(figsize: tuple[float, float]) -> Figure:
    # A Figure object saved to a file: no pyplot, no backend chosen for the user.
    from matplotlib.figure import Figure

    return Figure(figsize=figsize)


def plot_learning_curves(
    curves: Mapping[str, Sequence[Mapping[str, float]]],
    ref: Mapping[str, float],
    path: Path,
) -> None:
    """Held-out gamma(1) (+- SE), FC / break-up and training episodes against env steps.

    Args:
        curves: Run name -> its curve.csv rows.
        ref: J*'s summary on the same held-out trials (gamma, gamma_sem, fc, breakup).
        path: The PNG to write.
    """
    fig = _figure((16, 4.2))
    axes = fig.subplots(1, 3)
    for name, rows in curves.items():
        s = np.array([r["steps"] for r in rows])
        g = np.array([r["gamma"] for r in rows])
        e = np.array([r["gamma_sem"] for r in rows])
        (line,) = axes[0].plot(s, g, marker="o", ms=3, label=name)
        axes[0].fill_between(s, g - e, g + e, color=line.get_color(), alpha=0.2)
        axes[1].plot(s, [r["fc"] for r in rows], color=line.get_color(), label=f"{name} FC")
        axes[1].plot(s, [r["breakup"] for r in rows], color=line.get_color(), ls="--",
                     label=f"{name} break-up")  # fmt: skip
        axes[2].plot(s[1:], [r["train_gamma"] for r in rows[1:]], color=line.get_color(),
                     label=f"{name}: mean gamma_t")  # fmt: skip
        axes[2].plot(s[1:], [r["train_terminated"] for r in rows[1:]], color=line.get_color(),
                     ls=":", label=f"{name}: share terminated")  # fmt: skip
    for ax in axes[:1]:
        ax.axhline(ref["gamma"], color="k", lw=1, label="J* (constant)")
        ax.axhspan(ref["gamma"] - ref["gamma_sem"], ref["gamma"] + ref["gamma_sem"],
                   color="k", alpha=0.1)  # fmt: skip
    axes[0].set_ylabel("held-out gamma(1) of the deterministic policy")
    axes[1].set_ylabel("held-out share of trials")
    axes[2].set_ylabel("training episodes since the last evaluation")
    titles = ("held-out gamma(1) (+- SE)", "held-out collisions / break-ups", "training (biased)")
    for ax, title in zip(axes, titles, strict=True):
        ax.set_xlabel("env steps")
        ax.set_title(title)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def plot_j_t(flight: Flight, j_star: Sequence[float], path: Path, title: str = "") -> None:
    """The policy's weights J_k(t) and gamma_t(t) over held-out episodes.

    J_k(t) is averaged over agents (per-agent controllers, with the spread
    across agents of trial 0 as a band); the median over trials is drawn with
    its interquartile range, and trial 0 as a thin line; J* dashed.

    Args:
        flight: A recorded Flight (actions (T, M, K) or (T, M, N, K)).
        j_star: (K,) the constant optimum.
        path: The PNG to write.
        title: Figure title.
    """
    if flight.actions is None or flight.gamma_t is None:
        raise ValueError("plot_j_t needs a Flight flown with record=True")
    A = flight.actions.astype(np.float64)
    per_agent = A.ndim == 4
    Am = A.mean(axis=2) if per_agent else A  # (T, M, K)
    t = 0.1 * np.arange(1, A.shape[0] + 1)
    fig = _figure((13, 4.2))
    axes = fig.subplots(1, 2)
    for k in range(Am.shape[-1]):
        q25, med, q75 = np.percentile(Am[:, :, k], [25, 50, 75], axis=1)
        (line,) = axes[0].plot(t, med, label=f"{_NAMES[k]} (median over trials)")
        axes[0].fill_between(t, q25, q75, color=line.get_color(), alpha=0.2)
        axes[0].plot(t, Am[:, 0, k], color=line.get_color(), lw=0.6, alpha=0.8)
        if per_agent:
            sd = A[:, 0, :, k].std(axis=1)
            axes[0].fill_between(t, Am[:, 0, k] - sd, Am[:, 0, k] + sd,
                                 color=line.get_color(), alpha=0.1)  # fmt: skip
        axes[0].axhline(j_star[k], color=line.get_color(), ls="--", lw=1)
    axes[0].set_ylabel("J_k(t)" + (" (mean over agents)" if per_agent else ""))
    axes[0].set_title("weights set by the policy (dashed: J*; thin: trial 0)")
    g = flight.gamma_t
    q25, med, q75 = np.percentile(g, [25, 50, 75], axis=1)
    axes[1].plot(t, med, color="k", label="median over trials")
    axes[1].fill_between(t, q25, q75, color="k", alpha=0.15)
    axes[1].plot(t, g[:, 0], color="C3", lw=0.7, label="trial 0")
    axes[1].set_ylabel("gamma_t(1)")
    axes[1].set_title("anisotropy of the flock")
    for ax in axes:
        ax.set_xlabel("t (s)")
        ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
