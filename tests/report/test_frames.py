"""A live frame stands for the samples since the previous one: it carries the least and greatest
applied force over them, so a chart drawn from frames shows the force's envelope."""

from __future__ import annotations

import numpy as np

from app.report.frames import frame_from_log, frames_from_columns
from app.sim.runner import RunLog


def log_with_forces(tau: np.ndarray) -> RunLog:
    n = tau.shape[0]
    log = RunLog(
        t=np.arange(n, dtype=np.float64) * 0.01,
        p_d=np.zeros((n, 3)),
        tau_d=np.zeros((n, 6)),
        phase=np.zeros(n, dtype=np.int8),
        path_attitude=np.zeros((n, 2)),
    )
    log.x[:] = 0.0
    log.tau[:] = tau
    log.n = n
    return log


def test_each_frame_bounds_the_force_over_the_samples_it_skips():
    rng = np.random.default_rng(3)
    tau = rng.normal(size=(20, 6)) * 100.0  # a chattering force
    log = log_with_forces(tau)
    first, second, third = (frame_from_log(log, k) for k in (3, 9, 19))
    np.testing.assert_array_equal(first["tau_min"], tau[3], "the first frame stands for its own sample")
    np.testing.assert_array_equal(second["tau_min"], tau[4:10].min(axis=0))
    np.testing.assert_array_equal(second["tau_max"], tau[4:10].max(axis=0))
    np.testing.assert_array_equal(third["tau_max"], tau[10:20].max(axis=0))
    assert second["tau"] == list(tau[9]), "tau is still the frame's own sample"


def test_logs_are_framed_apart():
    a, b = log_with_forces(np.full((10, 6), 1.0)), log_with_forces(np.arange(60.0).reshape(10, 6))
    frame_from_log(a, 2)
    assert frame_from_log(b, 5)["tau_min"] == list(np.arange(60.0).reshape(10, 6)[5]), "b's first frame"


def test_a_replayed_frame_is_its_own_envelope():
    cols = {name: [0.0] for name in ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")}
    cols.update(
        {"x_d": [0.0], "y_d": [0.0], "z_d": [0.0], "w_H": [0.0], "phase": [2], "iter_H": [None], "iter_S": [None]}
    )
    cols.update({f"{prefix}_{j}": [float(j)] for prefix in ("tau", "tau_d", "tau_d_hat") for j in range(1, 7)})
    (frame,) = frames_from_columns(cols)
    assert frame["tau_min"] == frame["tau"] == frame["tau_max"] == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
