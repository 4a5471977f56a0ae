"""The weight allocator (Eqs. 29-31) and its range trigger, as the composition evaluates it."""

import math

import numpy as np
import pytest

from app.config.loader import ConfigError, load_config
from app.control.allocator import allocator_step
from app.simulate import simulate

STATION = [0.0, 20.0, -14.0]


def allocate(k, k_T1_carried=math.inf, position=(0.0, 0.0, 0.0), trigger=0, k_T1=1400, k_T2=1600, signal_range=10.0):
    out = allocator_step()(k, k_T1_carried, list(position), trigger, k_T1, k_T2, signal_range, STATION)
    return [float(v) for v in out]  # w_H, k_T1_next, phase, distance, triggered


def test_weight_profile_eq29():
    w = np.array([allocate(k)[0] for k in range(1300, 1700)])
    assert (w[:100] == 0).all() and (w[300:] == 1).all(), "0 before k_T1, 1 from k_T2"
    assert (np.diff(w) >= 0).all(), "monotone"
    assert allocate(1500)[0] == 0.5, "smoothstep is 1/2 at the midpoint"
    x = 0.25
    assert np.isclose(allocate(1450)[0], 3 * x**2 - 2 * x**3)
    assert [allocate(k)[2] for k in (1399, 1400, 1599, 1600)] == [0, 1, 1, 2], "the phases"


def test_equal_switch_times_are_a_step():
    assert allocate(1499, k_T1=1500, k_T2=1500)[0] == 0.0
    assert allocate(1500, k_T1=1500, k_T2=1500)[0] == 1.0
    assert allocate(10_000, k_T1=1500, k_T2=1500)[:3] == [1.0, 1500.0, 2.0]


def test_the_range_trigger_fires_once_inside_the_range_and_keeps_the_prescribed_time():
    far, near = (0.0, 5.0, -14.0), (0.0, 12.0, -14.0)  # 15 m and 8 m from the station
    w_H, k_T1, phase, distance, triggered = allocate(300, position=far, trigger=1)
    assert (w_H, k_T1, phase, triggered) == (0.0, math.inf, 0.0, 0.0) and distance == 15.0
    w_H, k_T1, phase, distance, triggered = allocate(301, position=near, trigger=1)
    assert (w_H, k_T1, phase, triggered) == (0.0, 301.0, 1.0, 1.0), "fires at the first sample in range"
    later = allocate(401, k_T1_carried=301, position=far, trigger=1)
    assert later[1] == 301 and later[4] == 0, "fires once; leaving the range changes nothing"
    assert later[0] == 0.5, "k_T2 - k_T1 = 200 samples kept: halfway after 100"
    assert allocate(501, k_T1_carried=301, position=far, trigger=1)[:3] == [1.0, 301.0, 2.0]


@pytest.mark.outcome
def test_range_set_to_the_distance_at_k_T1_fires_within_a_sample_of_it_on_case2():
    by_time = simulate(load_config("case2", {"duration": 15.0}))
    distance = float(by_time.log.scalars["station_distance"][1400])
    assert by_time.metrics["k_T1_used"] == 1400
    by_range = simulate(
        load_config("case2", {"duration": 15.0, "allocator.trigger": "range", "allocator.signal_range": distance})
    )
    used = by_range.metrics["k_T1_used"]
    assert abs(used - 1400) <= 1, f"the trigger fired at {used}, not within a sample of 1400"
    fired = [e for e in by_range.events if e.kind == "signal_range_entered"]
    assert [e.k for e in fired] == [used] and f"{distance:.3f} m" in fired[0].detail, fired
    assert (by_range.log.phase[:used] == 0).all() and by_range.log.phase[used] == 1
    assert by_range.metrics["transition_duration_s"] == pytest.approx(by_time.metrics["transition_duration_s"])
    rerun = simulate(by_range.config)
    assert rerun.metrics["k_T1_used"] == used, "a rerun of the run's config repeats its trigger"


def test_the_baseline_switches_its_bounds_where_the_range_trigger_fires():
    cfg = load_config(
        "case2",
        {"controller": "mpc-smc", "duration": 15.0, "allocator.trigger": "range", "allocator.signal_range": 7.0},
    )
    run = simulate(cfg)
    used = run.metrics["k_T1_used"]
    assert used is not None and 0 < used < cfg.steps, used
    assert run.log.scalars["station_distance"][used] <= 7.0 < run.log.scalars["station_distance"][used - 1]
    assert (run.log.phase[used:] > 0).all(), "the docking bounds hold from the trigger on"


def test_the_range_trigger_needs_a_station():
    with pytest.raises(ConfigError, match="needs a docking station"):
        load_config("case1", {"allocator.trigger": "range"})
    with pytest.raises(ConfigError, match="past trajectory.t_dock"):
        load_config("case2", {"allocator.trigger": "range", "duration": 12.0})


def test_the_signal_range_is_live_until_the_trigger_fires():
    ranged = {"duration": 16.0, "allocator.trigger": "range", "allocator.signal_range": 1.0}
    edits = [{"k": 100, "overrides": {"allocator.signal_range": 6.5}}]
    edited = simulate(load_config("case2", {**ranged, "edits": edits}))
    direct = simulate(load_config("case2", {**ranged, "allocator.signal_range": 6.5}))
    assert edited.metrics["k_T1_used"] == direct.metrics["k_T1_used"] is not None, "the edit moved the trigger"
    used = direct.metrics["k_T1_used"]
    late = [*edits, {"k": used + 10, "overrides": {"allocator.signal_range": 9.0}}]
    refused = simulate(load_config("case2", {**ranged, "edits": late}))
    kinds = [(e.k, e.kind) for e in refused.events if e.kind.startswith("update") or e.kind == "config_updated"]
    assert kinds == [(100, "config_updated"), (used + 10, "update_needs_restart")], kinds
