"""A composition of Algorithm 1 (app.control.algorithm1) evaluated on numbers, sample after sample.

Each component is called through its own buffers (app.sim.buffered) and each solve reads the
solver's own statistics (qpOASES', osqp's and ipopt's status and iterations; daqp's bound test,
app.control.mpc.feasible) and is timed around the solver's call. The state a sample carries lives
in the components' own arrays (plant, warm starts, observer, surface integrals), so the objects
always hold the loop's state, and a live edit of their parameter arrays applies from the next
sample. The baselines with a kinematic MPC (``mpc-smc``) and the PMPC-FTTSMC run this way, the
latter also as native batches (app.control.fused) from the same composition.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.control.algorithm1 import RAN_OK, Inputs, Shapes, Solve, events
from app.control.arithmetic import Numbers, Value
from app.control.mpc import KinematicMPC
from app.messages import Event
from app.sim.navigation import Navigation
from app.sim.plant import Plant
from app.sim.runner import RunLog, diverged

Sample = Callable[[Any, Shapes, Mapping[str, Value], Inputs], tuple[dict[str, Value], dict[str, Value]]]


class Evaluable(Protocol):
    """A sample function called on numbers (a :class:`~app.sim.buffered.BufferedFunction`)."""

    @property
    def fn(self) -> ca.Function: ...

    def __call__(self, *args: Any, **inputs: Any) -> dict[str, Any]: ...


class Block(Protocol):
    """A component's sample function with its buffers and its parameter inputs (read in place)."""

    @property
    def buffer(self) -> Evaluable: ...

    @property
    def parameters(self) -> dict[str, NDArray[np.float64]]: ...


class Composed(Protocol):
    """A controller whose sample is a composition of Algorithm 1 (app.control.algorithm1)."""

    name: str
    events: list[Event]
    T: float
    Np: int
    reference: NDArray[np.float64]  # p_d at every sample and Np beyond, (steps + Np + 1, 3)
    mpcs: dict[str, KinematicMPC]  # its kinematic MPCs by name (algorithm1.SUB_PROBLEMS)
    blocks: dict[str, Block]  # its other components by name (observer, fttsmc, smc)

    @property
    def sample(self) -> Sample: ...

    def carried(self) -> dict[str, NDArray[np.float64]]:
        """The state a sample carries to the next, as the components' own arrays (the plant's ``x``
        is added by the loop)."""
        ...

    def before(self, k: int) -> None:
        """What changes at sample ``k`` outside the composition (a baseline's phase bounds)."""
        ...


_FLAG_PAIRS = tuple(RAN_OK.values())


def shapes(controller: Composed) -> Shapes:
    return Shapes(
        n_u={name: 6 * mpc.Nc for name, mpc in controller.mpcs.items()},
        T=controller.T,
        observer="observer" in controller.blocks,
        navigation="navigation" in controller.blocks,
    )


def carried(controller: Composed, plant: Plant) -> dict[str, NDArray[np.float64]]:
    """The loop's carried state: the plant's, the controller's and its navigation's arrays, by name."""
    navigation = controller.blocks.get("navigation")
    return {"x": plant.x, **controller.carried(), **(navigation.state if isinstance(navigation, Navigation) else {})}


def navigation_noise(controller: Composed, steps: int) -> NDArray[np.float64]:
    """The navigation's noise, one row per sample (``(steps, NOISE)``; no columns under perfect navigation)."""
    navigation = controller.blocks.get("navigation")
    return navigation.noise if isinstance(navigation, Navigation) else np.zeros((steps, 0))


def tau_limit(plant: Plant) -> NDArray[np.float64]:
    """The actuators' limit per axis (inf where unlimited)."""
    return np.full(6, math.inf) if plant.tau_max is None else plant.tau_max


class NumericEvaluation(Numbers):
    """:class:`~app.control.algorithm1.Evaluation` on numbers: the components' buffers."""

    def __init__(self, mpcs: Mapping[str, KinematicMPC], blocks: Mapping[str, Evaluable]) -> None:
        super().__init__()
        self.mpcs, self.blocks = mpcs, blocks
        self.status = dict.fromkeys(mpcs, "")  # each sub-problem's last solver status
        self.failed = False  # whether a sub-problem failed since the loop last cleared it
        self._skipped = {
            name: Solve(self.zeros(mpc.n_x), self.zeros(mpc.n_x), self.zeros(mpc.n_g), False, 0.0, 0.0, self.zeros(6))
            for name, mpc in mpcs.items()
        }
        self._solution = {name: mpc.solution for name, mpc in mpcs.items()}  # each one's output buffers
        self._u0 = {name: mpc.solution[0][:6] for name, mpc in mpcs.items()}  # views of each point

    def solve(self, name: str, ran: Value, eta: Value, nu_prev: Value, p_ref: Value, nominal: Value) -> Solve:
        if not ran:
            return self._skipped[name]
        mpc = self.mpcs[name]
        ok, self.status[name], iterations, solve_ms = mpc.evaluate(eta, nu_prev, p_ref, nominal)
        if not ok:
            self.failed = True
        x, lam_x, lam_g = self._solution[name]
        return Solve(x, lam_x, lam_g, ok, solve_ms, iterations, self._u0[name])

    def call(self, name: str, **inputs: Value) -> dict[str, Value]:
        return self.blocks[name](**inputs)

    def where(self, condition: Value, changes: Callable[[], dict[str, Value]]) -> dict[str, Value]:
        return changes() if condition else {}


def record_trigger(controller: Composed, k: int, distance: float) -> None:
    """The event of the range trigger, fired at sample ``k`` at ``distance`` from the station."""
    detail = f"entered the signal range {distance:.3f} m from the docking station; transition starts"
    controller.events.append(Event(k, k * controller.T, "signal_range_entered", detail))


def record_events(controller: Composed, k: int, failed: list[bool], status: Mapping[str, str]) -> None:
    """The events of sample ``k``, whose sub-problems ``failed`` (in SUB_PROBLEMS order)."""
    backup = controller.mpcs["backup"].solver_name
    for kind, detail in events(failed, status, backup):
        controller.events.append(Event(k, k * controller.T, kind, detail))


class SampleBySample:
    """The composition of ``controller`` and its ``plant`` evaluated on numbers, sample after sample
    (a :class:`~app.sim.runner.Stepper`)."""

    def __init__(self, controller: Composed, plant: Plant) -> None:
        self.controller, self.plant = controller, plant
        blocks = {name: block.buffer for name, block in controller.blocks.items()}
        self.evaluation = NumericEvaluation(controller.mpcs, {**blocks, "plant": plant.buffer})
        self.shapes = shapes(controller)
        self.tau_max = tau_limit(plant)

    def advance(self, start: int, stop: int, log: RunLog) -> None:
        ctrl, ev, shapes, tau_max = self.controller, self.evaluation, self.shapes, self.tau_max
        state, sample, Np = carried(ctrl, self.plant), ctrl.sample, ctrl.Np
        before, write, tau_d = ctrl.before, log.write, log.tau_d
        p_ref = ctrl.reference.ravel()  # p_d(k+1 .. k+Np) is p_ref[3 (k+1) : 3 (k+1+Np)]
        x, noise = state["x"], navigation_noise(ctrl, log.t.size)
        others = [(name, array) for name, array in state.items() if name != "x"]  # the plant's state last
        for k in range(start, stop):
            before(k)
            nxt, record = sample(
                ev, shapes, state, Inputs(p_ref[3 * k + 3 : 3 * (k + 1 + Np)], tau_d[k], float(k), tau_max, noise[k])
            )
            write(k, record)
            log.n = k + 1
            if record["triggered"]:
                record_trigger(ctrl, k, float(record["station_distance"]))
            if ev.failed:
                ev.failed = False
                record_events(ctrl, k, [bool(record[ran]) and not record[ok] for ran, ok in _FLAG_PAIRS], ev.status)
            for name, array in others:
                if (value := nxt.get(name, array)) is not array:
                    array[:] = value
            x[:] = nxt["x"]
            if diverged(x):
                return
