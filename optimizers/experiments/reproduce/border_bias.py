"""The border-bias experiments of the paper's Appendix B (Figs. border1 and border).

No dynamics: static, uniformly random point sets whose neighbour directions are
isotropic by construction, so the true gamma(n) is 1/3 and any deviation is
border bias.

(a) Multiple-trial method (Fig. border1): 1200 agents uniform in a 7:3:1 box,
    all moving along the shortest side, along the longest side, or along a
    random direction drawn per trial (uniform on the sphere). The paper:
    gamma != 1/3 for the two fixed headings, 1/3 for random headings averaged
    over 1000 trials.
(b) Sphere extraction (Fig. border): 100 agents uniform in a prolate ellipsoid
    moving along its major axis, gamma(n) for n up to 25 with the plain
    estimator and with the border methods of flock_env.measures. The paper:
    plain drifts from 1/3 as n grows, sphere extraction stays at 1/3 (1000 runs).
    The paper does not give the ellipsoid's axes; ELLIPSOID_AXES is this
    project's choice (a documented deviation).

Each trial is a fresh point set; `settings.trials` trials per condition.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flock_env import measures
from optimizers.experiments.reproduce import common

NAME = "border-bias"
FILE = "border_bias"

#: Box sides (x, y, z) in m, ratio 7:3:1; x is the longest, z the shortest side.
BOX_SIDES: tuple[float, float, float] = (7.0, 3.0, 1.0)
BOX_AGENTS = 1200
#: Semi-axes of the ellipsoid (x along the motion is the major one), in m.
ELLIPSOID_AXES: tuple[float, float, float] = (2.0, 1.0, 1.0)
ELLIPSOID_AGENTS = 100
#: Border methods compared on the ellipsoid.
BORDERS: tuple[str, ...] = ("none", "sphere", "sphere_only", "hanisch")
_CHUNK = 25  # point sets per batched gamma call


def _box(rng: np.random.Generator, m: int, n_agents: int) -> np.ndarray:
    return rng.uniform(0.0, 1.0, (m, n_agents, 3)) * np.asarray(BOX_SIDES)


def _ellipsoid(rng: np.random.Generator, m: int, n_agents: int) -> np.ndarray:
    # Uniform in the unit ball (direction x radius^(1/3)), then stretched.
    d = rng.normal(size=(m, n_agents, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    r = rng.uniform(0.0, 1.0, (m, n_agents, 1)) ** (1.0 / 3.0)
    return d * r * np.asarray(ELLIPSOID_AXES)


def _headings(rng: np.random.Generator, m: int, kind: str) -> np.ndarray:
    if kind == "shortest":
        return np.tile([0.0, 0.0, 1.0], (m, 1))
    if kind == "longest":
        return np.tile([1.0, 0.0, 0.0], (m, 1))
    h = rng.normal(size=(m, 3))
    return h / np.linalg.norm(h, axis=-1, keepdims=True)


def _gamma_trials(
    make: Any,
    n_agents: int,
    heading: str,
    border: str,
    m: int,
    n_max: int,
    rng: np.random.Generator,
    bar: Any,
) -> np.ndarray:
    """(m, n_max) gamma(n) of m fresh point sets (NaN where dropped)."""
    out = np.empty((m, n_max))
    for s in range(0, m, _CHUNK):
        k = min(_CHUNK, m - s)
        X = make(rng, k, n_agents)
        V = np.broadcast_to(_headings(rng, k, heading)[:, None, :], X.shape)
        out[s : s + k] = measures.gamma_profile(X, V, n_max=n_max, border=border)
        bar.update(k)
    return out


def _summary(g: np.ndarray) -> dict[str, Any]:
    mean, sem, _ = common.mean_sem(g, axis=0)
    dev = np.abs(mean - common.ISOTROPIC) / np.where(sem > 0, sem, np.nan)
    return {
        "gamma": mean.tolist(),
        "gamma_sem": sem.tolist(),
        "dropped": np.isnan(g).sum(axis=0).tolist(),
        "max_abs_deviation": float(np.nanmax(np.abs(mean - common.ISOTROPIC))),
        "max_deviation_in_sem": float(np.nanmax(dev)) if np.isfinite(dev).any() else None,
    }


def run(settings: common.Settings) -> dict[str, Any]:
    """Run both experiments; write border_bias.json and border_bias.png.

    Args:
        settings: The run's settings.

    Returns:
        {"box": {"shortest", "longest", "random"}, "ellipsoid": {border: ...}, ...}.
    """
    timer = common.Timer()
    m = settings.trials
    nm = min(settings.n_max, ELLIPSOID_AGENTS - 1)
    payload: dict[str, Any] = {
        "n": list(range(1, nm + 1)),
        "box_sides": list(BOX_SIDES),
        "box_agents": BOX_AGENTS,
        "ellipsoid_axes": list(ELLIPSOID_AXES),
        "ellipsoid_agents": ELLIPSOID_AGENTS,
        "trials": m,
        "box": {},
        "ellipsoid": {},
    }
    bar = common.progress_bar(m * (3 + len(BORDERS)), "border bias", settings.progress)
    try:
        for heading in ("shortest", "longest", "random"):
            rng = np.random.default_rng(common.experiment_seeds(settings.seed, f"box/{heading}", 1))
            g = _gamma_trials(_box, BOX_AGENTS, heading, "none", m, nm, rng, bar)
            payload["box"][heading] = _summary(g)
        for border in BORDERS:
            # The same point sets for every border method (same stream).
            rng = np.random.default_rng(common.experiment_seeds(settings.seed, "ellipsoid", 1))
            g = _gamma_trials(_ellipsoid, ELLIPSOID_AGENTS, "longest", border, m, nm, rng, bar)
            payload["ellipsoid"][border] = _summary(g)
    finally:
        bar.close()
    payload["paper"] = {
        "box": "shortest and longest: gamma != 1/3; random headings: 1/3 (1000 trials)",
        "ellipsoid": "plain drifts from 1/3 as n grows; sphere extraction stays at 1/3",
    }
    figures: list[str] = []
    n = payload["n"]
    with common.figure(settings, settings.stem(FILE), 1, 2, figsize=(11, 4), written=figures) as (
        _fig,
        (a0, a1),
    ):
        for heading, lbl in (
            ("shortest", "along the shortest side"),
            ("longest", "along the longest side"),
            ("random", "random heading per trial"),
        ):
            s = payload["box"][heading]
            a0.errorbar(n, s["gamma"], yerr=s["gamma_sem"], marker="o", ms=3, capsize=2, label=lbl)
        a0.set_title(f"(a) {BOX_AGENTS} agents uniform in a 7:3:1 box, {m} trials", fontsize=9)
        for border in BORDERS:
            s = payload["ellipsoid"][border]
            a1.errorbar(
                n,
                s["gamma"],
                yerr=s["gamma_sem"],
                marker="o",
                ms=3,
                capsize=2,
                label=f"border={border}",
            )
        a1.set_title(
            f"(b) {ELLIPSOID_AGENTS} agents uniform in an ellipsoid "
            f"{ELLIPSOID_AXES}, moving along the major axis, {m} trials",
            fontsize=9,
        )
        for a in (a0, a1):
            a.axhline(common.ISOTROPIC, color="k", ls="--", lw=1)
            a.set_xlabel("neighbour rank n")
            a.set_ylabel("gamma(n)")
            a.legend(fontsize=7)
    payload["figures"] = figures
    common.write_json(settings, settings.stem(FILE), payload, timer.seconds)
    return payload
