"""The docking verdict (app.sim.dock): constructed approaches, each tolerance failing on its own, and case2."""

import math

import numpy as np
import pytest

from app.config.loader import load_config
from app.config.schema import DockConfig
from app.sim.dock import NEVER, Station, station, verdict

STATION = Station(np.array([0.0, 20.0, -14.0]), np.array([0.0, 1.0, 0.0]))  # axis +y: psi = pi/2
T = 0.1
LIMITED = DockConfig(max_speed=1.5)


def approach(offset=0.0, heading=0.0, pitch=0.0, speed=1.0, reach=25.0):
    """States (N, 12) moving along +y at ``speed`` from y = 15 to ``reach``, ``offset`` m off the axis in
    x, the nose ``heading``/``pitch`` rad off the axis, the velocity along the nose."""
    y = np.arange(15.0, reach, speed * T)
    x = np.zeros((y.size, 12))
    x[:, 0], x[:, 1], x[:, 2] = offset, y, -14.0
    x[:, 4], x[:, 5] = pitch, math.pi / 2 + heading
    x[:, 6] = speed
    return np.arange(y.size) * T, x


def judge(tolerances=LIMITED, **kw):
    return verdict(STATION, *approach(**kw), tolerances)


def test_a_straight_approach_docks_at_the_crossing():
    v = judge()
    assert v["docked"] and v["dock_reason"] is None, v
    assert v["dock_time_s"] == pytest.approx(5.0), "5 m at 1 m/s to the entry plane"
    assert v["dock_miss_m"] == pytest.approx(0.0, abs=1e-12)
    assert v["dock_heading_error_rad"] == pytest.approx(0.0, abs=1e-12)
    assert v["dock_speed_mps"] == pytest.approx(1.0)


@pytest.mark.parametrize(
    "case, failing",
    [
        ({"offset": 0.5}, "lateral miss 0.5 m > funnel radius 0.4 m"),
        ({"heading": math.radians(12)}, "heading error 0.209 rad > max_heading_error 0.175 rad"),
        ({"heading": math.radians(-12)}, "heading error 0.209 rad > max_heading_error 0.175 rad"),
        ({"pitch": math.radians(11)}, "pitch error 0.192 rad > max_pitch_error 0.175 rad"),
        ({"speed": 2.0}, "speed 2 m/s > max_speed 1.5 m/s"),
    ],
    ids=["miss", "heading", "heading-other-side", "pitch", "speed"],
)
def test_each_tolerance_fails_on_its_own(case, failing):
    v = judge(**case)
    assert not v["docked"] and v["dock_reason"] == failing, v
    inside = judge(**{name: value * 0.7 for name, value in case.items()})
    assert inside["docked"], f"70 % of the failing value must dock: {inside}"


def test_within_tolerance_of_a_heading_wrapped_past_pi():
    v = judge(heading=2 * math.pi + math.radians(5))  # the unwrapped yaw of a vehicle that circled once
    assert v["docked"] and v["dock_heading_error_rad"] == pytest.approx(math.radians(5))


def test_no_speed_limit_by_default_and_a_run_that_stops_short_never_docks():
    assert judge(DockConfig(), speed=3.0)["docked"], "max_speed null: any speed"
    v = judge(reach=19.5)
    assert v == {**dict.fromkeys(v, None), "docked": False, "dock_reason": NEVER}


def test_case2_station_ends_the_docking_line_and_the_verdicts():
    cfg = load_config("case2")
    s = station(cfg)
    assert s is not None and np.allclose(s.axis, [0, 1, 0]), "the axis along the docking line"
    end = 21.0 * cfg.trajectory.forward_speed
    assert s.position[1] == pytest.approx(end - cfg.dock.overrun), "overrun before the line's end"
    assert station(load_config("case1")) is None, "the spiral ends at no station"
    assert station(load_config("case2", {"duration": 12.0})) is None, "a run that ends before the docking line"
