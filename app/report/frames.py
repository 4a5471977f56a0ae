"""Live frames: one sample of a run as the JSON a websocket client receives.

Built in the worker from the growing :class:`~app.sim.runner.RunLog`, and from a finished job's
time series (the server's replay for a late joiner, the 3D scene's replay); all go through
:func:`make_frame`. The :class:`~app.messages.Frame` type is declared in :mod:`app.messages`.

A live frame stands for every sample since the previous one (a 100 Hz run streamed at 25 Hz skips
three in four): its ``tau_min``/``tau_max`` are the least and greatest applied force over them, so a
live chart draws the force's envelope (its per-sample chattering) and not a zigzag through samples.
"""

from __future__ import annotations

import math
import time
import weakref
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.decimation import spread
from app.messages import Frame
from app.report.files import STATE_NAMES
from app.sim.actuators import LIMITS
from app.sim.runner import RunLog


def _num(value: float | None) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


Values = Sequence[float | None] | NDArray[np.float64]  # a vector; None or NaN where unknown


def _vec(values: Values) -> list[float | None]:
    return [v if math.isfinite(v) else None for v in np.asarray(values, dtype=np.float64).tolist()]


def make_frame(
    t: float,
    eta: Values,
    nu: Values,
    p_d: Values,
    psi_path: float | None,
    tau: Values,
    tau_cmd: Values,
    tau_d: Values,
    tau_d_hat: Values,
    w_H: float | None,
    phase: int,
    iter_H: float | None,
    iter_S: float | None,
    solve_ms_H: float | None,
    solve_ms_S: float | None,
    wall: float | None = None,
    tau_min: Values | None = None,
    tau_max: Values | None = None,
    eta_hat: Values | None = None,
    act: Mapping[str, float | None] | None = None,
) -> Frame:
    """The frame of one sample; ``error`` is the position error ``||p - p_d||`` (m), NaN as null.

    ``psi_path`` is the heading of the path tangent (rad) and ``tau_cmd`` the commanded force, before
    the actuator limits (``tau`` is the applied one); both are null for a run stored without them.

    ``wall`` is the Unix time at which a live frame was computed (null in a replay from files), so
    a client can measure its lag. ``tau_min``/``tau_max`` bound ``tau`` over the samples the frame
    stands for (``tau`` itself when it stands for one). ``eta_hat`` is the pose the controller saw (the
    navigation's estimate; null for a run stored without it). ``act`` is each actuator's state by name
    (vehicle.actuation; empty under generalized forces), sent with its limit."""
    p_wanted = _vec(p_d)
    known = [v for v in (*_vec(eta[:3]), *p_wanted) if v is not None]
    error = math.dist(known[:3], known[3:]) if len(known) == 6 else None
    return {
        "type": "frame",
        "t": float(t),
        "eta": _vec(eta),
        "eta_hat": _vec([None] * 6 if eta_hat is None else eta_hat),
        "nu": _vec(nu),
        "p_d": p_wanted,
        "psi_path": _num(psi_path),
        "tau": _vec(tau),
        "tau_min": _vec(tau if tau_min is None else tau_min),
        "tau_max": _vec(tau if tau_max is None else tau_max),
        "tau_cmd": _vec(tau_cmd),
        "tau_d": _vec(tau_d),
        "tau_d_hat": _vec(tau_d_hat),
        "w_H": _num(w_H),
        "phase": int(phase),
        "iterations": {"H": _num(iter_H), "S": _num(iter_S)},
        "solve_ms": {"H": _num(solve_ms_H), "S": _num(solve_ms_S)},
        "error": _num(error),
        "act": {name: _num(value) for name, value in (act or {}).items()},
        "act_limits": {name: LIMITS[name] for name in act or {}},
        "wall": wall,
    }


_FRAMED: dict[int, tuple[weakref.ref[RunLog], int]] = {}  # id(log) -> (the log, row of its last frame)


def _rows_since_last_frame(log: RunLog, k: int) -> slice:
    """The rows the frame of row ``k`` stands for: those after the previous frame of ``log`` (row k
    alone for the first), remembered for the log's lifetime."""
    key = id(log)
    known = _FRAMED.get(key)
    last = known[1] if known is not None and known[0]() is log and known[1] < k else k - 1
    _FRAMED[key] = (weakref.ref(log, lambda _: _FRAMED.pop(key, None)), k)
    return slice(last + 1, k + 1)


def frame_from_log(log: RunLog, k: int) -> Frame:
    """The live frame of row ``k`` of a (growing) run log, with the force's envelope over the rows
    since the previous frame of this log."""
    s = log.scalars
    span = log.tau[_rows_since_last_frame(log, k)]
    known = bool(np.isfinite(span).all())  # else the frame's own force stands for its envelope
    return make_frame(
        log.t[k],
        log.x[k, :6],
        log.x[k, 6:],
        log.p_d[k],
        log.path_attitude[k, 1],
        log.tau[k],
        log.tau_cmd[k],
        log.tau_d[k],
        log.tau_d_hat[k],
        s["w_H"][k],
        log.phase[k],
        s["iter_H"][k],
        s["iter_S"][k],
        s["solve_ms_H"][k],
        s["solve_ms_S"][k],
        time.time(),
        span.min(axis=0) if known else None,
        span.max(axis=0) if known else None,
        log.eta_hat[k],
        dict(zip(log.actuators, log.act[k].tolist(), strict=False)),
    )


def frames_from_columns(cols: Mapping[str, Sequence[Any]]) -> list[Frame]:
    """One frame per row of a stored time series: its columns by name (those of
    :func:`app.report.writer.timeseries_columns`; NaN or None where a value is missing)."""

    def row(names: Sequence[str], i: int) -> list[Any]:
        return [cols[name][i] for name in names]

    eta, nu = STATE_NAMES[:6], STATE_NAMES[6:]
    tau = [f"tau_{j}" for j in range(1, 7)]
    tau_cmd = [f"tau_cmd_{j}" for j in range(1, 7)]
    tau_d = [f"tau_d_{j}" for j in range(1, 7)]
    tau_d_hat = [f"tau_d_hat_{j}" for j in range(1, 7)]
    eta_hat = [f"eta_hat_{j}" for j in range(1, 7)]
    act = [name.removeprefix("act_") for name in cols if name.startswith("act_") and not name.startswith("act_cmd_")]
    return [
        make_frame(
            cols["t"][i],
            row(eta, i),
            row(nu, i),
            row(("x_d", "y_d", "z_d"), i),
            cols["psi_path"][i] if "psi_path" in cols else None,
            row(tau, i),
            row(tau_cmd, i) if tau_cmd[0] in cols else [None] * 6,
            row(tau_d, i),
            row(tau_d_hat, i),
            cols["w_H"][i],
            cols["phase"][i],
            cols["iter_H"][i],
            cols["iter_S"][i],
            cols["solve_ms_H"][i] if "solve_ms_H" in cols else None,
            cols["solve_ms_S"][i] if "solve_ms_S" in cols else None,
            eta_hat=row(eta_hat, i) if eta_hat[0] in cols else None,
            act={name: cols[f"act_{name}"][i] for name in act},
        )
        for i in range(len(cols["t"]))
    ]


def decimate(frames: Sequence[Frame], limit: int) -> list[Frame]:
    """At most ``limit`` frames evenly spread over ``frames``, the first and the last one kept."""
    return [frames[i] for i in spread(len(frames), limit)]
