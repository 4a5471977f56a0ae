"""Closed-loop runs of the paper's scenarios, with tolerance bands on the measures (SPEC section 7)."""

import numpy as np
import pytest

from app.config.loader import load_config
from app.sim.metrics import position_error
from app.sim.phases import Phase
from app.simulate import simulate

pytestmark = [pytest.mark.slow, pytest.mark.outcome]


@pytest.fixture(scope="module")
def case2():
    return simulate(load_config("case2"))


def test_case1_closes_the_gap_to_the_spiral():
    """From 2.83 m off, the error falls below 0.3 m within 1.5 s and comes within 0.1 m of the path.

    Only the approach is a fact of the scenario. What follows on the 10 m/s spiral is not: the
    frozen-J MPC crabs at up to 13 m/s and nothing holds the yaw, so the lag that remains depends on
    the floating-point path (CPU, libm, BLAS). Starting 1e-11 m to 1e-7 m apart, runs on one machine
    keep a 0.1-0.3 m lag or lose the spiral by several metres (docs/reproduction/DISCUSSION.md,
    "Sensitivity"), while their approach agrees to the millimetre.
    """
    run = simulate(load_config("case1", {"duration": 2.0}))
    assert run.status == "succeeded", run.reason
    e, t = position_error(run.log), run.log.t
    assert e[0] > 2.8
    closed = t[np.argmax(e < 0.3)] if (e < 0.3).any() else None
    assert closed is not None and closed <= 1.5, f"error below 0.3 m from {closed} s (at the latest 1.5 s)"
    assert e.min() < 0.1, f"the error came no closer than {e.min():.3f} m in 2 s"


def test_case2_settles_and_keeps_the_docking_bounds(case2):
    """Settling is bimodal under the rounding: the error grazes its 5 cm band near 7.9 s (0.041 to
    0.055 m after 5.5 s), so runs started 0 to 1e-6 m apart settle at 5.2-5.4 s or, in 3 of 14, at
    7.88-7.97 s (AMD EPYC, initial.perturbation); the bound of 8 s held by 0.03 s there, 9 s holds both."""
    m = case2.metrics
    assert case2.status == "succeeded", case2.reason
    assert m["settling_time_s"] is not None and m["settling_time_s"] < 9.0, m["settling_time_s"]
    assert m["rms_error_after_settling_m"] < 0.03, m["rms_error_after_settling_m"]
    docking = m["phases"]["docking"]
    assert docking["samples"] == 500
    assert docking["time_in_violation_s"] == 0.0, docking
    roll = case2.log.x[case2.log.phase == Phase.DOCKING, 3]
    assert np.abs(roll).max() <= np.pi / 60 + 1e-6


def test_case2_infeasibility_is_recorded_not_fatal(case2):
    """At the switch the attitude is outside the docking bounds: HMPC is infeasible there, the
    exact-penalty fallback steers back, and every such sample is an event with its time."""
    infeasible = [e for e in case2.events if e.kind == "hmpc_infeasible"]
    assert case2.metrics["infeasible_events"] == len(infeasible) > 0
    assert all(14.0 <= e.t < 17.0 for e in infeasible), sorted({round(e.t, 2) for e in infeasible})[:10]
    assert np.all(np.isfinite(case2.log.tau))


def test_transition_takes_the_prescribed_time(case2):
    assert case2.metrics["prescribed_transition_s"] == pytest.approx(2.0)
    assert case2.metrics["transition_duration_s"] == pytest.approx(2.0, abs=0.011)


def test_diverging_run_fails_with_a_reason():
    run = simulate(load_config("case2", {"duration": 2.0, "fttsmc.C1": 1e4, "fttsmc.C2": 1e4}))
    assert run.status == "failed"
    assert "diverged" in run.reason
    assert run.log.n < 200
