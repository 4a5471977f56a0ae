"""A composition of Algorithm 1 (app.control.algorithm1) evaluated on numbers, one component at a
time (``solver.evaluation = debug``): a sample you can step through.

The composition runs as written, on CasADi DM values: each component's compiled sample function
(the same one the compiled stages call) is called on its inputs, each sub-problem's solver in turn
where it runs (reading its solver's statistics, as the step-by-step evaluation does), so a
breakpoint in app/control/algorithm1.py stops in the sample and shows its numbers. It is slow
(hundreds of CasADi calls a sample) and logs the same numbers as app.control.staged
(tests/control/test_debug.py); docs/speed.md says how to use it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.control.algorithm1 import Inputs, Solve
from app.control.arithmetic import Numbers
from app.control.composition import Composed, Loop, OnNumbers, block_parameters
from app.sim.plant import Plant
from app.sim.runner import RunLog


def _numbers(value: Any) -> NDArray[np.float64]:
    """A value of the composition as a flat array (what a solver's or a numbers-only block's input takes)."""
    return np.asarray(value, dtype=float).ravel()


class NumberEvaluation(Numbers):
    """:class:`~app.control.algorithm1.Evaluation` on CasADi DM: the operations of the symbolic one
    (``if_else``, ``fmin``, ``fmax``), each block's function and each solver called on numbers; the
    carried state ``state``, the parameters read in place from the components' arrays."""

    def __init__(self, controller: Composed, plant: Plant, state: dict[str, ca.DM]) -> None:
        self.mpcs, self.chain, self.state = controller.mpcs, controller.chain, state
        self.blocks = {**controller.blocks, "plant": plant}
        self.status: dict[str, str] = {}  # each sub-problem's solver's word at this sample, where it ran
        self.failed = False  # whether a sub-problem ran and failed

    def solve(
        self, name: str, ran: ca.DM, eta: ca.DM, nu_prev: ca.DM, p_ref: ca.DM, nominal: ca.DM, water: ca.DM | None
    ) -> Solve:
        mpc = self.mpcs[name]
        if not float(ran):
            zero = ca.DM(0)
            return Solve(self.zeros(mpc.n_x), self.zeros(mpc.n_x), self.zeros(mpc.n_g), zero, zero, zero, self.zeros(6))
        carried = self.chain.by_name[name].carried(mpc.warm_start)
        for key, buffer in carried.items():
            buffer[:] = _numbers(self.state[key])
        estimated = None if water is None else _numbers(water)  # the navigation's current (None: as configured)
        ok, self.status[name], iterations, solve_ms = mpc.evaluate(
            _numbers(eta), _numbers(nu_prev), _numbers(p_ref), _numbers(nominal), estimated
        )
        self.failed = self.failed or not ok
        x, lam_x, lam_g = (ca.DM(a) for a in mpc.solution)  # copies: the solver reuses its buffers
        return Solve(x, lam_x, lam_g, ca.DM(float(ok)), ca.DM(solve_ms), ca.DM(iterations), x[:6])

    def call(self, name: str, **inputs: ca.DM) -> dict[str, ca.DM]:
        block = self.blocks[name]
        if isinstance(block, OnNumbers):
            out = block(**{key: _numbers(value) for key, value in inputs.items()})
            return {key: ca.DM(_numbers(value)) for key, value in out.items()}
        fn = block.buffer.fn
        given = {**inputs, **{key: ca.DM(_numbers(array)) for key, array in block.parameters.items()}}
        out = fn(**{key: ca.reshape(value, fn.size_in(key)) for key, value in given.items()})
        return {key: ca.vec(value) for key, value in out.items()}

    def where(self, condition: ca.DM, changes: Callable[[], dict[str, ca.DM]]) -> dict[str, ca.DM]:
        return {name: ca.if_else(condition, value, self.state[name]) for name, value in changes().items()}


class Debug(Loop):
    """The composition of ``controller`` and its ``plant`` evaluated on numbers, sample after sample,
    by :class:`NumberEvaluation` (a :class:`~app.sim.runner.Stepper`)."""

    def __init__(self, controller: Composed, plant: Plant) -> None:
        super().__init__(controller, plant, block_parameters(controller, plant))
        self.given = {name: np.zeros(part.size) for name, part in self.inputs.parts.items()}
        self.given["tau_max"][:] = self.tau_max

    def advance(self, start: int, stop: int, log: RunLog) -> None:
        """Samples ``start .. stop - 1`` into ``log`` and the objects' state (:meth:`Loop.step_by_step`)."""
        self.step_by_step(start, stop, log, self.given, self._sample)

    def _sample(self) -> tuple[NDArray[np.float64], NDArray[np.float64], dict[str, str] | None]:
        """The sample of the inputs in :attr:`given` from the carried state: Algorithm 1 on numbers."""
        state = self.layout.split(ca.DM(self.carry))
        ev = NumberEvaluation(self.controller, self.plant, state)
        inputs = Inputs(**{name: ca.DM(array) for name, array in self.given.items()})
        carry_next, record = self.trace_sample(ev, state, inputs)
        return _numbers(carry_next), _numbers(record), ev.status if ev.failed else None
