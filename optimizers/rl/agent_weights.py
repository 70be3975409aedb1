"""How agent-dependent weights J^(i) depend on the agent's place in the flock.

Only the ratios of an agent's weights matter (SPEC section 2), so each agent's
weights are read as shares J_k^(i) / sum_k' J_k'^(i), against its position
angle in the flock frame: theta from the heading h (0 front, 180 back) and
phi, the azimuth around h from the side axis s towards the up axis u. Bins are
equal-area (uniform in cos theta).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["position_angles", "theta_phi_maps", "theta_profile", "weight_shares"]

THETA_BINS = 12
PHI_BINS = 24


def position_angles(
    rel: npt.NDArray[np.floating],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Position angles in the flock frame: (cos theta, phi in degrees).

    Args:
        rel: (..., 3) position relative to the centre, components along (h, s, u).

    Returns:
        (cos theta (...), phi (...) in [-180, 180]).
    """
    r = np.linalg.norm(rel, axis=-1)
    cos_t = np.divide(rel[..., 0], r, out=np.zeros_like(r, dtype=np.float64), where=r > 0)
    phi = np.degrees(np.arctan2(rel[..., 2], rel[..., 1]))
    return np.clip(cos_t, -1.0, 1.0), phi


def weight_shares(actions: npt.NDArray[np.floating]) -> npt.NDArray[np.float64]:
    """J_k / sum_k J_k per agent (1/K where all weights are 0), shape as actions (..., K)."""
    a = np.asarray(actions, dtype=np.float64)
    s = a.sum(axis=-1, keepdims=True)
    return np.divide(a, s, out=np.full_like(a, 1.0 / a.shape[-1]), where=s > 0)


def theta_phi_maps(
    actions: npt.NDArray[np.floating], rel: npt.NDArray[np.floating]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Mean share of each weight per (phi, cos theta) bin.

    Args:
        actions: (..., K) weights of every agent and step.
        rel: (..., 3) their positions in the flock frame (same leading shape).

    Returns:
        (phi edges (PHI_BINS + 1,) in degrees, cos theta edges (THETA_BINS + 1,),
        means (K, PHI_BINS, THETA_BINS), NaN in empty bins).
    """
    sh = weight_shares(actions).reshape(-1, np.shape(actions)[-1])
    cos_t, phi = position_angles(np.reshape(rel, (-1, 3)))
    t_edges = np.linspace(-1.0, 1.0, THETA_BINS + 1)
    p_edges = np.linspace(-180.0, 180.0, PHI_BINS + 1)
    count, _, _ = np.histogram2d(phi, cos_t, bins=[p_edges, t_edges])
    means = []
    for k in range(sh.shape[1]):
        tot, _, _ = np.histogram2d(phi, cos_t, bins=[p_edges, t_edges], weights=sh[:, k])
        means.append(np.divide(tot, count, out=np.full_like(tot, np.nan), where=count > 0))
    return p_edges, t_edges, np.array(means)


def theta_profile(
    actions: npt.NDArray[np.floating], rel: npt.NDArray[np.floating]
) -> dict[str, Any]:
    """The front-to-back profile of the shares and their spread over agents.

    Args:
        actions: (S, M, N, K) weights of every step, trial and agent.
        rel: (S, M, N, 3) positions in the flock frame.

    Returns:
        {"cos_theta_bins": (THETA_BINS,) bin centres, "profile": (K, THETA_BINS)
        mean share, "agents_per_bin": (THETA_BINS,), "spread": (K,) mean over
        steps and trials of the std over agents of the share}.
    """
    K = np.shape(actions)[-1]
    sh = weight_shares(actions).reshape(-1, K)
    cos_t, _ = position_angles(np.reshape(rel, (-1, 3)))
    t_edges = np.linspace(-1.0, 1.0, THETA_BINS + 1)
    which = np.clip(np.digitize(cos_t, t_edges) - 1, 0, THETA_BINS - 1)
    n = np.bincount(which, minlength=THETA_BINS)
    profile = np.array([np.bincount(which, weights=sh[:, k], minlength=THETA_BINS)
                        / np.maximum(n, 1) for k in range(K)])  # fmt: skip
    # Heterogeneity: std over agents of each share, averaged over steps and trials.
    spread = weight_shares(actions).std(axis=2).mean(axis=(0, 1))
    return {
        "cos_theta_bins": (0.5 * (t_edges[1:] + t_edges[:-1])).tolist(),
        "profile": profile.tolist(),
        "agents_per_bin": n.tolist(),
        "spread": spread.tolist(),
    }
