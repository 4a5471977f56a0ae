"""Acoustic navigation (SPEC section 4c): the estimator alone on a known track, then in the closed loop."""

import math

import numpy as np
import pytest

from app.config.loader import ConfigError, load_config
from app.config.schema import NavigationConfig
from app.report.frames import frame_from_log, frames_from_columns
from app.report.writer import timeseries_columns
from app.sim.dock import station
from app.sim.navigation import (
    SOUND_SPEED,
    expected_fix_error,
    initial_state,
    navigation_noise,
    navigation_step_function,
    ping_interval,
)
from app.sim.trajectory import run_reference
from app.simulate import simulate

T = 0.01
STATION = np.zeros(3)
START, VELOCITY = np.array([-30.0, 10.0, -5.0]), np.array([1.0, 0.0, 0.0])  # a straight pass by the station


def _track(cfg: NavigationConfig, steps: int, fixes: list[int] | None = None):
    """The true positions, the estimates and the filter's variances along the straight pass; the
    samples at which the estimator says it applied a fix are appended to ``fixes``."""
    f = navigation_step_function(cfg, STATION, T)
    noise = navigation_noise(cfg, steps, T)
    nav = initial_state(np.r_[START, 0, 0, 0])
    truth, estimate, variance = np.zeros((steps, 3)), np.zeros((steps, 3)), np.zeros(steps)
    for k in range(steps):
        truth[k] = START + VELOCITY * k * T
        x = np.r_[truth[k], 0, 0, 0, VELOCITY, 0, 0, 0]  # level, heading north: body = NED velocity
        eta_hat, nav, fix = (np.asarray(v).ravel() for v in f(x, noise[k], nav))
        estimate[k], variance[k] = eta_hat[:3], np.trace(nav[3:12].reshape(3, 3)) / 3
        if fixes is not None and fix[0] == 1:
            fixes.append(k)
    return truth, estimate, variance


@pytest.mark.parametrize("dvl_error", [0.01, 0.05])
def test_the_estimate_error_matches_the_filters_own_variance(dvl_error):
    """Over 5 seeds of a 40 s pass the error's rms is of the size the Kalman filter expects."""
    errors, sigmas = [], []
    for seed in range(5):
        cfg = NavigationConfig(kind="acoustic", dvl_error=dvl_error, seed=seed)
        truth, estimate, variance = _track(cfg, 4000)
        errors.append(np.linalg.norm(estimate - truth, axis=1) ** 2 / 3)
        sigmas.append(variance)
    ratio = math.sqrt(np.mean(errors) / np.mean(sigmas))
    assert 0.2 < ratio < 2.0, f"error rms / filter sigma = {ratio:.2f} (dvl_error {dvl_error} m/s)"


def test_fixes_bound_the_dead_reckoning_drift():
    """With a poor DVL the USBL fixes at 1 Hz keep the error well below dead reckoning's (one fix a minute)."""
    rms = {}
    for rate in (1.0, 1 / 60):
        drift = []
        for seed in range(3):
            truth, estimate, _ = _track(
                NavigationConfig(kind="acoustic", dvl_error=0.3, usbl_rate=rate, seed=seed), 5000
            )
            drift.append(np.linalg.norm(estimate - truth, axis=1)[2000:])
        rms[rate] = float(np.sqrt(np.mean(np.square(drift))))
    assert rms[1.0] < 0.6 * rms[1 / 60], f"fixed {rms[1.0]:.3f} m rms, dead reckoned {rms[1 / 60]:.3f} m rms"
    assert rms[1.0] < expected_fix_error(NavigationConfig(kind="acoustic"), 35.0), "worse than a single fix"


def test_a_fix_is_measured_at_the_ping_and_applied_when_its_reply_arrives():
    """Exact dead reckoning (no DVL, AHRS error): the estimate moves off the truth only at the samples
    ``ping + ceil(2 r / 1500 m/s / T)``."""
    cfg = NavigationConfig(kind="acoustic", dvl_error=0.0, ahrs_error=0.0, seed=3)
    steps, fixes = 1000, []
    truth, estimate, _ = _track(cfg, steps, fixes)
    error = estimate - truth
    jumps = {int(k) for k in np.flatnonzero(np.abs(np.diff(error, axis=0)).max(axis=1) > 1e-9) + 1}
    pings = range(0, steps, ping_interval(cfg, T))
    arrivals = {k + math.ceil(2 * np.linalg.norm(truth[k] - STATION) / SOUND_SPEED / T) for k in pings}
    assert jumps == {k for k in arrivals if k < steps}, f"corrections at {sorted(jumps)}, replies at {sorted(arrivals)}"
    assert min(jumps) - 0 == 5, "the first reply (31.6 m away) takes 5 samples"
    assert set(fixes) == jumps and len(fixes) == len(jumps), f"fixes said at {fixes}, applied at {sorted(jumps)}"


SHORT = {"duration": 4.0, "navigation.kind": "acoustic"}


def test_a_seeded_run_repeats_to_the_bit_and_another_seed_differs():
    first, again = simulate(load_config("case2", SHORT)), simulate(load_config("case2", SHORT))
    other = simulate(load_config("case2", {**SHORT, "navigation.seed": 1}))
    for run in (first, again, other):
        assert run.status == "succeeded", run.reason
    for name in ("x", "eta_hat", "tau"):
        a, b = getattr(first.log, name), getattr(again.log, name)
        assert np.array_equal(a, b), f"{name} differs between two runs of seed 0 by {np.abs(a - b).max():.2e}"
    assert not np.array_equal(first.log.eta_hat, other.log.eta_hat), "seed 1 navigated as seed 0"


@pytest.mark.outcome
def test_the_controller_sees_the_estimate_and_the_metrics_judge_the_truth():
    """case2 with acoustic fixes from the end of its docking line: the estimate stays within a few cm
    (one fix at 20 m is 0.27 m, 1 sigma), the controller acts on it, and the position error of the
    metrics is the true one."""
    cfg = load_config("case2", {"navigation.kind": "acoustic"})
    run = simulate(cfg)
    assert run.status == "succeeded", run.reason
    log = run.log
    nav_error = np.linalg.norm(log.eta_hat[:, :3] - log.x[:, :3], axis=1)
    assert 1e-4 < nav_error.max() < 0.25, f"navigation error up to {nav_error.max():.3f} m"
    attitude_error = np.abs(log.eta_hat[:, 3:] - log.x[:, 3:6])
    assert attitude_error.max() < 6 * cfg.navigation.ahrs_error, f"AHRS off by {attitude_error.max():.4f} rad"
    true_error = np.linalg.norm(log.x[-1, :3] - log.p_d[-1])
    assert run.metrics["final_error_m"] == pytest.approx(true_error), "the metrics must judge the true pose"


def test_the_record_keeps_truth_and_estimate():
    run = simulate(load_config("case2", SHORT))
    log, k = run.log, 250
    columns = timeseries_columns(log)
    assert np.array_equal(np.column_stack([columns[f"eta_hat_{i}"] for i in range(1, 7)]), log.eta_hat)
    assert np.array_equal(np.column_stack([columns[name] for name in ("x", "y", "z")]), log.x[:, :3])
    live, stored = frame_from_log(log, k), frames_from_columns(columns)[k]
    assert live["eta_hat"] == stored["eta_hat"] == list(log.eta_hat[k]), "frames carry the estimate"
    assert live["eta"] == list(log.x[k, :6]) and live["eta"] != live["eta_hat"]


def test_the_record_marks_the_usbl_fixes_where_the_estimate_took_them():
    """usbl_fix is 1 at the samples whose estimate took a fix: one reply per ping (1 Hz), each arriving
    after the two-way travel from the station to the vehicle's true position at the ping."""
    run = simulate(load_config("case2", {**SHORT, "navigation.usbl_rate": 2.0}))
    log, T = run.log, run.config.T
    fixes = np.flatnonzero(log.scalars["usbl_fix"] == 1)
    assert set(np.unique(log.scalars["usbl_fix"])) == {0.0, 1.0}, np.unique(log.scalars["usbl_fix"])
    assert station(run.config) is None, "a run this short ends before the docking line"
    beacon = run_reference(run.config)[-1]  # the USBL transceiver: at the path's end when there is no station
    pings = range(0, log.n, ping_interval(run.config.navigation, T))
    replies = [k + math.ceil(2 * np.linalg.norm(log.x[k, :3] - beacon) / SOUND_SPEED / T) for k in pings]
    assert list(fixes) == [k for k in replies if k < log.n], f"fixes at {list(fixes)}, replies due at {replies}"
    latest = timeseries_columns(log)["usbl_fix_t"]  # the stored column: the latest fix's time, NaN before the first
    assert np.isnan(latest[: fixes[0]]).all() and np.array_equal(latest[fixes], log.t[fixes])
    thinned = latest[::7]  # a page's every N-th row still tells each fix, as long as fixes are N samples apart
    assert np.array_equal(np.unique(thinned[np.isfinite(thinned)]), log.t[fixes[fixes <= 7 * (len(thinned) - 1)]])


def test_perfect_navigation_sees_the_true_pose():
    run = simulate(load_config("case2", {"duration": 1.0}))
    assert np.array_equal(run.log.eta_hat, run.log.x[:, :6])
    assert np.isnan(run.log.scalars["usbl_fix"]).all(), "no fix under perfect navigation"


def test_mpc_smc_navigates_acoustically_and_the_mpc_baseline_refuses():
    run = simulate(load_config("case2", {"controller": "mpc-smc", "duration": 2.0, "navigation.kind": "acoustic"}))
    assert run.status == "succeeded", run.reason
    assert not np.array_equal(run.log.eta_hat, run.log.x[:, :6])
    with pytest.raises(ConfigError, match="acoustic"):
        load_config("case2", {"controller": "mpc", "navigation.kind": "acoustic"})
    with pytest.raises(ConfigError, match="navigation.usbl_rate"):
        load_config("case2", {"navigation.usbl_rate": 0})
