"""The finite-time RBF observer converges on the paper's disturbance faster than the asymptotic one."""

import numpy as np
import pytest

from app.config.loader import load_config
from app.simulate import simulate

WINDOW = (2.0, 6.0)  # s: after the first transient, well before the transition


@pytest.fixture(scope="module")
def estimation_errors():
    out = {}
    for kind in ("finite-time", "asymptotic"):
        run = simulate(load_config("case2", {"duration": WINDOW[1], "observer.kind": kind}))
        assert run.status == "succeeded", run.reason
        mask = run.log.t >= WINDOW[0]
        err = run.log.tau_d_hat[mask] - run.log.tau_d[mask]
        out[kind] = np.sqrt(np.mean(err**2, axis=0))
    return out


@pytest.mark.outcome
def test_finite_time_observer_beats_asymptotic_on_every_axis(estimation_errors):
    ft, asym = estimation_errors["finite-time"], estimation_errors["asymptotic"]
    assert np.all(ft < asym), f"RMS error per axis, finite-time {np.round(ft, 2)} vs asymptotic {np.round(asym, 2)}"


@pytest.mark.outcome
def test_finite_time_observer_tracks_the_disturbance(estimation_errors):
    ft = estimation_errors["finite-time"]
    # amplitude 10 on every axis; heave carries the crabbing-induced coupling and converges last
    limits = np.array([2.0, 6.0, 12.0, 2.0, 2.0, 2.0])
    assert np.all(ft < limits), f"finite-time RMS error {np.round(ft, 2)} over {WINDOW} s, limits {limits}"
