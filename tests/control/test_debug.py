"""The composition evaluated on numbers (solver.evaluation = debug) against its compiled stages."""

import casadi as ca
import numpy as np
import pytest

from app.config.loader import ConfigError, load_config
from app.control import algorithm1
from app.simulate import simulate

COMPILED, DEBUG = {"solver.fused": "off"}, {"solver.evaluation": "debug"}
ROLLED = {  # HMPC infeasible from the first sample: the exact-penalty fallback runs (tests/control/test_mpc.py)
    "initial.eta0": [0, 0, -1, 0.3, 0, 0],
    "initial.nu0": [0, 0, 0, 0.5, 0, 0],
    "allocator.k_T1": 0,
    "allocator.k_T2": 0,
    "duration": 0.2,
}


@pytest.mark.parametrize(
    "preset, overrides",
    [
        ("case2", {"duration": 0.5}),
        ("case2", {"duration": 0.4, "allocator.k_T1": 10, "allocator.k_T2": 30}),  # both sub-problems, blended
        ("case2-ltv", {"duration": 0.3}),
        ("case2", ROLLED),
        ("case2", {"controller": "mpc-smc", "duration": 0.3}),
        ("case2", {"controller": "mpc", "duration": 0.05}),
        ("case2", {"navigation.kind": "acoustic", "current.speed": 0.3, "vehicle.tau_max": 2000, "duration": 0.3}),
    ],
    ids=["case2", "transition", "case2-ltv", "fallback", "mpc-smc", "mpc", "acoustic-limited"],
)
def test_the_debug_evaluation_logs_the_compiled_numbers_to_the_bit(preset, overrides):
    compiled = simulate(load_config(preset, {**overrides, **COMPILED}))
    debug = simulate(load_config(preset, {**overrides, **DEBUG}))
    assert compiled.status == debug.status == "succeeded", (compiled.reason, debug.reason)
    assert compiled.log.n == debug.log.n
    for name in ("x", "tau", "tau_cmd", "tau_d_hat", "nu_cmd", "eta_hat", "v_c_hat", "nav_sigma"):
        a, b = getattr(compiled.log, name), getattr(debug.log, name)
        assert np.array_equal(a, b, equal_nan=True), f"{name} differs by {np.nanmax(np.abs(a - b)):.2e}"
    assert np.array_equal(compiled.log.phase, debug.log.phase)
    assert [(e.k, e.kind, e.detail) for e in compiled.events] == [(e.k, e.kind, e.detail) for e in debug.events]
    if overrides is ROLLED:
        assert [e.kind for e in debug.events if e.k == 0] == ["hmpc_infeasible"], debug.events


def test_a_breakpoint_in_algorithm1_stops_in_every_sample_on_numbers(monkeypatch):
    """What a debugger's breakpoint in hard_chain sees: one call a sample, the pose as numbers."""
    seen = []
    hard_chain = algorithm1.hard_chain

    def spy(ev, shapes, ran, state, carried, p_ref, sees):
        seen.append(sees.eta)
        return hard_chain(ev, shapes, ran, state, carried, p_ref, sees)

    monkeypatch.setattr(algorithm1, "hard_chain", spy)
    run = simulate(load_config("case2", {**DEBUG, "duration": 0.05}))
    assert len(seen) == run.log.n == 5, len(seen)
    assert all(isinstance(eta, ca.DM) for eta in seen), {type(eta) for eta in seen}
    assert np.array_equal(np.asarray(seen[0]).ravel(), run.log.x[0, :6]), "the pose of the sample"


def test_debug_never_runs_as_native_batches():
    assert not load_config("case2", DEBUG).fused, "auto runs a debug evaluation step by step"
    with pytest.raises(ConfigError, match="solver.evaluation"):
        load_config("case2", {**DEBUG, "solver.fused": "on"})
    with pytest.raises(ConfigError, match="solver.evaluation"):
        load_config("case2", {"solver.evaluation": "sometimes"})
