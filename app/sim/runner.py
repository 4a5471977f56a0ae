"""The closed loop: a controller and the plant, sample by sample, into preallocated arrays.

The runner knows nothing of which controller it runs (a :class:`Stepper` advances a controller
and its plant over a run of samples: app.control.staged sample by sample, app.control.fused in
native batches) nor of who watches it: a callback sees the log as it grows (progress bars, live
frames, cancellation), and a stepper's batch ends at every callback sample.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from app.messages import Event, RunStatus
from app.sim.actuators import MAX_ACTUATORS
from app.sim.plant import Plant

DIVERGENCE_LIMIT = 1e6  # |state| beyond this (m, rad, m/s, rad/s) is a diverged run


def diverged(x: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Whether the state (the last axis of ``x``) is non-finite or beyond :data:`DIVERGENCE_LIMIT`."""
    inside: NDArray[np.bool_] = np.abs(x).max(axis=-1) < DIVERGENCE_LIMIT  # NaN propagates, compares false
    return ~inside


class Controller(Protocol):
    """What the runner knows of every controller: its name and the events it records."""

    name: str
    events: list[Event]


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
    nu_cmd: NDArray[np.float64] = field(init=False)  # the velocity commanded (Eq. 37's nu_r(k) = nu(k-1) + O(k))
    eta_hat: NDArray[np.float64] = field(init=False)  # the pose the controller saw (the navigation's estimate)
    v_c_hat: NDArray[np.float64] = field(init=False)  # the current the controller saw (NED; the truth if perfect)
    nav_sigma: NDArray[np.float64] = field(init=False)  # the position estimate's 1-sigma per axis (0: perfect)
    tau_c: NDArray[np.float64] = field(init=False)  # the current's effect as a force (app.sim.model.current_effect)
    act_cmd: NDArray[np.float64] = field(init=False)  # each actuator's command (rev/s, rad, N), NaN beyond them
    act: NDArray[np.float64] = field(init=False)  # each actuator's state that acted (app.sim.actuators)
    scalars: dict[str, NDArray[np.float64]] = field(init=False)
    n: int = 0
    actuators: tuple[str, ...] = ()  # the names of act's columns (none: generalized forces)

    # NaN: none; usbl_fix is 1 where the acoustic navigation applied a USBL fix, -1 where its gate rejected
    # one (usbl_d2 its squared Mahalanobis distance), -2 at a ping whose reply was lost (app.sim.navigation)
    SCALARS = (
        "w_H", "iter_H", "iter_S", "solve_ms_H", "solve_ms_S", "step_ms", "station_distance", "usbl_fix", "usbl_d2",
    )  # fmt: skip

    def __post_init__(self) -> None:
        N = self.t.size
        self.x = np.full((N, 12), np.nan)
        self.tau, self.tau_cmd, self.tau_d_hat, self.nu_cmd, self.eta_hat = (np.full((N, 6), np.nan) for _ in range(5))
        self.tau_c = np.full((N, 6), np.nan)  # filled after the run (app.simulate); NaN in still water
        self.v_c_hat, self.nav_sigma = np.full((N, 3), np.nan), np.full((N, 3), np.nan)
        self.act_cmd, self.act = np.full((N, MAX_ACTUATORS), np.nan), np.full((N, MAX_ACTUATORS), np.nan)
        self.scalars = {name: np.full(N, np.nan) for name in self.SCALARS}

    VECTORS = ("x", "tau", "tau_cmd", "tau_d_hat", "nu_cmd", "eta_hat", "v_c_hat", "nav_sigma", "act_cmd", "act")

    def write(self, rows: int | slice, values: Mapping[str, Any]) -> None:
        """Rows ``rows`` of every series from ``values`` by name (the scalars it holds, the phase the
        sample ran in if it says; others ignored)."""
        if isinstance(rows, int):
            rows = slice(rows, rows + 1)  # a sample's values may be arrays of one
        for name in self.VECTORS:
            getattr(self, name)[rows] = values[name]
        if "phase" in values:
            self.phase[rows] = values["phase"]
        for name, series in self.scalars.items():
            if name in values:
                series[rows] = values[name]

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
        for name in ("tau_d_hat", "nu_cmd", "eta_hat", "tau_c", "v_c_hat", "nav_sigma", "act_cmd", "act"):
            setattr(out, name, getattr(self, name)[:n])
        out.actuators = self.actuators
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


class Stepper(Protocol):
    """Advances a controller and its plant over samples ``start .. stop - 1``, filling their rows of
    the log; it stops after a sample whose successor state diverged (left in the plant), and on a
    controller error raises with ``log.n`` at the sample that failed."""

    def advance(self, start: int, stop: int, log: RunLog) -> None: ...


Callback = Callable[[RunLog], bool]  # called every few samples; return False to stop the run


def _callback_samples(steps: int, every: int | None, stops: Sequence[int]) -> list[int]:
    """The samples after which the callback runs: every ``every``-th (none if None), the one before
    each of ``stops``, and the last."""
    periodic = range(0, steps, every) if every else range(0)
    return sorted({*periodic, *(k - 1 for k in stops if 0 < k < steps), steps - 1})


def run_closed_loop(
    controller: Controller,
    plant: Plant,
    log: RunLog,
    *,
    callback: Callback | None = None,
    callback_every: int | None = 10,
    stops: Sequence[int] = (),
    stepper: Stepper,
) -> LoopOutcome:
    """Run every sample of ``log``; stop early on divergence, a controller error, or the callback.

    The callback runs every ``callback_every`` samples (None: only at ``stops`` and the end) and
    exactly before each sample of ``stops`` (where an edit of the run's schedule applies).
    ``stepper``, built on ``controller`` and ``plant``, advances both from one callback sample to
    the next, so its batches end there."""
    events: list[Event] = []
    status: RunStatus = "succeeded"
    reason = ""
    steps = log.t.size
    start = time.perf_counter()
    ends = _callback_samples(steps, callback_every, stops) if callback is not None else [steps - 1]
    for end in ends:
        try:
            stepper.advance(log.n, end + 1, log)
        except (RuntimeError, ValueError, FloatingPointError) as exc:
            status, reason = "failed", f"controller failed at t = {log.t[log.n]:.2f} s: {exc}"
            break
        if diverged(plant.x):
            status = "failed"
            reason = f"state diverged (non-finite or beyond {DIVERGENCE_LIMIT:g}) after t = {log.t[log.n - 1]:.2f} s"
            break
        if callback is not None and not callback(log):
            status, reason = "cancelled", f"stopped at t = {log.t[log.n - 1]:.2f} s"
            break
    wall = time.perf_counter() - start
    if status != "succeeded":
        events.append(Event(log.n, float(log.t[min(log.n, steps - 1)]), status, reason))
    return LoopOutcome(log, status, reason, wall, controller.events + events)
