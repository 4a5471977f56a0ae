"""Live frames: one sample of a run as the JSON a websocket client receives.

Built in the worker from the growing :class:`~app.sim.runner.RunLog`, and from a finished job's
time series (the server's replay for a late joiner, the 3D scene's replay); all go through
:func:`make_frame`. The :class:`~app.messages.Frame` type is declared in :mod:`app.messages`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.decimation import spread
from app.messages import Frame
from app.report.files import STATE_NAMES
from app.sim.runner import RunLog


def _num(value: float | None) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


Values = Sequence[float | None] | NDArray[np.float64]  # a vector; None or NaN where unknown


def _vec(values: Values) -> list[float | None]:
    return [_num(v) for v in values]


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
) -> Frame:
    """The frame of one sample; ``error`` is the position error ``||p - p_d||`` (m), NaN as null.

    ``psi_path`` is the heading of the path tangent (rad) and ``tau_cmd`` the commanded force, before
    the actuator limits (``tau`` is the applied one); both are null for a run stored without them.

    ``wall`` is the Unix time at which a live frame was computed (null in a replay from files), so
    a client can measure its lag."""
    p_wanted = _vec(p_d)
    known = [v for v in (*_vec(eta[:3]), *p_wanted) if v is not None]
    error = math.dist(known[:3], known[3:]) if len(known) == 6 else None
    return {
        "type": "frame",
        "t": float(t),
        "eta": _vec(eta),
        "nu": _vec(nu),
        "p_d": p_wanted,
        "psi_path": _num(psi_path),
        "tau": _vec(tau),
        "tau_cmd": _vec(tau_cmd),
        "tau_d": _vec(tau_d),
        "tau_d_hat": _vec(tau_d_hat),
        "w_H": _num(w_H),
        "phase": int(phase),
        "iterations": {"H": _num(iter_H), "S": _num(iter_S)},
        "solve_ms": {"H": _num(solve_ms_H), "S": _num(solve_ms_S)},
        "error": _num(error),
        "wall": wall,
    }


def frame_from_log(log: RunLog, k: int) -> Frame:
    """The live frame of row ``k`` of a (growing) run log."""
    s = log.scalars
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
        )
        for i in range(len(cols["t"]))
    ]


def decimate(frames: Sequence[Frame], limit: int) -> list[Frame]:
    """At most ``limit`` frames evenly spread over ``frames``, the first and the last one kept."""
    return [frames[i] for i in spread(len(frames), limit)]
