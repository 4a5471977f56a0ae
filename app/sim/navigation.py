"""Acoustic navigation (SPEC section 4c): what the controller sees of the pose.

A USBL transceiver at the docking station fixes the vehicle's position (range error a fraction of
the slant range, bearing error in azimuth and elevation), the fix measured at the ping and applied
when its reply arrives (two-way travel at :data:`SOUND_SPEED`); between fixes the position is dead
reckoned on the DVL's velocity turned by the AHRS attitude; at each fix a Kalman filter over the
position corrects it. Delayed fixes are applied as innovations against the estimate held at the
ping, the displacement dead reckoned since being common to both. The attitude seen is the AHRS's.

The noise of a run is drawn up front from ``navigation.seed`` (:func:`navigation_noise`), one row
per sample, so a seeded run repeats to the bit; the estimator is one CasADi function
(:func:`navigation_step_function`) in the composition of Algorithm 1 (app.control.algorithm1), the
same on numbers and in the native batch.
"""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.config.schema import NavigationConfig
from app.sim.buffered import BufferedBlock
from app.sim.compiled import compiled, shape_key
from app.sim.model import J1

SOUND_SPEED = 1500.0  # m/s, the USBL's two-way travel
# A sample's noise row: ping (0/1), range (std normal), azimuth, elevation (rad), DVL (3, m/s), AHRS (3, rad)
NOISE = 10
STATE = 20  # the estimator's carried state: p_hat (3), P (9), pending, countdown, z (3), p_hat at the ping (3)
P0 = 1e-4  # m^2, the initial position variance per axis (the launch position is known)


def ping_interval(cfg: NavigationConfig, T: float) -> int:
    """Samples between two USBL pings (at least one)."""
    return max(1, round(1.0 / (cfg.usbl_rate * T)))


def navigation_noise(cfg: NavigationConfig, steps: int, T: float) -> NDArray[np.float64]:
    """Every sample's noise row (``(steps, NOISE)``), drawn from ``cfg.seed`` (numpy Generator)."""
    rng = np.random.default_rng(cfg.seed)
    noise = np.zeros((steps, NOISE))
    noise[:: ping_interval(cfg, T), 0] = 1.0
    noise[:, 1] = rng.standard_normal(steps)
    noise[:, 2:4] = cfg.usbl_bearing_error * rng.standard_normal((steps, 2))
    noise[:, 4:7] = cfg.dvl_error * rng.standard_normal((steps, 3))
    noise[:, 7:10] = cfg.ahrs_error * rng.standard_normal((steps, 3))
    return noise


def initial_state(eta0: NDArray[np.float64]) -> NDArray[np.float64]:
    """The estimator's state at launch: the true position, variance :data:`P0`, no fix pending. (STATE,)."""
    state = np.zeros(STATE)
    state[:3] = eta0[:3]
    state[3:12] = (P0 * np.eye(3)).ravel()
    return state


def _slant_range(d: ca.SX) -> ca.SX:
    """``|d|``, kept off zero (a vehicle at the transceiver)."""
    return ca.sqrt(ca.sumsqr(d) + 1e-12)


def _usbl_fix(station: ca.DM, p: ca.SX, noise: ca.SX, range_error: float) -> tuple[ca.SX, ca.SX]:
    """A USBL fix ``z`` (3,) of the true position ``p`` from the ``station`` (3,), its range error
    ``range_error`` times the slant range, its bearing errors ``noise[2:4]``; and the slant range."""
    d = p - station
    r = _slant_range(d)
    az = ca.atan2(d[1], d[0]) + noise[2]
    el = ca.atan2(d[2], ca.sqrt(d[0] ** 2 + d[1] ** 2)) + noise[3]
    los = ca.vertcat(ca.cos(el) * ca.cos(az), ca.cos(el) * ca.sin(az), ca.sin(el))
    return station + r * (1 + range_error * noise[1]) * los, r


def navigation_step_function(cfg: NavigationConfig, station: NDArray[np.float64], T: float) -> ca.Function:
    """``(x, noise, nav) -> (eta_hat, nav_next, fix)``: the pose seen at this sample, the estimator's
    state at the next, and 1 where a USBL fix was applied at this sample (0 elsewhere). A fix whose
    reply arrives now is applied first (Kalman update), then a ping
    measures the true position if the schedule says so, then the position is dead reckoned over the
    sample on the DVL and AHRS."""
    x, noise, nav = ca.SX.sym("x", 12), ca.SX.sym("noise", NOISE), ca.SX.sym("nav", STATE)
    p_true, attitude, v_true = x[:3], x[3:6], x[6:9]
    p_hat, P = nav[:3], ca.reshape(nav[3:12], 3, 3)
    pending, countdown, z, p_ping = nav[12], nav[13], nav[14:17], nav[17:20]
    st = ca.DM(station)
    # the reply of an earlier ping arrives: Kalman update with the innovation against the estimate at the ping
    r = _slant_range(z - st)
    los = (z - st) / r
    sigma_r, sigma_b = cfg.usbl_range_error * r, cfg.usbl_bearing_error * r
    along = ca.mtimes(los, los.T)
    R = sigma_r**2 * along + sigma_b**2 * (ca.SX.eye(3) - along) + 1e-10 * ca.SX.eye(3)
    K = ca.mtimes(P, ca.inv(P + R))
    arrives = ca.logic_and(pending > 0.5, countdown <= 0)
    p_hat = ca.if_else(arrives, p_hat + ca.mtimes(K, z - p_ping), p_hat)
    P = ca.if_else(arrives, ca.mtimes(ca.SX.eye(3) - K, P), P)
    pending = ca.if_else(arrives, 0, pending)
    # a ping: the fix of the true position, applied when the reply arrives (two-way travel)
    ping = noise[0] > 0.5
    z_new, r_true = _usbl_fix(st, p_true, noise, cfg.usbl_range_error)
    travel = ca.fmax(1, ca.ceil(2 * r_true / SOUND_SPEED / T))
    pending = ca.if_else(ping, 1, pending)
    countdown = ca.if_else(ping, travel, countdown)
    z = ca.if_else(ping, z_new, z)
    p_ping = ca.if_else(ping, p_hat, p_ping)
    # the pose seen, and dead reckoning over the sample
    eta_hat = ca.vertcat(p_hat, attitude + noise[7:10])
    v_ned = ca.mtimes(J1(eta_hat), v_true + noise[4:7])
    speed2 = ca.sumsqr(v_true)
    Q = (T**2 * (cfg.dvl_error**2 + speed2 * cfg.ahrs_error**2) + 1e-12) * ca.SX.eye(3)
    nav_next = ca.vertcat(p_hat + T * v_ned, ca.vec(P + Q), pending, countdown - 1, z, p_ping)
    return ca.Function(
        "navigation_step",
        [x, noise, nav],
        [eta_hat, nav_next, arrives],
        ["x", "noise", "nav"],
        ["eta_hat", "nav_next", "fix"],
    )


def graph_config(cfg: NavigationConfig) -> NavigationConfig:
    """``cfg`` as far as it shapes the estimator's graph (and a prepared shape, app.prepare): the
    noise levels, not the seed."""
    return replace(cfg, seed=0)


def navigation_step(cfg: NavigationConfig, station: NDArray[np.float64], T: float) -> ca.Function:
    """:func:`navigation_step_function` compiled (kept in app.sim.cache). The seed shapes only the noise
    drawn up front (:func:`navigation_noise`), not the graph: runs that differ in it share one library."""
    shaping = graph_config(cfg)
    key = shape_key(("app.sim.navigation", "app.sim.model"), cfg=shaping, station=tuple(map(float, station)), T=T)
    return compiled("navigation_step", lambda: navigation_step_function(shaping, station, T), key)


class Navigation(BufferedBlock):
    """The acoustic navigation block of a composition: its estimator with buffers, its carried state
    (``nav``) and the run's noise drawn up front (``noise``, one row per sample)."""

    STATE = ("nav",)  # no parameters: the noise levels and the station shape the compiled step

    def __init__(
        self, cfg: NavigationConfig, station: NDArray[np.float64], T: float, steps: int, eta0: NDArray[np.float64]
    ) -> None:
        self.station = station
        self.noise = navigation_noise(cfg, steps, T)
        super().__init__(navigation_step(cfg, station, T))
        self.buffer.inputs["nav"][:] = initial_state(eta0)


def latest_fix_times(t: NDArray[np.float64], fix: NDArray[np.float64]) -> NDArray[np.float64]:
    """At each sample of times ``t`` (N,), the time of the latest USBL fix the estimate took (``fix``
    1 at those samples), NaN before the first: a column whose every N-th row still tells each fix."""
    k = np.arange(len(t))
    latest = np.maximum.accumulate(np.where(fix == 1, k, -1)) if len(t) else k
    return np.where(latest >= 0, t[np.maximum(latest, 0)], np.nan)


def expected_fix_error(cfg: NavigationConfig, slant_range: float) -> float:
    """The 1-sigma radius of one USBL fix at ``slant_range`` (m): range and two bearing errors."""
    return slant_range * math.sqrt(cfg.usbl_range_error**2 + 2 * cfg.usbl_bearing_error**2)
