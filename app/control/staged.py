"""A composition of Algorithm 1 (app.control.algorithm1) evaluated on numbers, sample after sample,
in a few native calls per sample.

The composition is traced once on symbols (``Loop.trace_sample``, as the native batch of
app.control.fused) with its solves cut out: each solve, and each block that runs on numbers only
(a baseline's phase bounds, the ``mpc`` baseline's NLP: app.control.composition.OnNumbers),
becomes a :class:`Request`. What the sample computes between two cuts is one compiled CasADi
function, a *stage* (app.sim.compiled), called through buffers bound to the arrays it reads; the
requests run between the stages on numbers, so each solve reads its solver's own statistics
(app.control.subproblems.success_rule) and is timed around the solver's call. A stage ends where
a request needs what one before it returned (a fallback runs only where its predecessor failed);
the last stage is the rest of the sample. Being the native batch's graph, cut, it logs the same
numbers to the bit (tests/control/test_fused.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.control.algorithm1 import Inputs, Solve
from app.control.composition import (
    Composed,
    Loop,
    OnNumbers,
    block_parameters,
)
from app.control.fused import SymbolicEvaluation
from app.control.mpc import KinematicMPC
from app.sim.buffered import BufferedFunction
from app.sim.cache import CACHE
from app.sim.compiled import compiled
from app.sim.plant import Plant
from app.sim.runner import RunLog

_SOLVE_SCALARS = ("ok", "solve_ms", "iterations")  # a solve's outcome beside its point and multipliers


@dataclass
class Request:
    """A cut of the traced sample: sub-problem ``name``'s solve, or numbers-only block ``name``'s call.
    ``inputs``: what it takes, as expressions of the sample; ``outputs``: symbols for what it returns
    (named ``<name>_<output>``)."""

    name: str
    inputs: dict[str, ca.MX]
    outputs: dict[str, ca.MX] = field(default_factory=dict)
    values: dict[str, str] = field(default_factory=dict)  # the array that holds each input's value, by name (trace)


class Tracing(SymbolicEvaluation):
    """:class:`~app.control.algorithm1.Evaluation` on symbols that cuts out the solves and the
    numbers-only blocks, in the order the composition asks for them (:attr:`requests`)."""

    def __init__(self, controller: Composed, plant: Plant, symbols: dict[str, ca.MX], state: dict[str, ca.MX]) -> None:
        super().__init__(controller, plant, symbols, state, None, with_backup=True)
        self.requests: list[Request] = []

    def _request(self, name: str, inputs: dict[str, ca.MX], outputs: dict[str, ca.MX]) -> None:
        if any(request.name == name for request in self.requests):
            raise ValueError(f"{name} is asked for twice in a sample: a cut needs names of its own")
        self.requests.append(Request(name, {key: ca.MX(value) for key, value in inputs.items()}, outputs))

    def solve(
        self, name: str, ran: ca.MX, eta: ca.MX, nu_prev: ca.MX, p_ref: ca.MX, nominal: ca.MX, water: ca.MX | None
    ) -> Solve:
        mpc = self.mpcs[name]
        sizes = {"x": mpc.n_x, "lam_x": mpc.n_x, "lam_g": mpc.n_g, **dict.fromkeys(_SOLVE_SCALARS, 1)}
        out = {key: ca.MX.sym(f"{name}_{key}", size) for key, size in sizes.items()}
        inputs = {"ran": ran, "eta": eta, "nu_prev": nu_prev, "p_ref": p_ref, "nominal": nominal}
        if water is not None:  # the navigation's current for the heading target
            inputs["water"] = water
        self._request(name, inputs, out)
        return Solve(out["x"], out["lam_x"], out["lam_g"], out["ok"], out["solve_ms"], out["iterations"], out["x"][:6])

    def call(self, name: str, **inputs: ca.MX) -> dict[str, ca.MX]:
        block = self.blocks[name]
        if not isinstance(block, OnNumbers):
            return super().call(name, **inputs)
        out = {key: ca.MX.sym(f"{name}_{key}", size) for key, size in block.returns.items()}
        self._request(name, inputs, out)
        return out


def _stages(requests: list[Request]) -> list[list[Request]]:
    """The requests in order, a new group wherever one needs what a request of the group returned."""
    groups: list[list[Request]] = []
    for request in requests:
        returned = [symbol for earlier in groups[-1] for symbol in earlier.outputs.values()] if groups else []
        needs = any(ca.depends_on(expr, symbol) for expr in request.inputs.values() for symbol in returned)
        if not groups or needs:
            groups.append([])
        groups[-1].append(request)
    return groups


@dataclass(frozen=True)
class Trace:
    """A sample cut into stages: each stage's function with the requests that run after it, and the
    last stage's (``(..., values) -> (carry_next, record)``)."""

    stages: list[tuple[ca.Function, list[Request]]]
    last: ca.Function


def trace(ev: Tracing, sample: tuple[ca.MX, ca.MX], fixed: dict[str, ca.MX]) -> Trace:
    """The stages of ``sample`` (its finals as ``(carry_next, record)``) traced by ``ev``, each stage a
    function of ``fixed`` (what every stage reads) and of what the requests before it returned. A
    request input computed by an earlier request is not computed again (each request's
    :attr:`Request.values` names the array that holds each input); what a later stage shares with an
    earlier one it computes again (casadi's graph_substitute mislays the other outputs of a call whose
    output it replaces), which costs the allocator's call, a microsecond or two."""
    computed: list[ca.MX] = []  # the distinct request inputs
    names: list[str] = []  # the names of their values
    returned: list[ca.MX] = []  # what the requests returned
    stages = []
    for group in _stages(ev.requests):
        start = len(computed)
        for request in group:
            for key, expr in request.inputs.items():
                same = next((i for i, done in enumerate(computed) if ca.is_equal(expr, done, 0)), None)
                if same is None:
                    same = len(computed)
                    computed.append(expr)
                    names.append(f"{request.name}_{key}_in")
                request.values[key] = names[same]
        label = "staged_" + "_".join(request.name for request in group)
        stages.append((_function(label, fixed, returned, computed[start:], names[start:]), group))
        returned += [symbol for request in group for symbol in request.outputs.values()]
    return Trace(stages, _function("staged_rest", fixed, returned, list(sample), ["carry_next", "record"]))


def _function(
    name: str, fixed: dict[str, ca.MX], returned: list[ca.MX], outputs: list[ca.MX], names: list[str]
) -> ca.Function:
    """A stage: ``(*fixed, *returned) -> outputs`` (dense), compiled (app.sim.compiled)."""
    inputs = [*fixed, *(symbol.name() for symbol in returned)]
    fn = ca.Function(name, [*fixed.values(), *returned], [ca.densify(e) for e in outputs], inputs, names)
    return compiled(fn)


class _Block:
    """A numbers-only block's request: the block called on its inputs' arrays, what it returns written
    into its outputs'."""

    def __init__(self, request: Request, arrays: dict[str, NDArray[np.float64]], block: OnNumbers) -> None:
        self.block, self.inputs = block, {key: arrays[request.values[key]] for key in request.inputs}
        self.outputs = {key: arrays[symbol.name()] for key, symbol in request.outputs.items()}

    def __call__(self) -> bool:
        returned = self.block(**self.inputs)
        for key, array in self.outputs.items():
            array[:] = returned[key]
        return False


class _Solve:
    """A solve's request: sub-problem ``mpc`` from its warm start in the carried state where its
    ``ran`` holds, its outcome all zero elsewhere; ``status`` its solver's last word."""

    def __init__(
        self,
        request: Request,
        arrays: dict[str, NDArray[np.float64]],
        mpc: KinematicMPC,
        warm: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
    ) -> None:
        self.mpc, self.warm = mpc, warm  # (the solver's warm-start buffer, its part of the carried state)
        given = {key: arrays[request.values[key]] for key in request.inputs}
        self.ran, self.eta, self.nu_prev, self.p_ref, self.nominal = (
            given[key] for key in ("ran", "eta", "nu_prev", "p_ref", "nominal")
        )
        self.water = given.get("water")  # the navigation's current (None: as configured)
        self.ok, self.solve_ms, self.iterations = (arrays[request.outputs[key].name()] for key in _SOLVE_SCALARS)
        self.status = ""

    def __call__(self) -> bool:
        """Whether it ran and failed."""
        if not self.ran[0]:
            self.ok[0] = self.solve_ms[0] = self.iterations[0] = 0.0
            return False
        for buffer, state in self.warm:
            buffer[:] = state
        ok, self.status, self.iterations[0], self.solve_ms[0] = self.mpc.evaluate(
            self.eta, self.nu_prev, self.p_ref, self.nominal, self.water
        )
        self.ok[0] = ok
        return not ok


def _bound(fn: ca.Function, arrays: dict[str, NDArray[np.float64]]) -> BufferedFunction:
    """``fn`` with buffers, each input read from the array of its name in ``arrays`` (in place)."""
    call = BufferedFunction(fn)
    for name in fn.name_in():
        if arrays[name].size:
            call.bind_input(name, arrays[name])
    return call


class Staged(Loop):
    """The composition of ``controller`` and its ``plant`` evaluated on numbers, sample after sample,
    as stages and requests (a :class:`~app.sim.runner.Stepper`)."""

    def __init__(self, controller: Composed, plant: Plant) -> None:
        super().__init__(controller, plant, block_parameters(controller, plant))
        # what every stage reads besides the parameters and the requests' values: the carried state, the inputs
        self.base = {"carry": self.carry, **{name: np.zeros(part.size) for name, part in self.inputs.parts.items()}}
        self.base["tau_max"][:] = self.tau_max
        traced = CACHE.get_or_build(self.graph_key("staged"), self._trace)
        self._bind(traced)

    def _trace(self) -> Trace:
        carry, inputs = ca.MX.sym("carry", self.layout.size), self.inputs.symbols()
        symbols = {name: ca.MX.sym(name, a.size) for name, a in self.parameters.items()}
        state = self.layout.split(carry)
        ev = Tracing(self.controller, self.plant, symbols, state)
        finals = self.trace_sample(ev, state, Inputs(**inputs))
        return trace(ev, finals, {"carry": carry, **inputs, **symbols})

    def _bind(self, traced: Trace) -> None:
        """The stages' buffers bound to the arrays they read, the requests to theirs."""
        ctrl, parts = self.controller, self.layout.parts
        arrays = {**self.base, **self.parameters}
        for _, group in traced.stages:
            for request in group:
                given = {key: np.zeros(symbol.numel()) for key, symbol in request.outputs.items()}
                if request.name in ctrl.mpcs:  # its point and multipliers read by later stages as the solver left them
                    given.update(zip(("x", "lam_x", "lam_g"), ctrl.mpcs[request.name].solution, strict=True))
                arrays.update({request.outputs[key].name(): array for key, array in given.items()})
        self.stages: list[tuple[BufferedFunction, list[Callable[[], bool]]]] = []
        self.solves: dict[str, _Solve] = {}
        for fn, group in traced.stages:
            call = _bound(fn, arrays)
            arrays.update(call.outputs)
            runs: list[Callable[[], bool]] = []
            for request in group:
                block = ctrl.blocks.get(request.name)
                if isinstance(block, OnNumbers):
                    runs.append(_Block(request, arrays, block))
                    continue
                mpc = ctrl.mpcs[request.name]
                carried = ctrl.chain.by_name[request.name].carried(mpc.warm_start)
                warm = [(buffer, self.carry[parts[name].slice]) for name, buffer in carried.items()]
                runs.append(solve := _Solve(request, arrays, mpc, warm))
                self.solves[request.name] = solve
            self.stages.append((call, runs))
        self.last = _bound(traced.last, arrays)

    def advance(self, start: int, stop: int, log: RunLog) -> None:
        """Samples ``start .. stop - 1`` into ``log`` and the objects' state (:meth:`Loop.step_by_step`)."""
        self.step_by_step(start, stop, log, self.base, self._sample)

    def _sample(self) -> tuple[NDArray[np.float64], NDArray[np.float64], dict[str, str] | None]:
        """The sample of the inputs in :attr:`base`: its stages and requests in turn."""
        failed = False
        for call, runs in self.stages:
            call()
            for run in runs:
                failed = run() or failed
        self.last()
        status = {name: solve.status for name, solve in self.solves.items()} if failed else None
        return self.last.outputs["carry_next"], self.last.outputs["record"], status
