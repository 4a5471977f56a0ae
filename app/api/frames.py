"""Live frames: one sample of a run as the JSON a websocket client receives.

Built in the worker from the growing :class:`~app.sim.runner.RunLog`, and on the server from a
finished job's time series (the replay for a late joiner); both go through :func:`make_frame`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import pyarrow as pa

from app.report.writer import STATE_NAMES
from app.sim.runner import RunLog

Frame = dict[str, Any]


def _num(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _vec(values: Sequence[float]) -> list[float | None]:
    return [_num(v) for v in values]


def make_frame(
    t: float,
    eta: Sequence[float],
    nu: Sequence[float],
    p_d: Sequence[float],
    tau: Sequence[float],
    tau_d_hat: Sequence[float],
    w_H: float,
    phase: int,
    iter_H: float,
    iter_S: float,
    wall: float | None = None,
) -> Frame:
    """The frame of one sample; ``error`` is the position error ``||p - p_d||`` (m), NaN as null.

    ``wall`` is the Unix time at which a live frame was computed (null in a replay from files), so
    a client can measure its lag."""
    error = math.dist([float(v) for v in eta[:3]], [float(v) for v in p_d])
    return {
        "type": "frame",
        "t": _num(t),
        "eta": _vec(eta),
        "nu": _vec(nu),
        "p_d": _vec(p_d),
        "tau": _vec(tau),
        "tau_d_hat": _vec(tau_d_hat),
        "w_H": _num(w_H),
        "phase": int(phase),
        "iterations": {"H": _num(iter_H), "S": _num(iter_S)},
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
        log.tau[k],
        log.tau_d_hat[k],
        s["w_H"][k],
        log.phase[k],
        s["iter_H"][k],
        s["iter_S"][k],
        time.time(),
    )


def frames_from_table(table: pa.Table) -> list[Frame]:
    """One frame per row of a stored time series (columns of :func:`app.report.writer.timeseries_columns`)."""
    cols = {name: table.column(name).to_pylist() for name in table.column_names}

    def row(names: Sequence[str], i: int) -> list[float]:
        return [cols[name][i] for name in names]

    eta, nu = STATE_NAMES[:6], STATE_NAMES[6:]
    tau = [f"tau_{j}" for j in range(1, 7)]
    tau_d_hat = [f"tau_d_hat_{j}" for j in range(1, 7)]
    return [
        make_frame(
            cols["t"][i],
            row(eta, i),
            row(nu, i),
            row(("x_d", "y_d", "z_d"), i),
            row(tau, i),
            row(tau_d_hat, i),
            cols["w_H"][i],
            cols["phase"][i],
            cols["iter_H"][i],
            cols["iter_S"][i],
        )
        for i in range(table.num_rows)
    ]


def decimate(frames: Sequence[Frame], limit: int) -> list[Frame]:
    """At most ``limit`` frames evenly spread over ``frames``, the last one always kept."""
    n = len(frames)
    if limit <= 0:
        return []
    if n <= limit:
        return list(frames)
    stride = math.ceil(n / limit)
    picked = list(frames[::stride])
    if picked[-1] is not frames[-1]:
        picked[-1] = frames[-1]
    return picked
