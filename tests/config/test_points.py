"""The points of a sweep or study: integer fields drawn as integers, the same seed the same points,
a vector entry set alone, bad fields and ranges named."""

from __future__ import annotations

import pytest

from app.config.loader import ConfigError, apply_overrides
from app.config.points import Range, check_ranges, field_kinds, grid_points, monte_carlo_points, point_overrides
from app.config.presets import PRESETS

STUDY_FIELDS = ("navigation.seed", "disturbance.phases[2]", "current.heading", "initial.eta0[1]")


def test_study_fields_are_known_and_only_the_seed_is_an_integer():
    assert field_kinds(PRESETS["case2"], STUDY_FIELDS) == {
        "navigation.seed": True,
        "disturbance.phases[2]": False,
        "current.heading": False,
        "initial.eta0[1]": False,
    }


def test_monte_carlo_points_repeat_with_the_seed_and_stay_in_range():
    ranges = [Range("navigation.seed", 0, 1000), Range("current.heading", -3.0, 3.0), Range("initial.eta0[1]", -1, 1)]
    integer = field_kinds(PRESETS["case2"], [r.field for r in ranges])
    points = monte_carlo_points(ranges, integer, 50, seed=7)
    assert points == monte_carlo_points(ranges, integer, 50, seed=7)
    assert points != monte_carlo_points(ranges, integer, 50, seed=8)
    seeds = [p["navigation.seed"] for p in points]
    assert all(isinstance(s, int) and 0 <= s <= 1000 for s in seeds), seeds
    assert len(set(seeds)) > 40, "the seeds should be spread over the range"
    assert all(-3.0 <= p["current.heading"] <= 3.0 and isinstance(p["current.heading"], float) for p in points)


def test_point_overrides_set_one_vector_entry_and_validate():
    base = PRESETS["case2"]
    point = {"navigation.seed": 12, "disturbance.phases[2]": 0.5, "initial.eta0[1]": 0.25}
    overrides = point_overrides(base, point, field_kinds(base, list(point)))
    cfg = apply_overrides(base, overrides)
    assert cfg.navigation.seed == 12
    assert cfg.disturbance.phases[2] == 0.5 and cfg.disturbance.phases[:2] == base.disturbance.phases[:2]
    assert cfg.initial.eta0[1] == 0.25 and cfg.initial.eta0[0] == base.initial.eta0[0]


def test_grid_points_are_every_combination():
    assert grid_points({"a": [1, 2], "b": [3.0, 4.0]}) == [
        {"a": 1, "b": 3.0},
        {"a": 1, "b": 4.0},
        {"a": 2, "b": 3.0},
        {"a": 2, "b": 4.0},
    ]


def test_bad_fields_and_ranges_are_named():
    with pytest.raises(ConfigError) as unknown:
        field_kinds(PRESETS["case2"], ["navigation.sead", "controller", "pmpc.Np"])
    named = dict(unknown.value.errors)
    assert set(named) == {"navigation.sead", "controller"}
    assert "unknown config field" in named["navigation.sead"] and "not a numeric field" in named["controller"]
    with pytest.raises(ConfigError) as empty:
        check_ranges(
            [Range("navigation.seed", 0.2, 0.7), Range("fttsmc.k1", 2.0, 1.0)],
            {"navigation.seed": True, "fttsmc.k1": False},
        )
    named = dict(empty.value.errors)
    assert "holds no integer" in named["navigation.seed"] and "above high" in named["fttsmc.k1"]
    with pytest.raises(ConfigError, match="within"):
        check_ranges([Range("navigation.seed", 0, 1e30)], {"navigation.seed": True})
    with pytest.raises(ConfigError, match="too wide"):
        check_ranges([Range("current.heading", -1e308, 1e308)], {"current.heading": False})
