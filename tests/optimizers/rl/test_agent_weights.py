"""Weight shares and position angles in the flock frame, against hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from optimizers.rl.agent_weights import (
    THETA_BINS,
    position_angles,
    theta_phi_maps,
    theta_profile,
    weight_shares,
)


def test_position_angles_of_the_frame_axes() -> None:
    rel = np.array([[2.0, 0, 0], [-1.0, 0, 0], [0, 3.0, 0], [0, 0, 0.5], [0, -1.0, 0], [0, 0, 0]])
    cos_t, phi = position_angles(rel)
    np.testing.assert_allclose(cos_t, [1, -1, 0, 0, 0, 0], atol=1e-12)
    assert phi[2] == pytest.approx(0.0) and phi[3] == pytest.approx(90.0)
    assert abs(phi[4]) == pytest.approx(180.0)
    c, _ = position_angles(np.array([1.0, 1.0, 0.0]))
    assert c == pytest.approx(1 / np.sqrt(2))


def test_weight_shares_sum_to_one_and_zero_weights_are_uniform() -> None:
    sh = weight_shares(np.array([[1.0, 1.0, 2.0], [0.0, 0.0, 0.0]]))
    np.testing.assert_allclose(sh, [[0.25, 0.25, 0.5], [1 / 3, 1 / 3, 1 / 3]])


def test_profile_of_front_and_back_agents() -> None:
    # 1 step, 1 trial, 2 agents: at the front with J = (1, 0, 0), at the back with (0, 0, 1).
    actions = np.array([[[[1.0, 0, 0], [0, 0, 1.0]]]])
    rel = np.array([[[[1.0, 0, 0], [-1.0, 0, 0]]]])
    prof = theta_profile(actions, rel)
    p = np.asarray(prof["profile"])
    assert p.shape == (3, THETA_BINS) and sum(prof["agents_per_bin"]) == 2
    np.testing.assert_allclose(p[:, -1], [1, 0, 0])  # front bin (cos theta = 1)
    np.testing.assert_allclose(p[:, 0], [0, 0, 1])  # back bin
    np.testing.assert_allclose(prof["spread"], [0.5, 0.0, 0.5])  # std over the two agents
    _, _, maps = theta_phi_maps(actions, rel)
    assert maps.shape[0] == 3 and np.nansum(maps[0]) == pytest.approx(1.0)
