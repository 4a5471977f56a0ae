"""The smooth-control options (SPEC section 4b, docs/smooth-control.md) in the closed loop: the
composition evaluated on numbers and as native batches stays equal with them on."""

import numpy as np
import pytest

from app.config.loader import load_config
from app.config.presets import REMUS100_TAU_MAX
from app.control.pmpc import input_bounds
from app.sim.model import VehicleModel
from app.sim.params import VEHICLES
from app.simulate import simulate
from tests.control.evaluations import OFF, ON, assert_same_run, assert_timed_alike


@pytest.mark.parametrize("anti_windup", ["conditional", "back-calculation"])
def test_fused_step_equals_the_step_by_step_loop_with_the_smooth_options(anti_windup):
    overrides = {
        "duration": 4.0,
        "vehicle.tau_max": 2000,
        "fttsmc.discretization": "implicit",
        "fttsmc.anti_windup": anti_windup,
    }
    step_by_step = simulate(load_config("case2", {**overrides, **OFF}))
    fused = simulate(load_config("case2", {**overrides, **ON}))
    assert_same_run(step_by_step, fused)
    assert_timed_alike(step_by_step, fused)
    saturated = (step_by_step.log.tau_cmd != step_by_step.log.tau).any()
    assert saturated, "the limit must bind for the anti-windup to act"


@pytest.mark.outcome
def test_case2_smooth_chatters_no_more_than_mpc_smc_and_tracks_as_case2():
    """The targets of case2-smooth (docs/smooth-control.md): chattering_N at most the MPC-SMC's on
    Case 2, RMS error after settling at most 1.2x Case 2's."""
    smooth = simulate(load_config("case2-smooth")).metrics
    baseline = simulate(load_config("case2", {"controller": "mpc-smc"})).metrics
    paper = simulate(load_config("case2")).metrics
    assert smooth["chattering_N"] <= baseline["chattering_N"], (
        f"chattering_N {smooth['chattering_N']:.3g} against mpc-smc's {baseline['chattering_N']:.3g}"
    )
    rms, rms_paper = smooth["rms_error_after_settling_m"], paper["rms_error_after_settling_m"]
    assert rms <= 1.2 * rms_paper, f"RMS after settling {rms:.4f} m against case2's {rms_paper:.4f} m"
    assert smooth["smoothness"]["high_band_rms_N"] < 0.1 * paper["smoothness"]["high_band_rms_N"]


def test_increment_bounds_tied_to_the_actuators():
    """``pmpc.increment_bounds = actuators``: each increment within ``T tau_max_i / M_ii`` as well
    as ``pmpc.u_min/u_max``; unchanged without a limit or with ``fixed``."""
    limits = {"vehicle.tau_max": list(REMUS100_TAU_MAX)}
    cfg = load_config("remus-spiral", {**limits, "pmpc.increment_bounds": "actuators"})
    M = np.diag(VehicleModel(VEHICLES[cfg.vehicle.params]).M)
    authority = cfg.T * np.asarray(REMUS100_TAU_MAX) / M
    lo, hi = input_bounds(cfg)
    assert np.allclose(hi, np.minimum(cfg.pmpc.u_max, authority)) and np.allclose(lo, -np.asarray(hi))
    assert hi[0] == pytest.approx(0.01 * 60.0 / M[0]) and hi[0] < cfg.pmpc.u_max[0], "surge: 0.019 m/s per sample"
    assert input_bounds(load_config("remus-spiral", limits)) == (cfg.pmpc.u_min, cfg.pmpc.u_max)
    unlimited = load_config("remus-spiral", {"pmpc.increment_bounds": "actuators"})
    assert input_bounds(unlimited) == (cfg.pmpc.u_min, cfg.pmpc.u_max)


def _worst_saturation(metrics: dict) -> float:
    return max(metrics["saturation_fraction"])


@pytest.mark.outcome
def test_remus_spiral_thrusters_tracks_from_rest_within_the_limits():
    """The target of docs/smooth-control.md section 6: REMUS-100 limits from Case 1's start at rest, no
    divergence, RMS error after 10 s at most 0.1 m, commands beyond a limit in at most a fifth of the
    samples on every axis; remus-spiral on the same limits as the paper's method runs it fails both."""
    result = simulate(load_config("remus-spiral-thrusters"))
    metrics = result.metrics
    assert result.status == "succeeded", result.reason
    assert metrics["rms_error_after_m"] <= 0.1, f"RMS after 10 s {metrics['rms_error_after_m']:.3g} m"
    assert _worst_saturation(metrics) <= 0.2, f"saturation_fraction {metrics['saturation_fraction']}"
    as_today = simulate(load_config("remus-spiral", {"vehicle.tau_max": REMUS100_TAU_MAX, "metrics.motion_after": 10}))
    assert as_today.metrics["rms_error_after_m"] > 1.0 and _worst_saturation(as_today.metrics) > 0.5, (
        f"remus-spiral on REMUS-100 limits: RMS {as_today.metrics['rms_error_after_m']:.3g} m, "
        f"saturation {as_today.metrics['saturation_fraction']}"
    )


@pytest.mark.outcome
def test_anti_windup_where_the_kinematic_loop_asks_more_than_the_thrusters_give():
    """remus-spiral-thrusters with the paper's increment bounds (0.8 m/s per sample in surge against the
    0.019 the thrusters give): the surface integrals wind up in the catch-up from rest; conditional
    integration holds them and the error after 10 s is a tenth of what it is without anti-windup."""
    fixed = {"pmpc.increment_bounds": "fixed"}
    held = simulate(load_config("remus-spiral-thrusters", fixed)).metrics
    wound = simulate(load_config("remus-spiral-thrusters", {**fixed, "fttsmc.anti_windup": "none"})).metrics
    rms_held, rms_wound = held["rms_error_after_m"], wound["rms_error_after_m"]
    assert rms_held <= 0.1 * rms_wound, f"RMS after 10 s {rms_held:.3g} m held against {rms_wound:.3g} m wound up"
    assert _worst_saturation(held) <= 0.2 and rms_held <= 0.1, f"{rms_held:.3g} m, {held['saturation_fraction']}"
