"""Closed-loop runs under the LTV reading (SPEC section 3b) and with actuator limits, with the
tolerance bands of issue 9 (a prototype's figures on the Intel machine of issues 1-15, with margin; the LTV
runs are not chaotic: runs started 1e-12 to 1e-7 m apart on the AMD EPYC of issue 16 give the same
measures to the digits these bands need)."""

import math

import numpy as np
import pytest

from app.config.loader import load_config
from app.sim.metrics import position_error
from app.sim.phases import Phase
from app.simulate import simulate

pytestmark = [pytest.mark.slow, pytest.mark.outcome]


@pytest.fixture(scope="module")
def case1_ltv():
    return simulate(load_config("case1-ltv"))


@pytest.fixture(scope="module")
def case2_ltv():
    return simulate(load_config("case2-ltv"))


def test_case1_ltv_settles_and_runs_forward_like_a_torpedo(case1_ltv):
    run, m = case1_ltv, case1_ltv.metrics
    assert run.status == "succeeded", run.reason
    assert m["settling_time_s"] is not None and m["settling_time_s"] <= 1.3, m["settling_time_s"]
    assert m["rms_error_after_m"] <= 0.01, f"RMS after 2 s: {m['rms_error_after_m']:.4f} m"
    assert m["max_sway_after_mps"] <= 0.8, f"max |v| after 2 s: {m['max_sway_after_mps']:.2f} m/s"
    assert m["median_surge_after_mps"] > 0, f"median surge {m['median_surge_after_mps']:.2f} m/s: running backwards"
    roll = run.log.x[:, 3]
    assert np.abs(roll).max() <= math.pi / 18 + 1e-6, f"max |roll| {np.abs(roll).max():.4f} rad beyond pi/18"
    assert m["tau_peak"][1] <= 10e3, f"peak sway force {m['tau_peak'][1]:.0f} N"
    # the nose follows the path: heading within 0.2 rad of the tangent once settled
    after = run.log.t >= 2.0
    heading_error = np.angle(np.exp(1j * (run.log.x[after, 5] - run.log.path_attitude[after, 1])))
    assert np.abs(heading_error).max() < 0.2, f"heading off the tangent by {np.abs(heading_error).max():.2f} rad"


def test_case2_ltv_keeps_the_docking_bounds_and_docks(case2_ltv):
    run, m = case2_ltv, case2_ltv.metrics
    cfg = load_config("case2-ltv")
    assert run.status == "succeeded", run.reason
    docked = np.arange(run.log.n) >= cfg.allocator.k_T2
    b = cfg.constraints.docking
    roll, pitch = run.log.x[docked, 3], run.log.x[docked, 4]
    tol = 1e-6
    assert roll.min() >= b.roll_min - tol and roll.max() <= b.roll_max + tol, (roll.min(), roll.max())
    assert pitch.min() >= b.pitch_min - tol and pitch.max() <= b.pitch_max + tol, (pitch.min(), pitch.max())
    assert m["phases"][Phase.DOCKING.name.lower()]["time_in_violation_s"] == 0.0
    assert m["final_error_m"] <= 0.1, m["final_error_m"]
    assert m["infeasible_events"] <= 5, m["infeasible_events"]
    assert not [e for e in run.events if e.kind == "fallback_failed"], "a fallback failed"


def test_case1_ltv_settles_alike_for_every_integrator_and_qp_solver():
    """The literal reading loses the spiral when only the integrator changes (SPEC 3b); LTV does not."""
    settling = {}
    for label, overrides in {
        "8 sub-steps": {"vehicle.substeps": 8},
        "16 sub-steps": {},
        "32 sub-steps": {"vehicle.substeps": 32},
        "qpoases": {"solver.name": "qpoases"},
    }.items():
        run = simulate(load_config("case1-ltv", overrides))
        assert run.status == "succeeded", f"{label}: {run.reason}"
        settling[label] = run.metrics["settling_time_s"]
    assert all(v is not None for v in settling.values()), settling
    spread = max(settling.values()) - min(settling.values())
    assert spread <= 0.2, f"settling times {settling} spread {spread:.2f} s"


def test_actuator_limits_saturate_the_applied_force_and_record_the_command():
    run = simulate(load_config("case2", {"vehicle.tau_max": 2000, "duration": 3.0}))
    applied, commanded = run.log.tau[: run.log.n], run.log.tau_cmd[: run.log.n]
    assert np.abs(applied).max() <= 2000.0, np.abs(applied).max(axis=0)
    assert np.abs(commanded).max() > 2000.0, "this scenario commands more than the limit at the start"
    clipped = np.clip(commanded, -2000.0, 2000.0)
    assert np.array_equal(applied, clipped), "applied = the command clipped per axis"
    fraction = run.metrics["saturation_fraction"]
    assert fraction is not None and len(fraction) == 6 and max(fraction) > 0, fraction
    expected = (np.abs(commanded) > 2000.0).mean(axis=0)
    assert np.allclose(fraction, expected), (fraction, expected)
    assert run.metrics["tau_peak"] == pytest.approx(np.abs(applied).max(axis=0).tolist())


def test_unlimited_runs_apply_the_command_and_report_no_saturation():
    run = simulate(load_config("case2", {"duration": 0.5}))
    assert np.array_equal(run.log.tau[: run.log.n], run.log.tau_cmd[: run.log.n])
    assert run.metrics["saturation_fraction"] is None


def test_the_paper_reading_still_crabs(case1_ltv):
    """The literal reading (the paper's presets) is unchanged: sway of several m/s on Case 1."""
    frozen = simulate(load_config("case1", {"duration": 4.0}))
    assert frozen.metrics["max_sway_after_mps"] > 3.0, frozen.metrics["max_sway_after_mps"]
    error = position_error(case1_ltv.log)
    assert error[case1_ltv.log.t >= 2.0].max() < 0.05
