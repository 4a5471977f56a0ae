"""The remus-dock mission (docs/smooth-control.md section 7): a REMUS 100 on its thrusters docks in a
cross current under acoustic navigation, crabbing into the current rather than fighting it."""

import math

import pytest

from app.config.loader import load_config
from app.simulate import RunResult, simulate
from scripts.dock_seeds import overrides, saturation

SEEDS = range(4)  # by rule: the first four of scripts/dock_seeds.py, the preset's current heading (1 heading)


def run(i: int, **extra: object) -> RunResult:
    return simulate(load_config("remus-dock", {**overrides(i, headings=1), **extra}))


@pytest.mark.slow
@pytest.mark.parametrize("i", SEEDS)
@pytest.mark.outcome
def test_remus_dock_docks_within_the_thrusters_by_a_clear_margin(i):
    result = run(i)
    cfg, m = result.config, result.metrics
    assert cfg.fused, "remus-dock runs as native batches (acoustic navigation and the current included)"
    assert result.status == "succeeded" and m["docked"], (result.reason, m["dock_reason"])
    assert m["dock_miss_m"] <= 0.5 * cfg.dock.funnel_radius, f"miss {m['dock_miss_m']:.3f} m"
    crab = math.atan2(cfg.current.speed, cfg.trajectory.forward_speed)  # the water triangle, 7.6 deg
    assert abs(m["dock_heading_error_rad"] - crab) <= math.radians(1.5), (
        f"heading {math.degrees(m['dock_heading_error_rad']):.1f} deg off the axis, the crab is {math.degrees(crab):.1f}"
    )
    assert saturation(result, docking=False) <= 0.2, f"saturation_fraction {m['saturation_fraction']}"
    assert saturation(result, docking=True) <= 0.05, "commands beyond the fins' limits on the docking line"


@pytest.mark.slow
@pytest.mark.outcome
def test_held_on_the_path_tangent_the_fins_cannot_hold_the_line():
    """pmpc.heading_reference = path: the nose on the docking line's axis, the cross current's 0.2 m/s of
    sway through the water asks 66 N of the fins' 45 N for most of the docking line."""
    result = run(0, **{"pmpc.heading_reference": "path"})
    assert saturation(result, docking=True) > 0.5, f"saturation_fraction {result.metrics['saturation_fraction']}"
