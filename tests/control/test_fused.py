"""The fused closed-loop step (solver.fused) against the step-by-step loop it replaces."""

import numpy as np
import pytest

from app.config.loader import ConfigError, load_config
from app.config.presets import PRESETS
from app.control import pmpc as pmpc_module
from app.control.fused import FusedStep
from app.control.mpc import KinematicMPC
from app.control.registry import build_controller
from app.sim.model import VehicleModel
from app.sim.params import VEHICLES
from app.sim.plant import Plant
from app.sim.trajectory import run_reference
from app.simulate import simulate
from tests.control.evaluations import OFF, ON, assert_same_run, assert_timed_alike


@pytest.mark.parametrize(
    "preset, overrides",
    [
        ("case2", {}),  # search, transition with both sub-problems, docking, the fallbacks (tens of them)
        ("case2-ltv", {}),
        ("case1", {"duration": 16.0}),  # the step switch
        ("case2", {"vehicle.tau_max": 2000, "duration": 4.0}),  # actuator limits
        ("case2", {"observer.kind": "none", "duration": 4.0}),
        ("case2", {"current.speed": 0.3, "current.heading": "30deg", "navigation.kind": "acoustic", "duration": 4.0}),
        ("case2", {"allocator.trigger": "range", "allocator.signal_range": 6.5, "duration": 17.0}),
    ],
    ids=["case2", "case2-ltv", "case1", "tau_max", "no-observer", "current-acoustic", "range-trigger"],
)
def test_fused_step_equals_the_step_by_step_loop(preset, overrides):
    step_by_step = simulate(load_config(preset, {**overrides, **OFF}))
    fused = simulate(load_config(preset, {**overrides, **ON}))
    assert_same_run(step_by_step, fused)
    assert_timed_alike(step_by_step, fused)
    assert np.isfinite(fused.log.scalars["step_ms"]).all()
    assert np.array_equal(step_by_step.log.phase, fused.log.phase), "the phases the allocator ran"
    assert step_by_step.metrics["k_T1_used"] == fused.metrics["k_T1_used"]


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_every_preset_runs_to_the_bit_alike_in_both_evaluations(preset):
    """Every preset with its transition moved early (SMPC alone, both, HMPC alone within 3 s): the
    composition evaluated on numbers and as native batches logs the same numbers, to the bit."""
    # a 3 s run reaches no docking line: the transition by time (remus-dock's trigger is by range)
    overrides = {"duration": 3.0, "allocator.k_T1": 90, "allocator.k_T2": 190, "allocator.trigger": "time"}
    step_by_step = simulate(load_config(preset, {**overrides, **OFF}))
    fused = simulate(load_config(preset, {**overrides, **ON}))
    assert step_by_step.status == fused.status == "succeeded", (step_by_step.reason, fused.reason)
    for name in ("x", "tau", "tau_cmd", "tau_d_hat", "nu_cmd", "eta_hat", "v_c_hat", "nav_sigma"):
        a, b = getattr(step_by_step.log, name), getattr(fused.log, name)
        assert np.array_equal(a, b), f"{name} differs by {np.abs(a - b).max():.2e}"
    assert [(e.k, e.kind) for e in step_by_step.events] == [(e.k, e.kind) for e in fused.events]
    assert_timed_alike(step_by_step, fused)


def test_a_live_edit_applies_from_the_next_sample_in_both_loops():
    edit = {"fttsmc.k1": 0.9, "pmpc.Q": [2.0, 1.0, 3.0], "constraints.docking.roll_max": 0.04, "allocator.k_T2": 1650}

    def updates_once():
        sent = False

        def poll():
            nonlocal sent
            if sent:
                return None
            sent = True
            return edit

        return poll

    runs = [simulate(load_config("case2", mode), updates=updates_once()) for mode in (OFF, ON)]
    assert [e.kind for e in runs[1].events if e.kind.startswith("config")] == ["config_updated"]
    assert_same_run(*runs)
    unedited = simulate(load_config("case2", ON))
    assert np.abs(unedited.log.x - runs[1].log.x).max() > 1e-3, "the edit must change the run"


def test_fused_applies_where_it_can_and_on_requires_it():
    assert load_config("case2").fused, "auto, the default, runs pmpc-fttsmc with daqp as native batches"
    for other in ({"solver.name": "ipopt"}, {"controller": "mpc-smc"}, {"solver.evaluation": "debug"}):
        assert not load_config("case2", other).fused, f"auto runs {other} step by step"
        with pytest.raises(ConfigError, match="solver.fused = on needs controller pmpc-fttsmc, solver daqp and"):
            load_config("case2", {**other, **ON})
    assert not load_config("case2", OFF).fused
    with pytest.raises(ConfigError, match="solver.fused"):
        load_config("case2", {"solver.fused": "sometimes"})


def infeasible(mpc: KinematicMPC) -> None:
    """Make ``mpc``'s problem infeasible by construction: every variable pinned to 0 and every
    constraint row asked to reach 5 (rad, or m of depth). At ``x = 0`` the rows are the predicted
    roll, pitch and depth with no increments, far below 5 on this run, so any point a solver returns
    violates a bound by more than FEASIBILITY_TOL: the solve fails whatever the solver does."""
    arrays = mpc.arrays
    arrays["lbx"][:] = arrays["ubx"][:] = 0.0
    arrays["lbg"][:], arrays["ubg"][:] = 5.0, np.inf


def test_the_batch_is_native_and_a_sample_needing_the_backup_solver_is_rerun_exactly(monkeypatch):
    """From k_T1 on, HMPC and its daqp fallback are infeasible by construction, so every such sample
    needs the backup solver (qpOASES), which the native batch does not have: the batch holding k_T1
    is run again in the virtual machine with the whole chain, and the run equals the loop (the native
    batch alone would hold the velocity there and record ``fallback_failed``). Each run has its own
    solver memory (app.sim.fresh): before it, qpOASES hot started from the runs before it in the
    process and the two evaluations parted by 4e-8 to 5e-8 in tau after other tests had run."""
    configure = pmpc_module.configure_hard

    def configure_failing(mpcs, *args):
        configure(mpcs, *args)
        for name in ("hmpc", "rescue"):  # the backup keeps the true problem
            infeasible(mpcs[name])

    monkeypatch.setattr(pmpc_module, "configure_hard", configure_failing)
    overrides = {"duration": 2.0, "allocator.k_T1": 110, "allocator.k_T2": 160}  # k_T1 inside a batch
    step_by_step = simulate(load_config("case2", {**overrides, **OFF}))
    cfg = load_config("case2", {**overrides, **ON})
    fused = simulate(cfg)
    assert_same_run(step_by_step, fused)
    retried = [e.k for e in fused.events if e.kind == "fallback_retried"]
    assert retried == list(range(111, cfg.steps)), "every sample with an HMPC weight (w_H(k_T1) = 0) needs the backup"
    assert not [e for e in fused.events if e.kind == "fallback_failed"], "and the backup solves it"
    model = VehicleModel(VEHICLES[cfg.vehicle.params])
    plant = Plant(model, cfg.T, cfg.vehicle.substeps, np.zeros(12), cfg.vehicle.tau_max)
    step = FusedStep(build_controller(cfg, model, run_reference(cfg)), plant)
    assert step.native, "expected the batch as a native library (a C compiler is on this machine)"


def test_a_run_diverging_inside_a_batch_stops_where_the_loop_stops():
    """Divergence by construction, not by chance: from sample 13 (inside the first 25-sample batch) a
    disturbance of 1e12 N drives the state past the divergence limit in one sample on any path."""
    overrides = {"duration": 2.0, "edits": [{"k": 13, "overrides": {"disturbance.amplitude": 1e12}}]}
    step_by_step = simulate(load_config("case2", {**overrides, **OFF}))
    fused = simulate(load_config("case2", {**overrides, **ON}))
    assert step_by_step.status == fused.status == "failed"
    assert fused.reason == step_by_step.reason and "diverged" in fused.reason
    assert fused.log.n == step_by_step.log.n == 14, "sample 13 ran, and its successor state diverged"
    assert np.array_equal(fused.log.x, step_by_step.log.x)
    assert [(e.k, e.kind) for e in fused.events] == [(e.k, e.kind) for e in step_by_step.events]


def test_without_a_compiler_the_batch_runs_in_the_virtual_machine(monkeypatch):
    overrides = {"duration": 15.0}  # into the transition: both sub-problems and the fallbacks
    step_by_step = simulate(load_config("case2", {**overrides, **OFF}))
    monkeypatch.setenv("UUV_NO_COMPILE", "1")  # the pieces stay native (loaded already); the batch does not
    cfg = load_config("case2", {**overrides, **ON})
    model = VehicleModel(VEHICLES[cfg.vehicle.params])
    plant = Plant(model, cfg.T, cfg.vehicle.substeps, np.zeros(12), cfg.vehicle.tau_max)
    assert not FusedStep(build_controller(cfg, model, run_reference(cfg)), plant).native
    fused = simulate(cfg)
    assert_same_run(step_by_step, fused)
    assert np.isnan(fused.log.scalars["solve_ms_S"]).all(), "no clock can be compiled: no solve is timed"
