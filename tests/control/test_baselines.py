"""The paper's two baselines (SPEC section 5): MPC-SMC and the traditional nonlinear MPC."""

import numpy as np
import pytest

from app.config.loader import load_config
from app.config.schema import SMCConfig
from app.control.mpc_smc import SMC
from app.control.registry import CONTROLLERS, build_controller
from app.sim.metrics import position_error
from app.sim.model import VehicleModel
from app.sim.params import VEHICLES
from app.sim.plant import velocity_step_function
from app.sim.trajectory import run_reference
from app.simulate import simulate
from tests.control.blocks import step

# The traditional MPC solves an NLP with ipopt every sample (0.3-1 s each on this shared machine):
# its runs here are short. Shorter horizons are no shortcut: with Np = 15 or 20 ipopt fails to
# converge on some samples of case 1, so only the failure tests take one RK4 sub-step.
FAST_NMPC = {"nmpc.substeps": 1}


def test_both_baselines_are_registered():
    assert {"mpc", "mpc-smc", "pmpc-fttsmc"} <= set(CONTROLLERS), sorted(CONTROLLERS)


def test_smc_drives_the_velocity_to_its_reference_without_disturbance():
    """Equivalent control plus a boundary-layer switch: the undisturbed velocity error decays.

    From a 1 m/s step the surge surface starts far outside its layer, so it first slides in at the
    saturated rate K / M (about 1 m/s^2), then decays at the layer and surface rates.
    """
    model = VehicleModel(VEHICLES["paper"])
    T = 0.01
    smc = SMC(model, T, SMCConfig())
    plant = velocity_step_function(model, T, 16)
    nu = np.zeros(6)
    nu_r = np.array([1.0, 0.2, -0.3, 0.05, -0.05, 0.1])
    for _ in range(200):
        tau = step(smc, nu=nu, nu_r=nu_r, nu_r_dot=np.zeros(6))
        nu = np.asarray(plant(nu, tau)).ravel()
    error = np.abs(nu - nu_r).max()
    assert error < 1e-4, f"velocity error after 2 s: {error:.2e}"


@pytest.mark.outcome
def test_mpc_smc_tracks_case2_and_reports_no_disturbance_estimate():
    r = simulate(load_config("case2", {"duration": 2.0, "controller": "mpc-smc"}))
    assert r.status == "succeeded", r.reason
    e, t = position_error(r.log), r.log.t
    assert e[t >= 1.0].max() < 0.3, f"max error after 1 s: {e[t >= 1.0].max():.3f} m"
    assert np.all(np.isnan(r.log.tau_d_hat)), "MPC-SMC has no observer: tau_d_hat must be NaN"
    assert np.all(r.log.scalars["w_H"] == 1.0)
    assert r.metrics["observer_rms_error"] is None


@pytest.mark.outcome
def test_mpc_smc_converges_on_case1():
    """The whole spiral (it runs in about a second): from 2.83 m off to within 0.6 m after 4 s.

    It lags the PMPC-FTTSMC (about 0.2 m RMS) because its HMPC carries Eq. 27's weights, not the
    SMPC's tracking priority; with the same HMPC the FTTSMC does worse (docs/baselines.md).
    """
    r = simulate(load_config("case1", {"controller": "mpc-smc"}))
    assert r.status == "succeeded", r.reason
    e, t = position_error(r.log), r.log.t
    assert e[0] > 2.8
    late = e[t >= 4.0]
    assert late.max() < 0.6, f"max error after 4 s: {late.max():.3f} m (from {e[0]:.2f} m)"
    rms = np.sqrt(np.mean(late**2))
    assert rms < 0.45, f"RMS error after 4 s: {rms:.3f} m"


@pytest.mark.outcome
def test_mpc_smc_switches_to_the_docking_bounds_at_k_T1():
    """Hard docking bounds from k_T1 on: the attitude stays within them up to the disturbance's push."""
    r = simulate(
        load_config("case2", {"duration": 1.0, "controller": "mpc-smc", "allocator.k_T1": 20, "allocator.k_T2": 30})
    )
    assert r.status == "succeeded", r.reason
    docking = r.metrics["phases"]["docking"]
    assert docking["samples"] == 70
    assert docking["max_roll_excess_rad"] < 2e-3, docking
    assert docking["max_pitch_excess_rad"] < 2e-3, docking


@pytest.mark.outcome
def test_nmpc_tracks_case1():
    r = simulate(load_config("case1", {"duration": 0.5, "controller": "mpc"}))
    assert r.status == "succeeded", r.reason
    e = position_error(r.log)
    assert e[-1] < 0.25 * e[0], f"error {e[0]:.2f} m -> {e[-1]:.2f} m after 0.5 s"
    assert np.all(np.isnan(r.log.tau_d_hat))
    iters, ms = r.log.scalars["iter_H"], r.log.scalars["solve_ms_H"]
    assert np.all(iters >= 1) and np.all(ms > 0), "every sample reports ipopt's iterations and time"
    assert not r.events, r.events[:3]


def test_controllers_share_start_disturbance_and_reference():
    """A fair comparison: every controller runs the same plant from the same state, under the
    same disturbance, after the same reference (at the default horizons)."""
    overrides = {"duration": 0.2}
    runs = {
        c: simulate(load_config("case1", {**overrides, "controller": c})) for c in ("pmpc-fttsmc", "mpc-smc", "mpc")
    }
    ref = runs["pmpc-fttsmc"].log
    for name, r in runs.items():
        assert r.status == "succeeded", f"{name}: {r.reason}"
        assert r.log.n == ref.n, name
        np.testing.assert_array_equal(r.log.x[0], ref.x[0], err_msg=f"{name}: initial state")
        np.testing.assert_array_equal(r.log.tau_d, ref.tau_d, err_msg=f"{name}: disturbance")
        np.testing.assert_array_equal(r.log.p_d, ref.p_d, err_msg=f"{name}: reference")
    assert not np.allclose(runs["mpc"].log.tau, ref.tau), "different controllers should act differently"


def test_nmpc_infeasible_bounds_give_events_not_exceptions():
    """Impossible hard bounds (z <= -5 m from the surface, 10 N of force): every solve fails, the
    run goes on with the (empty) previous plan and records each failure."""
    cfg = load_config(
        "case2",
        {
            "duration": 0.05,
            "controller": "mpc",
            **FAST_NMPC,
            "constraints.z_max": -5.0,
            "nmpc.tau_max": 10.0,
            "nmpc.max_iter": 10,
        },
    )
    r = simulate(cfg)
    assert r.status == "succeeded", r.reason
    failures = [e for e in r.events if e.kind == "nmpc_failed"]
    assert len(failures) == cfg.steps, f"{len(failures)} failure events for {cfg.steps} samples"
    assert np.all(np.isfinite(r.log.tau))


def test_nmpc_reuses_the_previous_plan_when_a_solve_fails():
    """Docking roll bounds out of reach from k_T1 = 5: the plan of sample 4 is applied, its forces
    held past Nc, until a solve succeeds again."""
    cfg = load_config(
        "case1",
        {
            "duration": 0.1,
            "controller": "mpc",
            "allocator.k_T1": 5,
            "allocator.k_T2": 5,
            "constraints.docking.roll_min": 0.3,
            "constraints.docking.roll_max": 0.4,
            "nmpc.tau_max": [1e5, 1e5, 1e5, 100.0, 1e4, 1e4],
            "nmpc.max_iter": 40,
        },
    )
    r = simulate(cfg)
    assert r.status == "succeeded", r.reason
    failed = sorted(e.k for e in r.events if e.kind == "nmpc_failed")
    assert failed == list(range(5, cfg.steps)), failed
    Nc = cfg.pmpc.Nc
    held = r.log.tau[4 + Nc - 1 :]  # the plan of sample 4 is past its control horizon
    assert np.abs(r.log.tau[5]).max() > 0, "the plan's force, not zero"
    np.testing.assert_allclose(held, np.broadcast_to(held[0], held.shape), err_msg="forces past Nc are held")


@pytest.mark.outcome
def test_nmpc_transcriptions_agree_on_case2():
    """Collocation (Radau IIA) and multiple shooting solve the same problem: closed loops within a
    millimetre over the first 0.1 s of case2 (a gentle start, where both discretisations are accurate)."""
    runs = {
        tr: simulate(load_config("case2", {"duration": 0.1, "controller": "mpc", "nmpc.transcription": tr}))
        for tr in ("collocation", "multiple-shooting")
    }
    for tr, r in runs.items():
        assert r.status == "succeeded" and not r.events, f"{tr}: {r.reason} {r.events[:2]}"
    gap = np.abs(runs["collocation"].log.x[:, :3] - runs["multiple-shooting"].log.x[:, :3]).max()
    assert gap < 1e-3, f"positions differ by {gap:.2e} m"


def test_nmpc_fails_the_run_when_no_plan_is_left():
    """A NaN state makes every solve fail at once (ipopt: invalid number); the previous plan is
    used for Np - 1 samples, then the controller stops the run with a reason instead of looping."""
    cfg = load_config("case1", {"duration": 0.2, "controller": "mpc", "pmpc.Np": 5, "pmpc.Nc": 2})
    nmpc = build_controller(cfg, VehicleModel(VEHICLES[cfg.vehicle.params]), run_reference(cfg))
    x = np.concatenate([cfg.initial.eta0, cfg.initial.nu0])
    reference = run_reference(cfg)

    def step(k):
        nmpc.before(k)
        return nmpc(x=x, p_ref=reference[k + 1 : k + 1 + cfg.pmpc.Np].ravel())

    step(0)
    x[7] = np.nan
    for k in range(1, cfg.pmpc.Np):
        assert np.all(np.isfinite(step(k)["tau"])), "the last good plan's forces"
    with pytest.raises(RuntimeError, match="no plan left"):
        step(cfg.pmpc.Np)
    statuses = {e.detail.split(";")[0] for e in nmpc.events}
    assert len(nmpc.events) == cfg.pmpc.Np - 1 and statuses == {"ipopt Invalid_Number_Detected"}, nmpc.events
