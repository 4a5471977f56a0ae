"""The measures every run reports (SPEC section 7)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.config.schema import AttitudeBounds, RunConfig
from app.messages import Event
from app.sim.actuators import ACTUATIONS
from app.sim.dock import docking_measures
from app.sim.phases import Phase, transition_start
from app.sim.runner import RunLog

ERROR_LEVELS_M = (0.5, 0.2, 0.1)  # reported: the time after which the error stays below each
VIOLATION_TOLERANCE = 1e-6  # rad: excess below this is solver tolerance, not a violation
OBSERVER_BAND = 0.1  # observer has converged once its error stays within 10 % of the amplitude


def position_error(log: RunLog) -> NDArray[np.float64]:
    """Overall tracking error ``||p - p_d||`` per sample (m)."""
    error: NDArray[np.float64] = np.linalg.norm(log.x[: log.n, :3] - log.p_d[: log.n], axis=1)
    return error


def settle_index(error: NDArray[np.float64], band: float) -> int | None:
    """First sample after which ``error`` stays within ``band``; None if it never does."""
    outside = np.flatnonzero(error > band)
    if outside.size == 0:
        return 0
    first_inside = outside[-1] + 1
    return int(first_inside) if first_inside < error.size else None


def _summary(values: NDArray[np.float64]) -> dict[str, float | None]:
    v = values[np.isfinite(values)]
    if v.size == 0:
        return {"count": 0, "mean": None, "p50": None, "p99": None, "max": None, "total": None}
    return {
        "count": int(v.size),
        "mean": float(v.mean()),
        "p50": float(np.percentile(v, 50)),
        "p99": float(np.percentile(v, 99)),
        "max": float(v.max()),
        "total": float(v.sum()),
    }


def _excess(angle: NDArray[np.float64], lo: float, hi: float) -> NDArray[np.float64]:
    return np.maximum(0.0, np.maximum(angle - hi, lo - angle))


def phase_violations(log: RunLog, cfg: RunConfig) -> dict[str, dict[str, float]]:
    """Attitude bound excess per phase. Search is measured against the search bounds; transition
    and docking against the docking bounds (those HMPC takes over with)."""
    bounds: dict[Phase, AttitudeBounds] = {
        Phase.SEARCH: cfg.constraints.search,
        Phase.TRANSITION: cfg.constraints.docking,
        Phase.DOCKING: cfg.constraints.docking,
    }
    out = {}
    roll, pitch, phase = log.x[: log.n, 3], log.x[: log.n, 4], log.phase[: log.n]
    for ph, b in bounds.items():
        mask = phase == ph
        roll_x = _excess(roll[mask], b.roll_min, b.roll_max)
        pitch_x = _excess(pitch[mask], b.pitch_min, b.pitch_max)
        violating = (roll_x > VIOLATION_TOLERANCE) | (pitch_x > VIOLATION_TOLERANCE)
        out[ph.name.lower()] = {
            "samples": int(mask.sum()),
            "max_roll_excess_rad": float(roll_x.max()) if roll_x.size else 0.0,
            "max_pitch_excess_rad": float(pitch_x.max()) if pitch_x.size else 0.0,
            "time_in_violation_s": float(violating.sum() * cfg.T),
        }
    return out


def observer_measures(log: RunLog, cfg: RunConfig) -> dict[str, Any]:
    """RMS estimation error per axis after ``metrics.observer_after`` and time to converge, against what
    the observer estimates: the disturbance and the current's effect (``tau_d + tau_c``; none in still water)."""
    n = log.n
    err = log.tau_d_hat[:n] - (log.tau_d[:n] + np.nan_to_num(log.tau_c[:n]))
    if not np.all(np.isfinite(err)):
        return {"observer_rms_error": None, "observer_convergence_time_s": None}
    after = log.t[:n] >= cfg.metrics.observer_after
    rms = np.sqrt(np.mean(err[after] ** 2, axis=0)) if after.any() else np.full(6, np.nan)
    bands = np.maximum(OBSERVER_BAND * np.asarray(cfg.disturbance.amplitude), 1e-3)
    conv = []
    for i in range(6):
        idx = settle_index(np.abs(err[:, i]), bands[i])
        conv.append(float(log.t[idx]) if idx is not None else None)
    return {"observer_rms_error": [float(v) for v in rms], "observer_convergence_time_s": conv}


def achieved_transition(log: RunLog) -> float | None:
    """Seconds from the first sample with ``w_H > 0`` to the first with ``w_H = 1``."""
    w = log.scalars["w_H"][: log.n]
    started = np.flatnonzero(w > 0.0)
    done = np.flatnonzero(w >= 1.0)
    if started.size == 0 or done.size == 0:
        return None
    return float(log.t[done[0]] - log.t[started[0]])


def force_measures(log: RunLog, cfg: RunConfig) -> dict[str, Any]:
    """Peak applied and commanded |tau| per axis, and, with ``vehicle.tau_max``, the fraction of
    samples in which each axis was saturated (the command beyond the limit)."""
    n = log.n
    if not n:
        return {"tau_peak": None, "tau_cmd_peak": None, "saturation_fraction": None}
    tau, tau_cmd = np.abs(log.tau[:n]), np.abs(log.tau_cmd[:n])
    saturated = None
    if cfg.vehicle.tau_max is not None:
        beyond = tau_cmd > np.asarray(cfg.vehicle.tau_max) * (1 + 1e-12)
        saturated = [float(v) for v in beyond.mean(axis=0)]
    return {
        "tau_peak": [float(v) for v in tau.max(axis=0)],
        "tau_cmd_peak": [float(v) for v in tau_cmd.max(axis=0)],
        "saturation_fraction": saturated,
    }


def actuator_measures(log: RunLog, cfg: RunConfig) -> dict[str, Any]:
    """Under ``vehicle.actuation`` (app.sim.actuators), per actuator: the share of samples its command
    is at its limit (revolutions, angle, thrust), the share of samples a fin moved at its rate limit,
    the peak of its state, and its limit; None under generalized forces."""
    n, actuation = log.n, ACTUATIONS.get(cfg.vehicle.actuation)
    if actuation is None or not n:
        return {"actuator_at_limit": None, "fin_at_rate_limit": None, "actuator_peak": None, "actuator_limits": None}
    names, k = actuation.names, actuation.n
    at_limit = np.abs(log.act_cmd[:n, :k]) >= actuation.limits * (1 - 1e-9)
    moved = np.abs(np.diff(log.act[:n, list(actuation.fin_states)], axis=0, prepend=0.0))  # from rest
    rate_limited = moved >= actuation.fin_rate * cfg.T * (1 - 1e-9)
    return {
        "actuator_at_limit": {name: float(v) for name, v in zip(names, at_limit.mean(axis=0), strict=True)},
        "fin_at_rate_limit": {f.name: float(v) for f, v in zip(actuation.fins, rate_limited.mean(axis=0), strict=True)},
        "actuator_peak": {name: float(v) for name, v in zip(names, np.abs(log.act[:n, :k]).max(axis=0), strict=True)},
        "actuator_limits": {name: float(v) for name, v in zip(names, actuation.limits, strict=True)},
    }


def motion_measures(log: RunLog, cfg: RunConfig, error: NDArray[np.float64]) -> dict[str, Any]:
    """How the vehicle moves after ``metrics.motion_after``: the error RMS, peak |sway| and |heave|,
    median surge (negative: it runs backwards), and the yaw travelled over the whole run."""
    n = log.n
    after = log.t[:n] >= cfg.metrics.motion_after
    nu = log.x[:n, 6:]
    if not after.any():
        return {
            "rms_error_after_m": None,
            "max_sway_after_mps": None,
            "max_heave_after_mps": None,
            "median_surge_after_mps": None,
            "yaw_travel_rad": None,
        }
    return {
        "rms_error_after_m": float(np.sqrt(np.mean(error[after] ** 2))),
        "max_sway_after_mps": float(np.abs(nu[after, 1]).max()),
        "max_heave_after_mps": float(np.abs(nu[after, 2]).max()),
        "median_surge_after_mps": float(np.median(nu[after, 0])),
        "yaw_travel_rad": float(np.abs(np.diff(log.x[:n, 5])).sum()),
    }


def smoothness_measures(log: RunLog, cfg: RunConfig) -> dict[str, Any]:
    """How rough the applied force is, beside ``chattering_N`` (its total variation): the total
    variation per axis, over the run and per phase (a sample's change counted in the phase it ends
    in), and per axis the force's power above ``metrics.thruster_bandwidth_hz`` (N^2, N^2 m^2: its
    mean square above the cut-off, by Parseval over the run's spectrum), with the root of their sum."""
    n = log.n
    tau = log.tau[:n]
    steps = np.abs(np.diff(tau, axis=0))
    ends_in = log.phase[1:n]
    by_phase = {phase.name.lower(): [float(v) for v in steps[ends_in == phase].sum(axis=0)] for phase in Phase}
    power = np.zeros(6)
    if n > 1:
        bins = np.fft.rfft(tau - tau.mean(axis=0), axis=0)
        spectrum = bins.real**2 + bins.imag**2  # |bin|^2 in products and sums: np.abs of a complex is CPU-dispatched
        one_sided = np.full(spectrum.shape[0], 2.0)
        one_sided[0] = 1.0
        if n % 2 == 0:
            one_sided[-1] = 1.0  # the Nyquist bin has no mirror
        above = np.fft.rfftfreq(n, cfg.T) > cfg.metrics.thruster_bandwidth_hz
        power = (one_sided[above, None] * spectrum[above]).sum(axis=0) / n**2
    return {
        "variation_N": [float(v) for v in steps.sum(axis=0)],
        "variation_by_phase_N": by_phase,
        "high_band_power": [float(v) for v in power],
        "high_band_rms_N": float(np.sqrt(power.sum())),
    }


def compute_metrics(log: RunLog, cfg: RunConfig, events: list[Event]) -> dict[str, Any]:
    n = log.n
    error = position_error(log)
    band = max(cfg.metrics.settle_fraction * error[0], cfg.metrics.settle_floor) if n else math.nan
    settled = settle_index(error, band) if n else None
    after = error[settled:] if settled is not None else np.empty(0)
    tau = log.tau[:n]
    return {
        "settling_band_m": float(band),
        "settling_time_s": float(log.t[settled]) if settled is not None else None,
        "rms_error_after_settling_m": float(np.sqrt(np.mean(after**2))) if after.size else None,
        "max_error_after_settling_m": float(after.max()) if after.size else None,
        "final_error_m": float(error[-1]) if n else None,
        "error_stays_below_s": {
            f"{level:g}": (float(log.t[i]) if (i := settle_index(error, level)) is not None else None)
            for level in ERROR_LEVELS_M
        },
        "phases": phase_violations(log, cfg),
        "iterations": {"H": _summary(log.scalars["iter_H"][:n]), "S": _summary(log.scalars["iter_S"][:n])},
        "solve_time_ms": {"H": _summary(log.scalars["solve_ms_H"][:n]), "S": _summary(log.scalars["solve_ms_S"][:n])},
        "step_time_ms": _summary(log.scalars["step_ms"][:n]),  # the fused step's (solver.fused)
        **observer_measures(log, cfg),
        **motion_measures(log, cfg, error),
        **force_measures(log, cfg),
        **actuator_measures(log, cfg),
        "prescribed_transition_s": cfg.prescribed_transition_s,
        "transition_duration_s": achieved_transition(log),
        "k_T1_used": transition_start(log.phase[:n]),  # the transition's start as run (the range trigger's)
        **docking_measures(log.t[:n], log.x[:n], cfg),
        "infeasible_events": sum(e.kind == "hmpc_infeasible" for e in events),
        "control_effort_Ns": float(np.sum(np.linalg.norm(tau, axis=1)) * cfg.T),
        "chattering_N": float(np.abs(np.diff(tau, axis=0)).sum()) if n > 1 else 0.0,
        "smoothness": smoothness_measures(log, cfg),
        "samples": int(n),
    }
