"""Parameter dataclasses: the paper's defaults, derived quantities and validation."""

from __future__ import annotations

import dataclasses
import math

import pytest

from flock_env import MetricParams, TopologicalParams


def test_table1_and_table5_defaults() -> None:
    m, t = MetricParams(), TopologicalParams()
    assert (m.n_agents, m.body_length, m.wing_span, m.R0, m.speed, m.density, m.eta) == (
        100, 0.2, 0.4, 1.09, 10.10, 0.13, 2.0,
    )  # fmt: skip
    assert math.isclose(m.R, 3 * 1.09)
    assert (t.R0, t.speed, t.density, t.n_c, t.r0_std) == (0.73, 11.10, 0.54, 6, 1.0)
    assert (m.n_weights, t.n_weights) == (3, 4)
    assert m.frames_per_observation == 1600


def test_derived_quantities() -> None:
    m = MetricParams()
    # Ball of volume N / rho.
    assert math.isclose(4 / 3 * math.pi * m.ball_radius**3, m.n_agents / m.density)
    assert math.isclose(m.break_radius, 2 * m.ball_radius)
    assert math.isclose(m.initial_speed_sd**2, (10.10 - 1) / 3)
    assert MetricParams(breakup_radius=5.0).break_radius == 5.0
    assert math.isclose(MetricParams(speed_variance=4.0).initial_speed_sd, 2.0)


def test_frozen_and_replace() -> None:
    m = MetricParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.eta = 1.0  # type: ignore[misc]
    assert m.replace(eta=1.5).eta == 1.5
    with pytest.raises(TypeError, match="unknown parameter"):
        m.replace(n_c=6)  # a topological parameter


@pytest.mark.parametrize(
    ("cls", "kwargs", "name"),
    [
        (MetricParams, {"n_agents": 1}, "n_agents"),
        (MetricParams, {"R0": -1.0}, "R0"),
        (MetricParams, {"density": float("nan")}, "density"),
        (MetricParams, {"eta": -0.1}, "eta"),
        (MetricParams, {"breakup_radius": 0.0}, "breakup_radius"),
        (MetricParams, {"sample_every": 0}, "sample_every"),
        (MetricParams, {"warmup_frames": -1}, "warmup_frames"),
        (MetricParams, {"R_over_R0": float("inf")}, "R_over_R0"),
        (TopologicalParams, {"n_c": 100}, "n_c"),
        (TopologicalParams, {"r0_std": -1.0}, "r0_std"),
    ],
)
def test_bad_values_name_the_field(cls: type, kwargs: dict[str, float], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        cls(**kwargs)
