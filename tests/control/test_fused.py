"""The fused closed-loop step (solver.fused) against the step-by-step loop it replaces."""

import numpy as np
import pytest

from app.config.loader import ConfigError, load_config
from app.simulate import RunResult, simulate


def assert_same_run(a: RunResult, b: RunResult) -> None:
    assert a.status == b.status == "succeeded", (a.reason, b.reason)
    assert a.log.n == b.log.n
    for name in ("x", "tau", "tau_cmd", "tau_d_hat", "nu_r"):
        diff = np.abs(getattr(a.log, name) - getattr(b.log, name)).max()
        assert diff <= 1e-9, f"{name} differs by {diff:.2e}"
    assert [(e.k, e.kind) for e in a.events] == [(e.k, e.kind) for e in b.events]


@pytest.mark.parametrize(
    "preset, overrides",
    [
        ("case2", {}),  # search, transition with both sub-problems, docking, 60 fallbacks
        ("case2-ltv", {}),
        ("case1", {"duration": 16.0}),  # the step switch
        ("case2", {"vehicle.tau_max": 2000, "duration": 4.0}),  # actuator limits
        ("case2", {"observer.kind": "none", "duration": 4.0}),
    ],
    ids=["case2", "case2-ltv", "case1", "tau_max", "no-observer"],
)
def test_fused_step_equals_the_step_by_step_loop(preset, overrides):
    step_by_step = simulate(load_config(preset, overrides))
    fused = simulate(load_config(preset, {**overrides, "solver.fused": True}))
    assert_same_run(step_by_step, fused)
    assert np.isfinite(fused.log.scalars["step_ms"]).all() and np.isnan(fused.log.scalars["solve_ms_H"]).all()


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

    cfg = load_config("case2")
    runs = [simulate(c, updates=updates_once()) for c in (cfg, load_config("case2", {"solver.fused": True}))]
    assert [e.kind for e in runs[1].events if e.kind.startswith("config")] == ["config_updated"]
    assert_same_run(*runs)
    unedited = simulate(load_config("case2", {"solver.fused": True}))
    assert np.abs(unedited.log.x - runs[1].log.x).max() > 1e-3, "the edit must change the run"


def test_fused_needs_the_fast_path():
    with pytest.raises(ConfigError, match="solver.fused needs controller pmpc-fttsmc and solver daqp"):
        load_config("case2", {"solver.fused": True, "solver.name": "ipopt"})
    with pytest.raises(ConfigError, match="solver.fused"):
        load_config("case2", {"solver.fused": True, "controller": "mpc-smc"})
