"""The two evaluations of a composed controller's closed loop (solver.fused off and on) compared: the
checks tests/control/test_fused.py and test_smooth.py share."""

import numpy as np

from app.simulate import RunResult

OFF, ON = {"solver.fused": "off"}, {"solver.fused": "on"}


def assert_same_run(a: RunResult, b: RunResult) -> None:
    assert a.status == b.status == "succeeded", (a.reason, b.reason)
    assert a.log.n == b.log.n
    for name in ("x", "tau", "tau_cmd", "tau_d_hat", "nu_cmd", "eta_hat", "v_c_hat", "nav_sigma"):
        diff = np.abs(getattr(a.log, name) - getattr(b.log, name)).max()
        assert diff <= 1e-9, f"{name} differs by {diff:.2e}"
    assert [(e.k, e.kind) for e in a.events] == [(e.k, e.kind) for e in b.events]


def assert_timed_alike(step_by_step: RunResult, fused: RunResult) -> None:
    """Each solve timed in the native batch where the loop timed it, and nowhere else."""
    n = fused.log.n
    for name in ("solve_ms_S", "solve_ms_H"):
        loop, batch = step_by_step.log.scalars[name][:n], fused.log.scalars[name][:n]
        assert np.array_equal(np.isnan(loop), np.isnan(batch)), f"{name} is timed on other samples"
        timed = batch[~np.isnan(batch)]
        assert ((timed > 0) & (timed < 1e3)).all(), f"{name}: {timed.min()}..{timed.max()} ms"
    assert not np.isnan(fused.log.scalars["solve_ms_S"][:n]).all(), "SMPC runs from the first sample"
