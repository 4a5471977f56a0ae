"""Acoustic navigation (SPEC section 4c): the estimator alone on a known track, then in the closed loop."""

import math

import numpy as np
import pytest

from app.config.loader import ConfigError, load_config
from app.config.schema import NavigationConfig
from app.report.frames import frame_from_log, frames_from_columns
from app.report.writer import timeseries_columns
from app.sim.dock import station
from app.sim.model import current_velocity
from app.sim.navigation import (
    DVL_BIAS,
    DVL_SCALE,
    FIX_APPLIED,
    FIX_REJECTED,
    FIX_RESET,
    HEADING_BIAS,
    LAUNCH,
    OUTLIER,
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


def _track(cfg: NavigationConfig, steps: int, fixes: list[int] | None = None, noise=None, codes=None):
    """The true positions, the estimates and the filter's variances along the straight pass (its
    ``noise`` drawn from ``cfg`` unless given); the samples at which the estimator says it applied a
    fix are appended to ``fixes``, what became of each fix that arrived (app.sim.navigation's codes) to ``codes``."""
    f = navigation_step_function(cfg, STATION, T)
    noise = navigation_noise(cfg, steps, T) if noise is None else noise
    nav = initial_state(cfg, np.r_[START, 0, 0, 0], noise[0, LAUNCH])
    truth, estimate, variance = np.zeros((steps, 3)), np.zeros((steps, 3)), np.zeros(steps)
    for k in range(steps):
        truth[k] = START + VELOCITY * k * T
        x = np.r_[truth[k], 0, 0, 0, VELOCITY, 0, 0, 0]  # level, heading north: body = NED velocity
        out = [np.asarray(v).ravel() for v in f(x, noise[k], nav, np.zeros(3))]
        nav, fix, sigma = out[2], out[3], out[6]
        estimate[k], variance[k] = out[8], np.mean(sigma**2)  # the filter's own position
        if fixes is not None and fix[0] == 1:
            fixes.append(k)
        if codes is not None and fix[0] != 0:
            codes.append(int(fix[0]))
    return truth, estimate, variance


@pytest.mark.parametrize("dvl_error", [0.01, 0.05])
def test_the_estimate_error_matches_the_filters_own_variance(dvl_error):
    """Over 5 seeds of a 40 s pass the error's rms is of the size the Kalman filter expects."""
    errors, sigmas = [], []
    for seed in range(5):
        cfg = NavigationConfig(kind="acoustic", dvl_error=dvl_error, seed=seed)
        truth, estimate, variance = _track(cfg, 4000)
        truth, estimate, variance = truth[200:], estimate[200:], variance[200:]  # from the first fix on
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
    """Exact dead reckoning (no DVL, AHRS error; every reply heard): the estimate jumps
    off the truth only at the samples ``ping + ceil(2 r / 1500 m/s / T)``."""
    exact = {name: 0.0 for name in ("dvl_error", "ahrs_error", "dvl_bias", "dvl_scale_error", "ahrs_heading_bias")}
    cfg = NavigationConfig(
        kind="acoustic", initial_error=0.5, usbl_dropout_rate=0.0, usbl_outlier_rate=0.0, seed=3, **exact
    )
    steps, fixes = 1000, []
    truth, estimate, _ = _track(cfg, steps, fixes)
    error = estimate - truth
    # between fixes the error moves by T times the estimated DVL bias (some 1e-5 m a sample), at a fix by cm
    jumps = {int(k) for k in np.flatnonzero(np.abs(np.diff(error, axis=0)).max(axis=1) > 2e-4) + 1}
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
    cfg = load_config("case2", {"navigation.kind": "acoustic", "navigation.initial_error": 0.0})
    run = simulate(cfg)
    assert run.status == "succeeded", run.reason
    log = run.log
    nav_error = np.linalg.norm(log.eta_hat[:, :3] - log.x[:, :3], axis=1)
    assert 1e-4 < nav_error.max() < 0.25, f"navigation error up to {nav_error.max():.3f} m"
    attitude_error = np.abs(log.eta_hat[:, 3:] - log.x[:, 3:6])
    bound = 6 * cfg.navigation.ahrs_error + 4 * cfg.navigation.ahrs_heading_bias  # noise and the heading bias
    assert attitude_error.max() < bound, f"AHRS off by {attitude_error.max():.4f} rad"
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
    every = {"navigation.usbl_dropout_rate": 0.0, "navigation.usbl_outlier_rate": 0.0}
    run = simulate(load_config("case2", {**SHORT, **every, "navigation.usbl_rate": 2.0}))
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


def test_perfect_navigation_sees_the_true_pose_and_current():
    run = simulate(load_config("case2", {"duration": 1.0, "current.speed": 0.3, "current.heading": "90deg"}))
    assert np.array_equal(run.log.eta_hat, run.log.x[:, :6])
    assert np.isnan(run.log.scalars["usbl_fix"]).all(), "no fix under perfect navigation"
    assert np.array_equal(run.log.v_c_hat, np.tile(current_velocity(0.3, math.pi / 2), (run.log.n, 1)))
    assert not run.log.nav_sigma.any(), "the truth is known exactly"


def test_the_per_run_errors_are_drawn_from_the_seed_and_repeat():
    """The DVL's bias and scale factor and the AHRS's heading bias are one draw per run (the same in
    every row), the same for the same seed, another for another, of the datasheet's size over seeds."""
    cfg = NavigationConfig(kind="acoustic", seed=4)
    noise, again = navigation_noise(cfg, 300, T), navigation_noise(cfg, 300, T)
    assert np.array_equal(noise, again)
    for columns in (DVL_BIAS, DVL_SCALE, HEADING_BIAS, LAUNCH):
        assert np.array_equal(noise[:, columns], np.broadcast_to(noise[0, columns], noise[:, columns].shape))
    other = navigation_noise(NavigationConfig(kind="acoustic", seed=5), 300, T)
    assert not np.array_equal(noise[0, DVL_BIAS], other[0, DVL_BIAS])
    draws = np.array([navigation_noise(NavigationConfig(kind="acoustic", seed=s), 1, T)[0] for s in range(400)])
    for columns, sigma in ((DVL_BIAS, cfg.dvl_bias), (DVL_SCALE, cfg.dvl_scale_error)):
        assert np.std(draws[:, columns]) == pytest.approx(sigma, rel=0.15)


def test_a_filter_that_took_an_outlier_at_launch_resets_to_the_fixes_after_it():
    """The first fix off by 7 m passes the gate of a launch known to 3 m and pulls the estimate off;
    the true fixes after it are rejected, and the filter locks out unless it resets: after
    ``usbl_reset_after`` of them in a row it takes the next as its position, and tracks again."""
    quiet = {"usbl_dropout_rate": 0.0, "usbl_outlier_rate": 0.0, "initial_error": 3.0, "seed": 2}
    errors, codes = {}, {}
    for reset_after in (3, 1000):
        cfg = NavigationConfig(kind="acoustic", usbl_reset_after=reset_after, **quiet)
        noise = navigation_noise(cfg, 1000, T)
        noise[0, OUTLIER] = (5.0, -5.0, 0.0)  # the first ping's fix: multipath
        codes[reset_after] = []
        truth, estimate, _ = _track(cfg, 1000, noise=noise, codes=codes[reset_after])
        errors[reset_after] = np.linalg.norm(estimate - truth, axis=1)
    assert codes[3][:5] == [FIX_APPLIED, FIX_REJECTED, FIX_REJECTED, FIX_RESET, FIX_APPLIED], codes[3]
    assert codes[1000][:5] == [FIX_APPLIED] + [FIX_REJECTED] * 4, "without a reset it locks out"
    assert errors[1000][-1] > 3.0 and errors[3][-1] < 0.2, (errors[1000][-1], errors[3][-1])


def test_outliers_and_dropouts_are_rejected_fix_events():
    """Every fix off by metres is rejected by the gate and every lost reply said, each as an event
    (usbl_fix -1 and -2 in the record); none is applied."""
    base = {**SHORT, "navigation.initial_error": 0.0, "navigation.usbl_reset_after": 1000}  # no reset to an outlier
    outliers = simulate(load_config("case2", {**base, "navigation.usbl_outlier_rate": 1.0}))
    lost = simulate(load_config("case2", {**base, "navigation.usbl_dropout_rate": 1.0}))
    for run in (outliers, lost):
        assert run.status == "succeeded", run.reason
        assert not (run.log.scalars["usbl_fix"] == 1).any(), "no fix applied"
    rejected = [e.k for e in outliers.events if e.kind == "usbl_fix_rejected"]
    assert rejected and rejected == list(np.flatnonzero(outliers.log.scalars["usbl_fix"] == -1))
    assert (outliers.log.scalars["usbl_d2"][rejected] > outliers.config.navigation.usbl_gate).all()
    pings = list(range(0, lost.log.n, ping_interval(lost.config.navigation, T)))
    assert [e.k for e in lost.events if e.kind == "usbl_reply_lost"] == pings


def test_the_water_heading_reads_the_estimated_current():
    """remus-dock steers into the current its navigation estimates: told the truth at launch, it flies
    otherwise than from a first estimate of still water; under perfect navigation the estimate's
    first guess is not read."""
    short = {"duration": 2.0, "allocator.trigger": "time"}  # ends before the docking line: no range trigger
    truth = {**short, "navigation.initial_current": [0.2, 0.0]}  # remus-dock's current: 0.2 m/s north
    told, guessed = simulate(load_config("remus-dock", truth)), simulate(load_config("remus-dock", short))
    assert np.allclose(told.log.v_c_hat[0, :2], [0.2, 0.0], atol=0.02)
    assert np.allclose(guessed.log.v_c_hat[0, :2], [0.0, 0.0], atol=0.02)
    assert not np.array_equal(told.log.x, guessed.log.x), "the heading target ignored the estimate"
    perfect = {**short, "navigation.kind": "perfect"}
    a = simulate(load_config("remus-dock", perfect))
    b = simulate(load_config("remus-dock", {**perfect, "navigation.initial_current": [0.0, 0.5]}))
    assert np.array_equal(a.log.x, b.log.x)


def test_mpc_smc_navigates_acoustically_and_the_mpc_baseline_refuses():
    run = simulate(load_config("case2", {"controller": "mpc-smc", "duration": 2.0, "navigation.kind": "acoustic"}))
    assert run.status == "succeeded", run.reason
    assert not np.array_equal(run.log.eta_hat, run.log.x[:, :6])
    with pytest.raises(ConfigError, match="acoustic"):
        load_config("case2", {"controller": "mpc", "navigation.kind": "acoustic"})
    with pytest.raises(ConfigError, match="navigation.usbl_rate"):
        load_config("case2", {"navigation.usbl_rate": 0})
