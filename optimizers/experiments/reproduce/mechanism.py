"""Why the faithful topological model collides: first-contact diagnostics per reading.

A feasibility study outside the project reported mechanism numbers; this target
measures them on our own seeds, stepping the one physics implementation
(`flock_env.dynamics.simulate`) frame by frame. Nothing of the model is
re-implemented here: the separation direction is read from the kernel itself
(see `separation_directions`).

For each reading of `READINGS`, `settings.side` trials are run, trial t with the
t-th weight vector of the topological survey (cycled), at every frame until
the end of the observation. Recorded per trial:

- the first contact (the first frame with a pair closer than BL) and its pair
  (i, j), the closest pair of that frame;
- its geometry, from the angle theta between the two velocities at contact:
  head-on theta > 135 deg; oblique 30 < theta <= 135 deg; near-parallel
  theta <= 30 deg, split into overtaking (the pair's separation vector within
  45 deg of their mean heading: one comes from behind) and side-by-side (the
  rest: a lateral drift). These classes are our definitions; the study's
  are not given;
- for both agents of the pair, the separation v_MS 10 frames before contact
  (or at frame 0 for earlier contacts): inactive (zero), or its cosine with
  the direction to the partner (> 0: it points toward the partner);
- |r0| of both agents, against the share of all agents with |r0| < 0.2 m
  (the chance that a random pair holds one is 1 - (1 - p)^2);
- at the first breaking-up, |r0| of the agent farthest from the centre;
- the speed spread sd_i |V_i| / mean_i |V_i| at every frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from flock_env import measures
from flock_env.dynamics import simulate
from flock_env.params import TopologicalParams
from optimizers.experiments.reproduce import common
from optimizers.experiments.reproduce.topological import READINGS as SURVEY_READINGS
from optimizers.experiments.reproduce.topological import survey_weights

NAME = "topological-mechanism"
FILE = "topological_mechanism"

Array = npt.NDArray[np.float64]

#: Readings diagnosed: the faithful one, each switch of the collision-free
#: reading alone, and the triple.
READINGS: tuple[str, ...] = (
    "faithful",
    "speed_rule=all_nc",
    "separation=inverse_distance",
    "r0_std=0",
    "collision-free",
)

#: Frames before contact at which the separation is examined.
LOOKBACK = 10

#: |r0| below which an agent counts as "small-r0" (m).
SMALL_R0 = 0.2

GEOMETRIES = ("head-on", "oblique", "overtaking", "side-by-side")


def separation_directions(X: Array, V: Array, r0: Array, params: TopologicalParams) -> Array:
    """unit(v_MS) of every agent, read from one kernel frame with only the separation.

    With J = (0, 0, 1, 0) the steering vector is b = v_MS (a unit vector or 0)
    and with eta = 0 the new heading is unit(b); the new velocity is the
    speed times that heading, so its direction is v_MS and it is zero exactly
    where no separation acts. This uses the project's kernel as the only
    definition of v_MS.

    Args:
        X: (B, N, 3) positions in m.
        V: (B, N, 3) velocities in m per frame.
        r0: (B, N) separation base radii in m.
        params: The reading's parameters.

    Returns:
        (B, N, 3) unit vectors, zero where the separation is inactive.
    """
    J = np.zeros((X.shape[0], 4))
    J[:, 2] = 1.0
    run = simulate(X, V, J, params.replace(eta=0.0), 1, r0=r0)
    return measures.unit(run.V)


def _classify(xi: Array, xj: Array, vi: Array, vj: Array) -> str:
    """Geometry class of a contact from positions and velocities of the pair (module doc)."""
    ui, uj = measures.unit(vi), measures.unit(vj)
    theta = np.degrees(np.arccos(np.clip(float(ui @ uj), -1.0, 1.0)))
    if theta > 135.0:
        return "head-on"
    if theta > 30.0:
        return "oblique"
    heading = measures.unit(ui + uj)
    along = abs(float(measures.unit(xj - xi) @ heading))
    return "overtaking" if along > np.cos(np.radians(45.0)) else "side-by-side"


@dataclass
class _Watch:
    """What `diagnose` collects at each first contact and each breaking-up."""

    geometry: list[str] = field(default_factory=list)
    sep_inactive: int = 0
    sep_cos: list[float] = field(default_factory=list)
    pair_r0: list[tuple[float, float]] = field(default_factory=list)
    breakup_r0: list[float] = field(default_factory=list)

    def contacts(
        self,
        new: npt.NDArray[np.int64],
        X: Array,
        V: Array,
        before: tuple[Array, Array],
        r0: Array,
        params: TopologicalParams,
    ) -> None:
        """Trials `new` touched this frame: the closest pair's geometry, r0s, separation."""
        Xb, Vb = before
        u = separation_directions(Xb[new], Vb[new], r0[new], params)
        for k, b in enumerate(new):
            d = measures.pairwise_distances(X[b])
            np.fill_diagonal(d, np.inf)
            i, j = np.unravel_index(int(np.argmin(d)), d.shape)
            self.geometry.append(_classify(X[b, i], X[b, j], V[b, i], V[b, j]))
            self.pair_r0.append((abs(float(r0[b, i])), abs(float(r0[b, j]))))
            for a, p in ((i, j), (j, i)):
                if not np.any(u[k, a]):
                    self.sep_inactive += 1
                else:
                    to_partner = measures.unit(Xb[b, p] - Xb[b, a])
                    self.sep_cos.append(float(u[k, a] @ to_partner))

    def breakups(self, gone: npt.NDArray[np.int64], X: Array, r0: Array) -> None:
        """Trials `gone` broke up this frame: |r0| of the agent farthest from the centre."""
        for b in gone:
            far = int(np.argmax(np.linalg.norm(X[b] - X[b].mean(axis=0), axis=1)))
            self.breakup_r0.append(abs(float(r0[b, far])))


def diagnose(
    params: TopologicalParams, Js: Array, seeds: list[int], settings: common.Settings, desc: str
) -> dict[str, Any]:
    """Run the trials frame by frame and collect the first-contact diagnostics.

    Args:
        params: The reading's parameters.
        Js: (M, 4) weights, one per trial.
        seeds: M trial seeds.
        settings: The run's settings (progress bar).
        desc: Progress-bar label.

    Returns:
        JSON-ready dict of the reading's diagnostics (module docstring).
    """
    X, V, r0 = common.trial_states(params, seeds)
    M = X.shape[0]
    F = params.frames_per_observation
    history: list[tuple[Array, Array]] = [(X, V)]  # the last LOOKBACK + 1 states
    contact = np.full(M, -1)
    broke = np.full(M, -1)
    w = _Watch()
    spread = np.empty((F + 1, M))
    s = np.linalg.norm(V, axis=2)
    spread[0] = s.std(axis=1) / s.mean(axis=1)
    bar = common.progress_bar(F, desc, settings.progress)
    try:
        for f in range(1, F + 1):
            run = simulate(X, V, Js, params, 1, r0=r0)
            X, V = run.X, run.V
            s = np.linalg.norm(V, axis=2)
            spread[f] = s.std(axis=1) / np.maximum(s.mean(axis=1), 1e-300)
            history.append((X, V))
            if len(history) > LOOKBACK + 1:
                history.pop(0)
            new = np.flatnonzero((contact < 0) & (run.min_nn[:, 0] < params.body_length))
            if new.size:
                contact[new] = f
                w.contacts(new, X, V, history[0], r0, params)  # LOOKBACK frames before
            gone = np.flatnonzero((broke < 0) & (run.radius[:, 0] > params.break_radius))
            broke[gone] = f
            w.breakups(gone, X, r0)
            bar.update(1)
    finally:
        bar.close()
    geometry, sep_inactive, pair_r0, breakup_r0 = (
        w.geometry,
        w.sep_inactive,
        w.pair_r0,
        w.breakup_r0,
    )
    counts = {g: geometry.count(g) for g in GEOMETRIES}
    n_contact = len(geometry)
    p_small = float(np.mean(np.abs(r0) < SMALL_R0))
    small_pairs = sum(min(a, b) < SMALL_R0 for a, b in pair_r0)
    cos = np.asarray(w.sep_cos)
    frames = contact[contact > 0]
    times = np.arange(F + 1) / params.frame_rate
    spread_mean = spread.mean(axis=1)
    at = {
        f"{t:g}": float(spread_mean[min(round(t * params.frame_rate), F)]) for t in (0, 0.1, 1, 8)
    }
    return {
        "trials": M,
        "contacts": n_contact,
        "fc": n_contact / M,
        "median_first_contact_frame": float(np.median(frames)) if frames.size else None,
        "median_first_contact_s": float(np.median(frames)) / params.frame_rate
        if frames.size
        else None,
        "geometry_counts": counts,
        "geometry_shares": {g: c / n_contact if n_contact else None for g, c in counts.items()},
        "separation_agents": 2 * n_contact,
        "separation_inactive_share": sep_inactive / (2 * n_contact) if n_contact else None,
        "separation_toward_partner_share": float(np.mean(cos > 0)) if cos.size else None,
        "separation_cos": cos.tolist(),
        "small_r0_pair_share": small_pairs / n_contact if n_contact else None,
        "small_r0_pair_chance": 1.0 - (1.0 - p_small) ** 2,
        "small_r0_agent_share": p_small,
        "pair_abs_r0": [list(p) for p in pair_r0],
        "all_abs_r0_mean": float(np.abs(r0).mean()),
        "breakups": len(breakup_r0),
        "breakup_abs_r0": breakup_r0,
        "breakup_abs_r0_mean": float(np.mean(breakup_r0)) if breakup_r0 else None,
        "speed_spread_at_s": at,
        "speed_spread_t": times[::10].tolist(),
        "speed_spread": spread_mean[::10].tolist(),
    }


def run(settings: common.Settings) -> dict[str, Any]:
    """Diagnose every reading of READINGS; write topological_mechanism.json and its figure.

    Args:
        settings: The run's settings (`side` trials per reading).

    Returns:
        {"readings": {name: diagnostics}, "figures": [...]}.
    """
    timer = common.Timer()
    stem = settings.stem(FILE)
    overrides = dict(SURVEY_READINGS)
    Js_all = survey_weights(settings)
    M = settings.side
    Js = Js_all[np.arange(M) % Js_all.shape[0]]
    seeds = common.experiment_seeds(settings.seed, "topological/mechanism", M)
    out: dict[str, Any] = {}
    for name in READINGS:
        params = common.model_params("topological", settings, **overrides[name])
        out[name] = {
            "reading_params": overrides[name],
            **diagnose(params, Js, seeds, settings, name),
        }
    payload: dict[str, Any] = {
        "readings": out,
        "weights": "the topological survey's J, cycled over the trials",
        "lookback_frames": LOOKBACK,
        "small_r0": SMALL_R0,
        "study": {  # the study's numbers, to confirm or refute
            "faithful_fc": 1.0,
            "median_first_contact_frame": 18,
            "geometry_shares": {"oblique": 0.56, "head-on": 0.09, "overtaking": 0.20},
            "separation_inactive_share": 0.34,
            "separation_toward_partner_share": 0.56,
            "small_r0_pair_share": 0.43,
            "small_r0_pair_chance": 0.23,
            "speed_spread_faithful": [0.10, 0.13],
            "speed_spread_all_nc_after_0.1s": 0.01,
        },
    }
    payload["figures"] = _plot(settings, payload, stem)
    common.write_json(settings, stem, payload, timer.seconds)
    return payload


def _plot(settings: common.Settings, payload: dict[str, Any], stem: str) -> list[str]:
    written: list[str] = []
    rd = payload["readings"]
    names = list(rd)
    with common.figure(settings, stem, 2, 2, figsize=(11, 8), written=written) as (fig, axes):
        ax = axes[0][0]
        y = np.arange(len(names))
        left = np.zeros(len(names))
        for g in GEOMETRIES:
            share = np.array([rd[n]["geometry_shares"][g] or 0.0 for n in names])
            frac = share * np.array([rd[n]["fc"] for n in names])
            ax.barh(y, frac, left=left, label=g)
            left += frac
        ax.set_yticks(
            y, [f"{n} ({rd[n]['contacts']}/{rd[n]['trials']})" for n in names], fontsize=7
        )
        ax.invert_yaxis()
        ax.set_xlim(0, 1)
        ax.set_xlabel("share of trials, by first-contact geometry")
        ax.legend(fontsize=7)
        ax.set_title("first contacts (bar length = FC, every-frame check)", fontsize=9)
        ax = axes[0][1]
        bins = np.linspace(-1, 1, 21)
        for n in names:
            c = rd[n]["separation_cos"]
            if c:
                inactive = rd[n]["separation_inactive_share"]
                ax.hist(
                    c, bins=bins, histtype="step", density=True,
                    label=f"{n}: inactive {100 * inactive:.0f}%",
                )  # fmt: skip
        ax.axvline(0, color="k", lw=0.8)
        ax.set_xlabel(
            f"cos(v_MS, direction to the partner), {payload['lookback_frames']} frames "
            "before contact"
        )
        ax.set_ylabel("density (> 0: toward the partner)")
        ax.legend(fontsize=6)
        ax.set_title("separation of the colliding agents", fontsize=9)
        ax = axes[1][0]
        bins = np.linspace(0, 3, 31)
        for n in names:
            pr = np.ravel(rd[n]["pair_abs_r0"])
            if (
                pr.size
                and rd[n]["reading_params"].get("r0_std", None) != 0.0
                and n != "collision-free"
            ):
                ax.hist(pr, bins=bins, histtype="step", density=True, label=f"{n}: colliding pairs")
        for n in names:
            br = rd[n]["breakup_abs_r0"]
            if br and n == "faithful":
                ax.hist(br, bins=bins, histtype="step", density=True, ls="--",
                        label=f"{n}: farthest agent at break-up")  # fmt: skip
        # |r0| of all agents under r0 ~ N(R0, r0_std): folded normal density.
        p = common.model_params("topological", settings)
        r = np.linspace(0, 3, 301)
        dens = sum(np.exp(-0.5 * ((s * r - p.R0) / p.r0_std) ** 2) for s in (1.0, -1.0)) / (
            p.r0_std * np.sqrt(2 * np.pi)
        )
        ax.plot(r, dens, "k:", label=f"all agents, |N({p.R0}, {p.r0_std})|")
        ax.axvline(SMALL_R0, color="gray", lw=0.8)
        ax.set_xlabel("|r0| [m]")
        ax.set_ylabel("density")
        ax.legend(fontsize=6)
        ax.set_title("|r0| of colliding pairs and of break-up agents", fontsize=9)
        ax = axes[1][1]
        for n in names:
            ax.plot(rd[n]["speed_spread_t"], rd[n]["speed_spread"], label=n)
        ax.set_yscale("log")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("speed spread sd|V| / mean|V| (mean over trials)")
        ax.legend(fontsize=6)
        ax.set_title("speed spread over time", fontsize=9)
        fig.suptitle(
            f"topological mechanism diagnostics, {payload['readings'][names[0]]['trials']} trials "
            "per reading (survey J cycled)",
            fontsize=10,
        )
        fig.tight_layout()
    return written
