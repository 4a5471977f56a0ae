"""The smooth-control options (SPEC section 4b, docs/smooth-control.md) in the closed loop: the
composition evaluated on numbers and as native batches stays equal with them on."""

import numpy as np
import pytest

from app.config.loader import load_config
from app.control.pmpc import input_bounds
from app.sim.model import VehicleModel
from app.sim.params import REMUS100_TAU_MAX, VEHICLES
from app.simulate import simulate
from tests.control.test_fused import OFF, ON, assert_same_run, assert_timed_alike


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
