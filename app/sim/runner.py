"""The closed loop: a controller and the plant, sample by sample, into preallocated arrays.

The runner knows nothing of which controller it runs (any object with the :class:`Controller`
step interface) nor of who watches it: a callback sees the log as it grows (progress bars, live
frames, cancellation).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from app.messages import RunStatus
from app.sim.plant import Plant

DIVERGENCE_LIMIT = 1e6  # |state| beyond this (m, rad, m/s, rad/s) is a diverged run


@dataclass(slots=True)
class StepInfo:
    """What a controller reports for one sample; NaN where a sub-controller did not run."""

    tau: NDArray[np.float64]  # control force and moment acting over [t_k, t_k + T) (6,)
    tau_d_hat: NDArray[np.float64]  # disturbance estimate (6,)
    nu_r: NDArray[np.float64]  # reference velocity of the dynamics loop (6,)
    w_H: float = np.nan  # HMPC weight of the allocator
    iter_H: float = np.nan
    iter_S: float = np.nan
    solve_ms_H: float = np.nan
    solve_ms_S: float = np.nan
    step_ms: float = np.nan  # wall time of a fused step (app.control.fused), which times no single solve


@dataclass(frozen=True)
class Event:
    """Something a run recorded and recovered from (or stopped on), at sample ``k``."""

    k: int
    t: float
    kind: str
    detail: str


class FusedStepper(Protocol):
    """A controller and its plant advanced together by one call (app.control.fused)."""

    def step(self, k: int, tau_d: NDArray[np.float64]) -> tuple[StepInfo, NDArray[np.float64]]: ...


class Controller(Protocol):
    """The one step interface of every controller: state in, control and its record out."""

    name: str
    events: list[Event]

    def step(self, k: int, x: NDArray[np.float64]) -> StepInfo: ...


@dataclass
class RunLog:
    """Preallocated time series of a run; row k is the state at ``t_k`` and what acted over
    ``[t_k, t_k + T)``. ``n`` rows are filled."""

    t: NDArray[np.float64]
    p_d: NDArray[np.float64]
    tau_d: NDArray[np.float64]
    phase: NDArray[np.int8]
    path_attitude: NDArray[np.float64]  # pitch and heading of the path tangent (N, 2), rad
    x: NDArray[np.float64] = field(init=False)
    tau: NDArray[np.float64] = field(init=False)  # applied to the plant (saturated at vehicle.tau_max)
    tau_cmd: NDArray[np.float64] = field(init=False)  # commanded by the controller
    tau_d_hat: NDArray[np.float64] = field(init=False)
    nu_r: NDArray[np.float64] = field(init=False)
    scalars: dict[str, NDArray[np.float64]] = field(init=False)
    n: int = 0

    SCALARS = ("w_H", "iter_H", "iter_S", "solve_ms_H", "solve_ms_S", "step_ms")

    def __post_init__(self) -> None:
        N = self.t.size
        self.x = np.full((N, 12), np.nan)
        self.tau, self.tau_cmd, self.tau_d_hat, self.nu_r = (np.full((N, 6), np.nan) for _ in range(4))
        self.scalars = {name: np.full(N, np.nan) for name in self.SCALARS}

    def record(self, k: int, x: NDArray[np.float64], info: StepInfo, tau_applied: NDArray[np.float64]) -> None:
        self.x[k] = x
        self.tau[k] = tau_applied
        self.tau_cmd[k] = info.tau
        self.tau_d_hat[k] = info.tau_d_hat
        self.nu_r[k] = info.nu_r
        for name in self.SCALARS:
            self.scalars[name][k] = getattr(info, name)
        self.n = k + 1

    def truncated(self) -> RunLog:
        """A copy holding only the filled rows (for a run that stopped early)."""
        n = self.n
        out = RunLog(
            self.t[:n].copy(),
            self.p_d[:n].copy(),
            self.tau_d[:n].copy(),
            self.phase[:n].copy(),
            self.path_attitude[:n].copy(),
        )
        out.x, out.tau, out.tau_cmd = self.x[:n], self.tau[:n], self.tau_cmd[:n]
        out.tau_d_hat, out.nu_r = self.tau_d_hat[:n], self.nu_r[:n]
        out.scalars = {k: v[:n] for k, v in self.scalars.items()}
        out.n = n
        return out


@dataclass
class LoopOutcome:
    log: RunLog
    status: RunStatus
    reason: str
    wall_time_s: float
    events: list[Event]


Callback = Callable[[RunLog], bool]  # called every few samples; return False to stop the run


def run_closed_loop(
    controller: Controller,
    plant: Plant,
    log: RunLog,
    *,
    callback: Callback | None = None,
    callback_every: int = 10,
    fused: FusedStepper | None = None,
) -> LoopOutcome:
    """Run every sample of ``log``; stop early on divergence, a controller error, or the callback.

    ``fused``, built on ``controller`` and ``plant``, advances both in one call per sample."""
    events: list[Event] = []
    status: RunStatus = "succeeded"
    reason = ""
    steps = log.t.size
    start = time.perf_counter()
    for k in range(steps):
        x = plant.x if fused is None else plant.x.copy()
        try:
            if fused is None:
                info = controller.step(k, x)
                tau = plant.saturate(info.tau)
            else:
                info, tau = fused.step(k, log.tau_d[k])  # the plant too
        except (RuntimeError, ValueError, FloatingPointError) as exc:
            status, reason = "failed", f"controller failed at t = {log.t[k]:.2f} s: {exc}"
            break
        log.record(k, x, info, tau)
        if fused is None:
            plant.step(tau, log.tau_d[k])
        if not np.all(np.abs(plant.x) < DIVERGENCE_LIMIT):  # also catches NaN
            status = "failed"
            reason = f"state diverged (non-finite or beyond {DIVERGENCE_LIMIT:g}) after t = {log.t[k]:.2f} s"
            break
        if callback is not None and (k % callback_every == 0 or k == steps - 1) and not callback(log):
            status, reason = "cancelled", f"stopped at t = {log.t[k]:.2f} s"
            break
    wall = time.perf_counter() - start
    if status != "succeeded":
        events.append(Event(log.n, float(log.t[min(log.n, steps - 1)]), status, reason))
    return LoopOutcome(log, status, reason, wall, controller.events + events)
