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


# ------------------------------------------------------------------ readings (presets)


def test_reading_defaults() -> None:
    m, t = MetricParams(), TopologicalParams()
    assert (m.reading, m.initial_spacing, m.event_check) == ("spec", "hard-core", "every-frame")
    assert (t.reading, t.speed_rule, t.separation, t.r0_std) == (
        "faithful",
        "inside_Rn",
        "raw",
        1.0,
    )
    assert (t.initial_spacing, t.event_check) == ("hard-core", "every-frame")


def test_presets_set_the_fields_they_control() -> None:
    m = MetricParams(reading="paper")
    assert (m.initial_spacing, m.event_check) == ("uniform", "samples")
    t = TopologicalParams(reading="collision-free")
    assert (t.speed_rule, t.separation, t.r0_std) == ("all_nc", "inverse_distance", 0.0)
    # A reading of one model controls nothing of the other's.
    assert (t.initial_spacing, t.event_check) == ("hard-core", "every-frame")


def test_explicit_field_wins_over_the_preset() -> None:
    t = TopologicalParams(reading="collision-free", r0_std=0.2)
    assert (t.r0_std, t.speed_rule, t.separation) == (0.2, "all_nc", "inverse_distance")
    m = MetricParams(reading="paper", event_check="every-frame")
    assert (m.initial_spacing, m.event_check) == ("uniform", "every-frame")
    f = TopologicalParams(separation="unit")
    assert (f.reading, f.separation, f.speed_rule) == ("faithful", "unit", "inside_Rn")


def test_replace_reading_reapplies_the_preset() -> None:
    t = TopologicalParams(reading="collision-free", r0_std=0.2, n_c=5)
    back = t.replace(reading="faithful")
    assert back == TopologicalParams(n_c=5)
    # Fields given in the same call win.
    again = back.replace(reading="collision-free", r0_std=0.3)
    assert (again.r0_std, again.speed_rule, again.separation) == (0.3, "all_nc", "inverse_distance")
    # Other changes keep the resolved fields, explicit or not.
    assert t.replace(n_c=4).r0_std == 0.2
    m = MetricParams(reading="paper").replace(reading="spec")
    assert m == MetricParams()
    assert MetricParams().replace(reading="paper") == MetricParams(reading="paper")
    # None for a controlled field means "the reading's value".
    assert TopologicalParams(reading="collision-free").replace(r0_std=None).r0_std == 0.0


@pytest.mark.parametrize(
    ("cls", "kwargs", "name", "allowed"),
    [
        (MetricParams, {"reading": "faithful"}, "reading", "spec"),
        (TopologicalParams, {"reading": "paper"}, "reading", "collision-free"),
        (MetricParams, {"initial_spacing": "lattice"}, "initial_spacing", "hard-core"),
        (TopologicalParams, {"event_check": "never"}, "event_check", "samples"),
        (TopologicalParams, {"speed_rule": "all"}, "speed_rule", "all_nc"),
        (TopologicalParams, {"separation": 2}, "separation", "inverse_distance"),
        (TopologicalParams, {"nearest_separation": "yes"}, "nearest_separation", "True"),
    ],
)
def test_bad_switch_names_the_field_and_the_choices(
    cls: type, kwargs: dict[str, object], name: str, allowed: str
) -> None:
    with pytest.raises(ValueError, match=name) as err:
        cls(**kwargs)
    assert allowed in str(err.value)


def test_switches_are_not_fields_of_the_other_model() -> None:
    with pytest.raises(TypeError, match="unknown parameter"):
        MetricParams().replace(separation="unit")
    with pytest.raises(TypeError):
        MetricParams(speed_rule="all_nc")  # type: ignore[call-arg]
