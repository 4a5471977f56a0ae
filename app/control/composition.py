"""What a composed controller is to the evaluations of its sample (app.control.staged and
app.control.debug on numbers, app.control.fused as native batches): its components (kinematic
MPCs, blocks with buffers, blocks that run on numbers only), the state they carry as their own
arrays (so the objects hold the loop's state between runs of samples, and a live edit of their
parameter arrays applies from the next sample), the one trace of a sample every evaluation calls
(:meth:`Loop.trace_sample`), and the events they all record alike.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Mapping
from typing import Any, Protocol, runtime_checkable

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.control.algorithm1 import SCALARS, VECTORS, Evaluation, Inputs, Shapes, inputs_layout
from app.control.arithmetic import Value
from app.control.layout import Layout
from app.control.mpc import KinematicMPC
from app.control.subproblems import Chain
from app.messages import Event
from app.sim.compiled import can_compile
from app.sim.navigation import FIX_RESET, REPLY_LOST, Navigation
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


@runtime_checkable
class OnNumbers(Protocol):
    """A component that runs on numbers only (its own state in Python, a solver whose statistics it
    reads): a cut of the traced sample (app.control.staged), called on its inputs' arrays."""

    @property
    def returns(self) -> Mapping[str, int]:
        """The size of each of its outputs, by name."""
        ...

    def __call__(self, *args: Any, **inputs: Any) -> Mapping[str, Any]: ...


class Composed(Protocol):
    """A controller whose sample is a composition of Algorithm 1 (app.control.algorithm1)."""

    name: str
    events: list[Event]
    T: float
    Np: int
    reference: NDArray[np.float64]  # p_d at every sample and Np beyond, (steps + Np + 1, 3)
    chain: Chain  # its kinematic sub-problems (app.control.subproblems)
    mpcs: dict[str, KinematicMPC]  # their problems by name
    blocks: dict[str, Block | OnNumbers]  # its other components by name (observer, fttsmc, smc, ...)

    @property
    def sample(self) -> Sample: ...

    def carried(self) -> dict[str, NDArray[np.float64]]:
        """The state a sample carries to the next, as the components' own arrays (the plant's ``x``
        is added by the loop)."""
        ...

    def before(self, k: int) -> None:
        """What changes at sample ``k`` outside the composition (the ``mpc`` baseline's sample number,
        for its events; the phase bounds switch inside it)."""
        ...


def blocks(controller: Composed) -> dict[str, Block]:
    """The controller's blocks with buffers (those a graph calls), by name."""
    return {name: block for name, block in controller.blocks.items() if not isinstance(block, OnNumbers)}


def shapes(controller: Composed) -> Shapes:
    """What shapes ``controller``'s composition (its graphs are built for these)."""
    return Shapes(
        chain=controller.chain,
        n_u={name: 6 * mpc.Nc for name, mpc in controller.mpcs.items()},
        T=controller.T,
        observer="observer" in controller.blocks,
        navigation="navigation" in controller.blocks,
    )


def carried(controller: Composed, plant: Plant) -> dict[str, NDArray[np.float64]]:
    """The loop's carried state: the plant's, the controller's and its navigation's arrays, by name."""
    navigation = controller.blocks.get("navigation")
    nav = navigation.state if isinstance(navigation, Navigation) else {}
    return {"x": plant.x, **controller.carried(), **nav, **(plant.actuators.state if plant.actuators else {})}


# The events a loop records beside its sub-problems' (app.control.subproblems), kind: meaning
EVENTS = {
    "signal_range_entered": "the vehicle entered the docking station's signal range: the transition to HMPC "
    "started (allocator.trigger = range)",
    "usbl_fix_rejected": "a USBL fix lay beyond the navigation filter's gate (navigation.usbl_gate): multipath, "
    "or an estimate gone wrong; the filter dead reckons on",
    "usbl_reply_lost": "a USBL ping's reply was lost (navigation.usbl_dropout_rate): no fix this time",
    "usbl_filter_reset": "after navigation.usbl_reset_after fixes rejected in a row, the navigation filter took the "
    "next fix as its position (its estimate had gone wrong)",
}


def record_layout(chain: Chain) -> Layout:
    """What a sample leaves in the log (app.control.algorithm1's record), one column each scalar."""
    return Layout({**VECTORS, **dict.fromkeys(SCALARS + chain.flags, 1)})


class Loop:
    """What each evaluation of a composed controller's loop holds (app.control.staged on numbers,
    app.control.fused as native batches): the state the loop carries as one vector (``carry``) laid
    out by name, loaded from the components' arrays and stored back into them around every run of
    samples; the shapes of the composition; the parameter arrays (gains, weights, bounds) its graphs
    read in place (live edits), given by the evaluation."""

    def __init__(self, controller: Composed, plant: Plant, parameters: dict[str, NDArray[np.float64]]) -> None:
        self.controller, self.plant, self.parameters = controller, plant, parameters
        self.state = carried(controller, plant)
        self.layout = Layout({name: a.size for name, a in self.state.items()})
        self.shapes = shapes(controller)
        self.inputs = inputs_layout(controller.Np, self.shapes.navigation)  # what a sample reads besides its state
        self.record = record_layout(controller.chain)
        self.column = {name: part.start for name, part in self.record.parts.items() if part.size == 1}
        self.carry = np.zeros(self.layout.size)
        self.tau_max = np.full(6, math.inf) if plant.tau_max is None else plant.tau_max  # per axis, inf: unlimited
        navigation = controller.blocks.get("navigation")
        self.noise = navigation.noise if isinstance(navigation, Navigation) else None  # (steps, NOISE) or none

    def trace_sample(self, ev: Evaluation, state: dict[str, Value], inputs: Inputs) -> tuple[Value, Value]:
        """The controller's sample evaluated by ``ev`` from ``state`` (the carried vector split by
        :attr:`layout`): ``(carried vector next, record)``, each as one vector (CasADi), the state
        the sample leaves alone carried as it was."""
        nxt, record = self.controller.sample(ev, self.shapes, state, inputs)
        return self.layout.join({**state, **nxt}), self.record.join(record)

    def step_by_step(
        self,
        start: int,
        stop: int,
        log: RunLog,
        inputs: Mapping[str, NDArray[np.float64]],
        sample: Callable[[], tuple[NDArray[np.float64], NDArray[np.float64], Mapping[str, str] | None]],
    ) -> None:
        """Samples ``start .. stop - 1`` into ``log`` and the objects' state, one at a time: the arrays
        ``inputs`` (:attr:`inputs`' parts) filled with each sample's, ``sample()`` evaluates it from
        :attr:`carry` and returns ``(carry_next, record, status)``, the solvers' words where a
        sub-problem failed (None where none did). Stops after a sample whose successor state
        diverged (left in the plant)."""
        ctrl = self.controller
        self.load()
        reference, Np = ctrl.reference.ravel(), ctrl.Np  # p_d(k+1 .. k+Np) is reference[3 (k+1) : 3 (k+1+Np)]
        noise = self.navigation_noise(slice(0, log.t.size))
        records = np.empty((stop - start, self.record.size))
        x = self.carry[self.layout.parts["x"].slice]
        done = start
        try:
            for k in range(start, stop):
                ctrl.before(k)
                inputs["p_ref"][:] = reference[3 * k + 3 : 3 * (k + 1 + Np)]
                inputs["tau_d"][:] = log.tau_d[k]
                inputs["k"][0] = k
                inputs["nav"][:] = noise[k]
                carry_next, record, status = sample()
                records[k - start] = record
                self.carry[:] = carry_next
                done = k + 1
                if status is not None or record[self.column["triggered"]] or record[self.column["usbl_fix"]] < 0:
                    self.record_events(k, record[None, :], status or {})
                if diverged(x):
                    return
        finally:
            self.write(log, start, records[: done - start])
            self.store()

    def load(self) -> None:
        """The carried vector from the components' arrays."""
        for name, array in self.state.items():
            self.carry[self.layout.parts[name].slice] = array

    def store(self, *but: str) -> None:
        """The components' arrays (all ``but`` those named) from the carried vector."""
        for name, array in self.state.items():
            if name not in but:
                array[:] = self.carry[self.layout.parts[name].slice]

    def write(self, log: RunLog, first: int, records: NDArray[np.float64]) -> None:
        """Rows ``first ..`` of ``log`` from ``records`` (:attr:`record`'s columns), one a sample; ``log.n`` after them."""
        parts = self.record.parts.items()
        log.write(
            slice(first, first + len(records)),
            {name: records[:, p.slice].squeeze(axis=1) if p.size == 1 else records[:, p.slice] for name, p in parts},
        )
        log.n = first + len(records)

    def navigation_noise(self, rows: slice) -> NDArray[np.float64]:
        """The navigation's noise of samples ``rows``, one row each (no columns under perfect navigation)."""
        return self.noise[rows] if self.noise is not None else np.zeros((rows.stop - rows.start, 0))

    def record_events(self, first: int, records: NDArray[np.float64], status: Mapping[str, str]) -> None:
        """The events of samples ``first ..`` from their ``records`` (:attr:`record`'s columns): where the range
        trigger fired, where a USBL fix was rejected or its reply lost or the navigation reset to one, and where a sub-problem ran and
        failed (with its solver's ``status``)."""
        ctrl, column = self.controller, self.column
        for j in np.flatnonzero(records[:, column["usbl_fix"]] < 0):  # NaN (perfect navigation) compares false
            k, d2 = first + int(j), records[j, column["usbl_d2"]]
            if records[j, column["usbl_fix"]] == REPLY_LOST:
                ctrl.events.append(Event(k, k * ctrl.T, "usbl_reply_lost", "USBL ping's reply lost (dropout)"))
            else:
                detail = f"USBL fix rejected: squared Mahalanobis distance {d2:.1f} beyond the gate"
                ctrl.events.append(Event(k, k * ctrl.T, "usbl_fix_rejected", detail))
        for j in np.flatnonzero(records[:, column["usbl_fix"]] == FIX_RESET):
            k, d2 = first + int(j), records[j, column["usbl_d2"]]
            detail = (
                f"navigation reset to a USBL fix (squared Mahalanobis distance {d2:.1f}) after fixes rejected in a row"
            )
            ctrl.events.append(Event(k, k * ctrl.T, "usbl_filter_reset", detail))
        for j in np.flatnonzero(records[:, column["triggered"]]):
            k, distance = first + int(j), records[j, column["station_distance"]]
            detail = f"entered the signal range {distance:.3f} m from the docking station; transition starts"
            ctrl.events.append(Event(k, k * ctrl.T, "signal_range_entered", detail))
        chain, solvers = ctrl.chain, {name: mpc.solver_name for name, mpc in ctrl.mpcs.items()}
        failed = records[:, [column[row.ran] for row in chain]] > records[:, [column[row.ok] for row in chain]]
        for j in np.flatnonzero(failed.any(axis=1)):
            k = first + int(j)
            for kind, detail in chain.events(dict(zip(chain.by_name, failed[j], strict=True)), status, solvers):
                ctrl.events.append(Event(k, k * ctrl.T, kind, detail))

    def graph_key(self, kind: str, *shaping: Hashable) -> tuple[Hashable, ...]:
        """The key of this loop's graphs of ``kind`` in the process's cache (app.sim.cache): the
        pieces it calls (they come from the same cache, so their identities, with the sizes, say which
        graph; the entry holds the graphs that call them, so an identity is never reused while it
        lives), the layout, the parameters' sizes, the horizons, and ``shaping``."""
        ctrl = self.controller
        pieces = [mpc.solver.fn for mpc in ctrl.mpcs.values()] + [self.plant.buffer.fn]
        pieces += [block.buffer.fn for block in blocks(ctrl).values()]
        pieces += [self.plant.actuators.buffer.fn] if self.plant.actuators else []
        return (
            kind,
            ctrl.name,
            tuple(hash(f) for f in pieces),
            tuple(self.layout.parts.items()),
            tuple((name, a.size) for name, a in self.parameters.items()),
            tuple((name, mpc.prediction, mpc.Nc, mpc.Np) for name, mpc in ctrl.mpcs.items()),
            tuple(ctrl.blocks),
            ctrl.T,
            can_compile(),
            *shaping,
        )


def plant_blocks(plant: Plant) -> dict[str, Block]:
    """The vehicle's blocks besides its dynamics a composition calls: its actuators, if modelled."""
    return {"actuators": plant.actuators} if plant.actuators else {}


def block_parameters(controller: Composed, plant: Plant) -> dict[str, NDArray[np.float64]]:
    """The parameter arrays of the controller's blocks with buffers and of the plant (its current; its
    actuators' read the same array), by
    ``<block>_<input>``."""
    named: dict[str, Block] = {**blocks(controller), "plant": plant, **plant_blocks(plant)}
    return {f"{name}_{key}": a for name, block in named.items() for key, a in block.parameters.items()}
