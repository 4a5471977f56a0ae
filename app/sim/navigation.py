"""Acoustic navigation (SPEC sections 4c, 4d): what the controller sees of the pose, the velocity and
the current. The sensors and their datasheets: docs/navigation.md.

Sensors. A DVL measures the velocity over the bottom (bottom track: per axis a bias and a
scale-factor error drawn per run, plus noise) and through the water (water track, the same
transducer: the same bias and scale); an AHRS the attitude (a heading bias drawn per run, plus
noise); a USBL transceiver at the docking station fixes the position (a range error of a floor
plus a share of the slant range, a bearing error in azimuth and elevation, a share of fixes off by
metres by multipath, a share of pings whose reply is lost), the fix measured at the ping and
applied when its reply arrives (two-way travel at :data:`SOUND_SPEED`). The launch position is
known to ``initial_error``; the first estimate is drawn from it.

Estimator. An extended Kalman filter over the position, the DVL bias (body axes), the current
(north, east) and the AHRS heading bias (:data:`FILTER` states): the position dead reckoned on the
bottom-track velocity less the bias, turned by the attitude less the heading bias; the current
measured each sample as the difference of the bottom- and water-track velocities turned to NED
(the bias cancels); each USBL fix gated by its squared Mahalanobis distance (``usbl_gate``) and
applied as an innovation against the estimate held at the ping (the displacement dead reckoned
since being common to both; the covariance is the present one, a slight over-estimate). A filter
whose estimate has gone wrong (an outlier taken at launch, while the position was still uncertain
enough to pass it) would reject every true fix after it: after ``usbl_reset_after`` fixes rejected
in a row it takes the next one as its position, with the fix's covariance (a reset, an event).

What the controller feeds on. The filter's corrections (a fix's jump, the biases' and the current's
updates) are passed on to the controller through a first-order low-pass at ``correction_bandwidth``
(held back in :data:`STATE` and let go sample by sample), the prediction at once: a fix moves
what the controller sees smoothly rather than by a step its increments would turn into a spike of
``nu_r_dot = O / T`` (Eq. 37). A vehicle's inertial filter propagates its velocity and attitude on
the accelerometers and gyros between DVL pings and AHRS outputs, so their noise reaches the
controller low-passed at the filter's crossover (``fusion_bandwidth``): with the inertial sensors
taken as exact, the velocity and attitude seen are the truth plus the sensors' errors through a
first-order low-pass (carried here as :data:`ERRORS`), the biases as they are less the filter's
estimates of them.

The noise of a run is drawn up front from ``navigation.seed`` (:func:`navigation_noise`), one row
per sample (the per-run draws repeated in every row), so a seeded run repeats to the bit; the
estimator is one CasADi function (:func:`navigation_step_function`) in the composition of
Algorithm 1 (app.control.algorithm1), the same on numbers and in the native batch, built without
what only the noise and the first estimate read (:func:`graph_config`).
"""

from __future__ import annotations

import math
from dataclasses import fields, replace

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.config.schema import NavigationConfig
from app.sim.buffered import BufferedBlock
from app.sim.compiled import compiled, shape_key
from app.sim.model import J1

SOUND_SPEED = 1500.0  # m/s, the USBL's two-way travel
# A sample's noise row, by column: what each holds
PING = 0  # 1: a USBL ping; -1: a ping whose reply is lost; 0: none
RANGE = 1  # the range error, standard normal (scaled by the floor and the share of slant range)
BEARING = slice(2, 4)  # azimuth and elevation errors (rad)
DVL = slice(4, 7)  # bottom-track noise (m/s)
AHRS = slice(7, 10)  # attitude noise (rad), scaled to ahrs_error at the low-pass's output
OUTLIER = slice(10, 13)  # a fix's multipath error (m; zero but at outliers)
DVL_BIAS = slice(13, 16)  # per run (m/s)
DVL_SCALE = slice(16, 19)  # per run (-)
HEADING_BIAS = 19  # per run (rad)
WATER = slice(20, 23)  # water-track noise (m/s)
LAUNCH = slice(23, 26)  # per run: the launch position's error (m)
NOISE = 26
FILTER = 9  # the EKF's states: position (3), DVL bias (3), current (north, east), heading bias
ERRORS = 6  # the low-passed sensor noise: attitude (3), velocity (3)
# filter, P, pending, countdown, z (3), position at the ping (3), errors, the corrections not yet passed on (FILTER),
# the fixes rejected in a row
STATE = FILTER + FILTER**2 + 2 + 6 + ERRORS + FILTER + 1
BIAS_WALK = 1e-5  # m/s per sqrt(s): the DVL bias's random walk in the filter's model
CURRENT_WALK = 1e-3  # m/s per sqrt(s): the current's random walk in the filter's model
HEADING_WALK = 1e-5  # rad per sqrt(s): the heading bias's
FIX_APPLIED, FIX_RESET, FIX_REJECTED, REPLY_LOST = 1.0, 2.0, -1.0, -2.0  # usbl_fix at a sample (0: none)


def ping_interval(cfg: NavigationConfig, T: float) -> int:
    """Samples between two USBL pings (at least one)."""
    return max(1, round(1.0 / (cfg.usbl_rate * T)))


def lowpass_gain(cfg: NavigationConfig, T: float) -> float:
    """The first-order low-pass's gain per sample at ``fusion_bandwidth``: ``1 - exp(-2 pi f T)``."""
    return 1.0 - math.exp(-2.0 * math.pi * cfg.fusion_bandwidth * T)


def navigation_noise(cfg: NavigationConfig, steps: int, T: float) -> NDArray[np.float64]:
    """Every sample's noise row (``(steps, NOISE)``), drawn from ``cfg.seed`` (numpy Generator)."""
    rng = np.random.default_rng(cfg.seed)
    noise = np.zeros((steps, NOISE))
    pings = np.arange(0, steps, ping_interval(cfg, T))
    lost = rng.random(pings.size) < cfg.usbl_dropout_rate
    noise[pings, PING] = np.where(lost, -1.0, 1.0)
    noise[:, RANGE] = rng.standard_normal(steps)
    noise[:, BEARING] = cfg.usbl_bearing_error * rng.standard_normal((steps, 2))
    noise[:, DVL] = cfg.dvl_error * rng.standard_normal((steps, 3))
    a = lowpass_gain(cfg, T)  # white input whose low-pass has the deviation ahrs_error
    noise[:, AHRS] = cfg.ahrs_error * math.sqrt((2.0 - a) / a) * rng.standard_normal((steps, 3))
    outliers = pings[rng.random(pings.size) < cfg.usbl_outlier_rate]
    noise[outliers, OUTLIER] = cfg.usbl_outlier_error * rng.standard_normal((outliers.size, 3))
    noise[:, DVL_BIAS] = cfg.dvl_bias * rng.standard_normal(3)
    noise[:, DVL_SCALE] = cfg.dvl_scale_error * rng.standard_normal(3)
    noise[:, HEADING_BIAS] = cfg.ahrs_heading_bias * rng.standard_normal()
    noise[:, WATER] = cfg.dvl_water_error * rng.standard_normal((steps, 3))
    noise[:, LAUNCH] = cfg.initial_error * rng.standard_normal(3)
    return noise


def initial_state(
    cfg: NavigationConfig, eta0: NDArray[np.float64], launch_error: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The estimator's state at launch (STATE,): the position ``eta0[:3] + launch_error``, no bias, the
    current ``initial_current``, their variances (the launch's, the datasheet's biases', the
    current's ``current_sigma``), no fix pending, no sensor error filtered yet."""
    state = np.zeros(STATE)
    state[:3] = eta0[:3] + launch_error
    state[6:8] = cfg.initial_current
    variance = [cfg.initial_error**2 + 1e-8] * 3 + [cfg.dvl_bias**2 + 1e-12] * 3
    variance += [cfg.current_sigma**2] * 2 + [cfg.ahrs_heading_bias**2 + 1e-12]
    state[FILTER : FILTER + FILTER**2] = np.diag(variance).ravel()
    return state


def _slant_range(d: ca.SX) -> ca.SX:
    """``|d|``, kept off zero (a vehicle at the transceiver)."""
    return ca.sqrt(ca.sumsqr(d) + 1e-12)


def _usbl_fix(station: ca.DM, p: ca.SX, noise: ca.SX, cfg: NavigationConfig) -> tuple[ca.SX, ca.SX]:
    """A USBL fix ``z`` (3,) of the true position ``p`` from the ``station`` (3,): its range error a
    floor plus a share of the slant range, its bearing errors, its multipath error; and the slant range."""
    d = p - station
    r = _slant_range(d)
    az = ca.atan2(d[1], d[0]) + noise[BEARING][0]
    el = ca.atan2(d[2], ca.sqrt(d[0] ** 2 + d[1] ** 2)) + noise[BEARING][1]
    los = ca.vertcat(ca.cos(el) * ca.cos(az), ca.cos(el) * ca.sin(az), ca.sin(el))
    measured = r + (cfg.usbl_range_floor + cfg.usbl_range_error * r) * noise[RANGE]
    return station + measured * los + noise[OUTLIER], r


def _fix_covariance(cfg: NavigationConfig, station: ca.DM, z: ca.SX) -> ca.SX:
    """A fix's covariance (3, 3) at its measured position ``z``: the range error along the line of
    sight, the bearing error across it."""
    d = z - station
    r = _slant_range(d)
    los = d / r
    along = ca.mtimes(los, los.T)
    sigma_r, sigma_b = cfg.usbl_range_floor + cfg.usbl_range_error * r, cfg.usbl_bearing_error * r
    return sigma_r**2 * along + sigma_b**2 * (ca.SX.eye(3) - along) + 1e-10 * ca.SX.eye(3)


def _update(s: ca.SX, P: ca.SX, H: ca.SX, innovation: ca.SX, R: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """A Kalman update: the state, its covariance (symmetrised) and the squared Mahalanobis distance."""
    S = ca.mtimes([H, P, H.T]) + R
    S_inv = ca.inv(S)
    K = ca.mtimes([P, H.T, S_inv])
    P_next = P - ca.mtimes([K, H, P])
    d2 = ca.mtimes([innovation.T, S_inv, innovation])
    return s + ca.mtimes(K, innovation), 0.5 * (P_next + P_next.T), d2


def _position_reset(P: ca.SX, R: ca.SX) -> ca.SX:
    """``P`` with the position's block the fix's covariance ``R`` (3, 3) and its correlations with the
    other states dropped: the filter starts its position again from a fix."""
    n = P.shape[0]
    keep = ca.diag(ca.vertcat(ca.DM.zeros(3), ca.DM.ones(n - 3)))
    placed = ca.vertcat(ca.horzcat(R, ca.SX.zeros(3, n - 3)), ca.SX.zeros(n - 3, n))
    return ca.mtimes([keep, P, keep]) + placed


def _corrected(attitude: ca.SX, heading_bias: ca.SX) -> ca.SX:
    """The pose's attitude part with the heading less the estimated bias (6,: the position left zero)."""
    return ca.vertcat(0, 0, 0, attitude[0], attitude[1], attitude[2] - heading_bias)


def navigation_step_function(
    cfg: NavigationConfig, station: NDArray[np.float64], T: float, heading_water: bool = False
) -> ca.Function:
    """``(x, noise, nav, v_c) -> (eta_hat, nu_hat, nav_next, fix, d2, v_c_hat, sigma, water, p_filter)``:
    the pose and velocity seen at this sample (the filter's, its corrections passed on at
    ``correction_bandwidth``), the estimator's state at the next, what became of a USBL
    fix here (``FIX_APPLIED``, ``FIX_REJECTED`` by the gate, ``REPLY_LOST`` at the ping of a lost
    reply, 0: none) with its squared Mahalanobis distance (NaN: none), the current's estimate (3,),
    the position's 1-sigma per axis (3,), the current the heading target allows for (the
    estimate under ``heading_water``, zero otherwise) and the filter's own position (3,). ``v_c`` is the true current (NED), what the
    water track measures. Order: a fix whose reply arrives is applied (gated), a ping measures the
    true position, the current is measured, then the filter predicts over the sample."""
    x, noise, nav, v_c = ca.SX.sym("x", 12), ca.SX.sym("noise", NOISE), ca.SX.sym("nav", STATE), ca.SX.sym("v_c", 3)
    n = FILTER
    p_true, attitude, v_true, omega = x[:3], x[3:6], x[6:9], x[9:12]
    s, P = nav[:n], ca.reshape(nav[n : n + n * n], n, n)
    rest = nav[n + n * n :]
    pending, countdown, z, p_ping = rest[0], rest[1], rest[2:5], rest[5:8]
    errors, held, streak = rest[8 : 8 + ERRORS], rest[8 + ERRORS : 8 + ERRORS + n], rest[8 + ERRORS + n]
    prior = s
    st = ca.DM(station)
    # the reply of an earlier ping arrives: the fix gated, then applied against the estimate at the ping
    H_fix = ca.horzcat(ca.SX.eye(3), ca.SX.zeros(3, n - 3))
    R_fix = _fix_covariance(cfg, st, z)
    s_fix, P_fix, d2 = _update(s, P, H_fix, z - p_ping, R_fix)
    arrives = ca.logic_and(pending > 0.5, countdown <= 0)
    accepted = ca.logic_and(arrives, d2 <= cfg.usbl_gate)
    reset = ca.logic_and(ca.logic_and(arrives, ca.logic_not(accepted)), streak + 1 >= cfg.usbl_reset_after)
    s_reset, P_reset = ca.vertcat(s[:3] + z - p_ping, s[3:]), _position_reset(P, R_fix)
    s = ca.if_else(accepted, s_fix, ca.if_else(reset, s_reset, s))
    P = ca.if_else(accepted, P_fix, ca.if_else(reset, P_reset, P))
    streak = ca.if_else(ca.logic_and(arrives, ca.logic_not(ca.logic_or(accepted, reset))), streak + 1, streak)
    streak = ca.if_else(ca.logic_or(accepted, reset), 0, streak)
    pending = ca.if_else(arrives, 0, pending)
    fix = ca.if_else(accepted, FIX_APPLIED, ca.if_else(reset, FIX_RESET, ca.if_else(arrives, FIX_REJECTED, 0)))
    fix = ca.if_else(noise[PING] < -0.5, REPLY_LOST, fix)
    d2 = ca.if_else(arrives, d2, math.nan)
    # a ping: the fix of the true position, applied when the reply arrives (two-way travel)
    ping = noise[PING] > 0.5
    z_new, r_true = _usbl_fix(st, p_true, noise, cfg)
    travel = ca.fmax(1, ca.ceil(2 * r_true / SOUND_SPEED / T))
    pending, countdown = ca.if_else(ping, 1, pending), ca.if_else(ping, travel, countdown)
    z, p_ping = ca.if_else(ping, z_new, z), ca.if_else(ping, s[:3], p_ping)
    # the sensors: AHRS (heading bias, low-passed noise), DVL bottom and water track (bias, scale, noise)
    e_att, e_vel = errors[:3], errors[3:]
    measured_attitude = attitude + ca.vertcat(0, 0, noise[HEADING_BIAS]) + e_att
    scale, bias = 1 + noise[DVL_SCALE], noise[DVL_BIAS]
    v_bottom = scale * v_true + bias + noise[DVL]
    v_water = scale * (v_true - ca.mtimes(J1(x[:6]).T, v_c)) + bias + noise[WATER]
    R_hat = J1(_corrected(measured_attitude, s[8]))
    # the current: the difference of the tracks turned to NED (the bias cancels)
    H_cur = ca.horzcat(ca.SX.zeros(2, 6), ca.SX.eye(2), ca.SX.zeros(2, 1))
    measured_current = ca.mtimes(R_hat, v_bottom - v_water)[:2]
    water_noise = (cfg.dvl_error**2 + cfg.dvl_water_error**2 + 1e-12) * ca.SX.eye(2)
    s, P, _ = _update(s, P, H_cur, measured_current - s[6:8], water_noise)
    # what the controller sees: the filter's state with its corrections passed on at correction_bandwidth, the
    # attitude and velocity through the inertial filter less the estimated biases
    held = held + s - prior
    seen = s - held
    eta_hat = ca.vertcat(seen[:3], _corrected(measured_attitude, seen[8])[3:])
    nu_hat = ca.vertcat(scale * v_true + bias + e_vel - seen[3:6], omega)
    v_c_hat = ca.vertcat(seen[6:8], 0)
    sigma = ca.sqrt(ca.diag(P)[:3])
    # the prediction over the sample: dead reckoning on the bottom track
    v_ned = ca.mtimes(R_hat, v_bottom - s[3:6])
    turn = ca.vertcat(-v_ned[1], v_ned[0], 0)  # d(R v)/d(heading)
    F = ca.SX.eye(n)
    F[:3, 3:6] = -T * R_hat
    F[:3, 8] = -T * turn
    speed2 = ca.sumsqr(v_true)
    tau = 1.0 / (2.0 * math.pi * cfg.fusion_bandwidth)  # the low-passed attitude error's correlation time
    q_p = T**2 * cfg.dvl_error**2 + 2.0 * tau * T * speed2 * cfg.ahrs_error**2 + 1e-12  # its integral's growth
    q = ca.vertcat(q_p, q_p, q_p, *[T * BIAS_WALK**2] * 3, *[T * CURRENT_WALK**2] * 2, T * HEADING_WALK**2)
    s_next = ca.vertcat(s[:3] + T * v_ned, s[3:])
    P_next = ca.mtimes([F, P, F.T]) + ca.diag(q)
    a = lowpass_gain(cfg, T)
    errors_next = errors + a * (ca.vertcat(noise[AHRS], noise[DVL]) - errors)
    held_next = math.exp(-2.0 * math.pi * cfg.correction_bandwidth * T) * held
    nav_next = ca.vertcat(s_next, ca.vec(P_next), pending, countdown - 1, z, p_ping, errors_next, held_next, streak)
    water = v_c_hat if heading_water else ca.SX.zeros(3)
    return ca.Function(
        "navigation_step",
        [x, noise, nav, v_c],
        [eta_hat, nu_hat, nav_next, fix, d2, v_c_hat, sigma, water, s[:3]],
        ["x", "noise", "nav", "v_c"],
        ["eta_hat", "nu_hat", "nav_next", "fix", "d2", "v_c_hat", "sigma", "water", "p_filter"],
    )


# What shapes only the noise drawn up front and the first estimate, not the estimator's graph
NUMERIC_ONLY = (
    "seed", "usbl_rate", "usbl_outlier_rate", "usbl_outlier_error", "usbl_dropout_rate", "dvl_bias",
    "dvl_scale_error", "ahrs_heading_bias", "initial_error", "initial_current", "current_sigma",
)  # fmt: skip


def graph_config(cfg: NavigationConfig) -> NavigationConfig:
    """``cfg`` as far as it shapes the estimator's graph (and a prepared shape, app.prepare): the
    noise levels the filter assumes and the gate, not the seed nor the per-run draws' levels."""
    defaults = NavigationConfig()
    return replace(cfg, **{f.name: getattr(defaults, f.name) for f in fields(cfg) if f.name in NUMERIC_ONLY})


def navigation_step(
    cfg: NavigationConfig, station: NDArray[np.float64], T: float, heading_water: bool = False
) -> ca.Function:
    """:func:`navigation_step_function` compiled (kept in app.sim.cache). What shapes only the noise
    drawn up front (:func:`navigation_noise`) and the first estimate is left out of the graph: runs
    that differ in it share one library."""
    shaping = graph_config(cfg)
    key = shape_key(
        ("app.sim.navigation", "app.sim.model"),
        cfg=shaping,
        station=tuple(map(float, station)),
        T=T,
        heading_water=heading_water,
    )
    return compiled("navigation_step", lambda: navigation_step_function(shaping, station, T, heading_water), key)


class Navigation(BufferedBlock):
    """The acoustic navigation block of a composition: its estimator with buffers, its carried state
    (``nav``), the true current its water track measures (``v_c``, a parameter read in place) and
    the run's noise drawn up front (``noise``, one row per sample)."""

    PARAMETERS = ("v_c",)
    STATE = ("nav",)

    def __init__(
        self,
        cfg: NavigationConfig,
        station: NDArray[np.float64],
        T: float,
        steps: int,
        eta0: NDArray[np.float64],
        current: NDArray[np.float64] | None = None,
        heading_water: bool = False,
    ) -> None:
        self.station = station
        self.noise = navigation_noise(cfg, steps, T)
        super().__init__(navigation_step(cfg, station, T, heading_water))
        launch = self.noise[0, LAUNCH] if steps else np.zeros(3)
        self.buffer.inputs["nav"][:] = initial_state(cfg, eta0, launch)
        self.buffer.inputs["v_c"][:] = np.zeros(3) if current is None else current


def latest_fix_times(t: NDArray[np.float64], fix: NDArray[np.float64]) -> NDArray[np.float64]:
    """At each sample of times ``t`` (N,), the time of the latest USBL fix the estimate took (``fix``
    :data:`FIX_APPLIED` or :data:`FIX_RESET` at those samples), NaN before the first: a column whose
    every N-th row still tells each fix."""
    k = np.arange(len(t))
    latest = np.maximum.accumulate(np.where(fix >= FIX_APPLIED, k, -1)) if len(t) else k
    return np.where(latest >= 0, t[np.maximum(latest, 0)], np.nan)


def expected_fix_error(cfg: NavigationConfig, slant_range: float) -> float:
    """The 1-sigma radius of one USBL fix at ``slant_range`` (m): range (floor and share) and two bearing errors."""
    sigma_r = cfg.usbl_range_floor + cfg.usbl_range_error * slant_range
    return math.sqrt(sigma_r**2 + 2 * (cfg.usbl_bearing_error * slant_range) ** 2)
