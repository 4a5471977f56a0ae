"""The closed loop of a composed controller as one native call per batch of samples (``solver.fused``,
daqp only).

The sample is Algorithm 1 (app.control.algorithm1) traced on symbols (``Loop.trace_sample``) around
the same compiled pieces and QP solvers as the step-by-step evaluation (app.control.staged);
sub-problems that do not run are skipped (``Function.conditional``). Warm starts (Remark 6) and
every other state travel in one carried vector; gains, weights and bounds are read in place from
the components' arrays, so a live edit applies from the next batch (the runner ends a batch at
every callback sample).

:data:`BATCH` samples are chained in one function, generated as C with daqp and linked against the
pieces' libraries (app.sim.compiled). The backup sub-problem's solver (qpOASES) cannot be
generated: the native batch reports a sample that needs it, and the batch is run again sample by
sample in CasADi's virtual machine with the whole chain (also the path without a C compiler).
Each solve is timed inside the graph (app.sim.clock; NaN where nothing can be compiled); its
success is daqp's bound test on every solver here (app.control.subproblems.success_rule), so a
backup solve could part from the step-by-step one where qpOASES' own status disagrees (none in
the tests). tests/control/test_fused.py holds the two evaluations to the bit, live edits included.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.control.algorithm1 import Inputs, Solve
from app.control.arithmetic import Symbols
from app.control.composition import (
    Composed,
    Loop,
    OnNumbers,
    block_parameters,
)
from app.control.mpc import KinematicMPC, feasible
from app.sim.buffered import BufferedFunction
from app.sim.cache import CACHE
from app.sim.clock import native_clock
from app.sim.compiled import compiled
from app.sim.plant import Plant
from app.sim.runner import RunLog, diverged

BATCH = 25  # samples per native call at most (a batch also ends at every callback sample)
MPC_ARRAYS = ("p", "lbx", "ubx", "lbg", "ubg")  # a kinematic MPC's parameter and bound arrays
# The generated code checks its solvers' memory out of static pools without a lock: one native
# batch at a time per process (a Dask worker runs jobs in threads).
_NATIVE = threading.Lock()


class SymbolicEvaluation(Symbols):
    """:class:`~app.control.algorithm1.Evaluation` on symbols: the sub-problems' solvers and the
    components' functions called in one graph, their parameters read from ``symbols`` (by
    ``<component>_<input>``), the warm starts from ``state``; each solve timed by ``clock``
    (app.sim.clock; NaN without one). ``with_backup=False`` leaves out the second QP solver of the
    fallback chain (qpOASES, which cannot be generated): a sample that needs it is flagged
    ``b_ran`` and run again with it."""

    def __init__(
        self,
        controller: Composed,
        plant: Plant,
        symbols: dict[str, ca.MX],
        state: dict[str, ca.MX],
        clock: ca.Function | None,
        with_backup: bool,
    ) -> None:
        self.mpcs, self.chain = controller.mpcs, controller.chain
        self.blocks = {**controller.blocks, "plant": plant}
        self.symbols, self.state, self.clock, self.with_backup = symbols, state, clock, with_backup

    def solve(self, name: str, ran: ca.MX, eta: ca.MX, nu_prev: ca.MX, p_ref: ca.MX, nominal: ca.MX) -> Solve:
        mpc, row = self.mpcs[name], self.chain.by_name[name]
        if row.role == "backup" and not self.with_backup:
            zero = ca.MX(0)
            return Solve(self.zeros(mpc.n_x), self.zeros(mpc.n_x), self.zeros(mpc.n_g), zero, zero, zero, self.zeros(6))
        block = ca.Function.conditional(f"{name}_if", _solve_block(mpc, f"{name}_block", self.clock))
        warm = [self.state[key] for key in row.warm]
        arrays = [self.symbols[f"{name}_{key}"] for key in MPC_ARRAYS]
        x, lam_x, lam_g, ok, solve_ms, iterations = block(ran, eta, nu_prev, p_ref, nominal, *arrays, *warm)
        return Solve(x, lam_x, lam_g, ok, solve_ms, iterations, x[:6])

    def where(self, condition: ca.MX, changes: Callable[[], dict[str, ca.MX]]) -> dict[str, ca.MX]:
        return {name: ca.if_else(condition, value, self.state[name]) for name, value in changes().items()}

    def call(self, name: str, **inputs: ca.MX) -> dict[str, ca.MX]:
        block = self.blocks[name]
        if isinstance(block, OnNumbers):
            raise TypeError(f"{name} runs on numbers only: a controller with it runs step by step")
        fn = block.buffer.fn
        inputs.update({key: self.symbols[f"{name}_{key}"] for key in block.parameters})
        out = fn(**{key: ca.reshape(value, fn.size_in(key)) for key, value in inputs.items()})
        return {key: ca.vec(value) for key, value in out.items()}


def _solve_block(mpc: KinematicMPC, label: str, clock: ca.Function | None) -> ca.Function:
    """``(eta, nu_prev, p_ref, nominal, p, lbx, ubx, lbg, ubg, x0, lam_x0, lam_g0) -> (x, lam_x, lam_g,
    ok, solve_ms, iterations)``: one sub-problem's solve, its success daqp's bound test
    (app.control.mpc.feasible), its wall time read by ``clock`` (NaN without one); daqp reports no
    iterations."""
    fn = mpc.solver.fn
    eta, nu_prev, nominal = ca.MX.sym("eta", 6), ca.MX.sym("nu_prev", 6), ca.MX.sym("nominal", 6 * mpc.Nc)
    p_ref = ca.MX.sym("p_ref", 3 * mpc.Np)
    p_buf = ca.MX.sym("p", mpc.n_p)
    lbx, ubx = ca.MX.sym("lbx", mpc.n_x), ca.MX.sym("ubx", mpc.n_x)
    lbg, ubg = ca.MX.sym("lbg", mpc.n_g), ca.MX.sym("ubg", mpc.n_g)
    x0, lam_x0, lam_g0 = ca.MX.sym("x0", mpc.n_x), ca.MX.sym("lam_x0", mpc.n_x), ca.MX.sym("lam_g0", mpc.n_g)
    p = mpc.fill_parameters(ca.MX(p_buf), eta, nu_prev, p_ref, nominal)
    if clock is not None:  # read before the solve (it takes the passed-through p[0]) and after (x[0])
        started, p_first = clock(p[0])
        p = ca.vertcat(p_first, p[1:])
    sol = fn(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, lam_x0=lam_x0, lam_g0=lam_g0)
    x = sol["x"]
    if clock is not None:
        ended, x_first = clock(x[0])
        x, solve_ms = ca.vertcat(x_first, x[1:]), 1e3 * (ended - started)
    else:
        solve_ms = ca.MX(math.nan)
    inputs = [eta, nu_prev, p_ref, nominal, p_buf, lbx, ubx, lbg, ubg, x0, lam_x0, lam_g0]
    outputs = [x, sol["lam_x"], sol["lam_g"], feasible(sol["violation"]), solve_ms, ca.MX(math.nan)]
    return ca.Function(label, inputs, outputs)


class FusedStep(Loop):
    """The closed loop of a composed controller (app.control.composition.Composed) and its plant, a
    batch per call.

    Built from the controller's objects, whose arrays keep holding the live parameters and, between
    calls of :meth:`advance`, the loop's state; it replaces the sample-by-sample evaluation of the
    same composition (app.control.staged).
    """

    def __init__(self, controller: Composed, plant: Plant) -> None:
        mpc_arrays = {f"{name}_{key}": mpc.arrays[key] for name, mpc in controller.mpcs.items() for key in MPC_ARRAYS}
        super().__init__(controller, plant, {**mpc_arrays, **block_parameters(controller, plant)})
        self.clock = native_clock()
        chain = controller.chain
        self._backups = [self.column[row.ran] for row in chain if row.role == "backup"]  # run in the VM (_run)
        # what the batch knows of a failed solve: that it failed the bound test (app.control.mpc.feasible)
        self._status = {row.name: f"infeasible ({controller.mpcs[row.name].solver_name})" for row in chain}
        exact_fn, fast_fn = self._functions()
        self._exact = BufferedFunction(exact_fn)
        self._fast = BufferedFunction(fast_fn) if fast_fn.class_name() == "External" else None
        for call in (self._exact, self._fast):
            if call is None:
                continue
            for name, array in self.parameters.items():
                call.bind_input(name, array)
            call.inputs["tau_max"][:] = self.tau_max

    @property
    def native(self) -> bool:
        """Whether batches run as generated C (otherwise in CasADi's virtual machine)."""
        return self._fast is not None

    def _functions(self) -> tuple[ca.Function, ca.Function]:
        """The batch with the whole fallback chain (virtual machine) and the native batch without its
        last link; kept in the process's cache (app.sim.cache) for each graph (Loop.graph_key)."""
        key = self.graph_key("fused", self.clock is not None)

        def build() -> tuple[ca.Function, ca.Function]:
            symbols = {name: ca.MX.sym(name, a.size) for name, a in self.parameters.items()}
            exact = self._batch_function(self._sample_function(symbols, with_backup=True), symbols)
            fast = compiled(self._batch_function(self._sample_function(symbols, with_backup=False), symbols))
            return exact, fast

        return CACHE.get_or_build(key, build)

    def _sample_function(self, symbols: dict[str, ca.MX], with_backup: bool) -> ca.Function:
        """``(carry, p_ref, tau_d, k, tau_max, nav, *parameters) -> (carry', record)``: the controller's
        composition of one sample ``k``, on symbols."""
        carry_in, inputs = ca.MX.sym("carry", self.layout.size), self.inputs.symbols()
        state = self.layout.split(carry_in)
        ev = SymbolicEvaluation(self.controller, self.plant, symbols, state, self.clock, with_backup)
        finals = self.trace_sample(ev, state, Inputs(**inputs))
        return ca.Function("fused_sample", [carry_in, *inputs.values(), *symbols.values()], list(finals))

    def _batch_function(self, sample: ca.Function, symbols: dict[str, ca.MX]) -> ca.Function:
        """``BATCH`` samples chained: ``(carry, reference, tau_d, k, n, tau_max, nav, *parameters) ->
        (carry after n samples, records)``; sample ``j`` (number ``k + j``) runs if ``j < n``, on the
        reference rows ``j + 1 .. j + Np`` of the window (``(BATCH + Np, 3)`` row-major)."""
        Np = self.controller.Np
        carry_in = ca.MX.sym("carry", self.layout.size)
        window, tau_d = ca.MX.sym("reference", 3, BATCH + Np), ca.MX.sym("tau_d", 6, BATCH)
        nav = ca.MX.sym("nav", self.inputs.parts["nav"].size, BATCH)
        k, n, tau_max = ca.MX.sym("k"), ca.MX.sym("n"), ca.MX.sym("tau_max", 6)
        parameters = list(symbols.values())
        passed = sample.mx_in()
        skip = ca.Function("skip_sample", passed, [passed[0], ca.MX.zeros(self.record.size)])
        maybe = ca.Function.conditional("maybe_sample", [skip], sample)  # 0: skip; otherwise the sample
        carry, records = carry_in, []
        for j in range(BATCH):
            p_ref = ca.vec(window[:, j + 1 : j + 1 + Np])
            carry, record = maybe(j < n, carry, p_ref, tau_d[:, j], k + j, tau_max, nav[:, j], *parameters)
            records.append(record)
        return ca.Function(
            "fused_batch",
            [carry_in, window, tau_d, k, n, tau_max, nav, *parameters],
            [carry, ca.horzcat(*records)],
            ["carry", "reference", "tau_d", "k", "n", "tau_max", "nav", *symbols],
            ["carry_next", "records"],
        )

    def advance(self, start: int, stop: int, log: RunLog) -> None:
        """Samples ``start .. stop - 1`` into ``log`` and the objects' state; stops after a sample
        whose successor state diverged (the runner reads it from the plant)."""
        self.load()
        try:
            for first in range(start, stop, BATCH):
                n = min(BATCH, stop - first)
                began = time.perf_counter()
                records = self._run(first, n, log)
                if self._store(first, records, log, (time.perf_counter() - began) * 1e3 / n) < n:
                    return
        finally:
            self.store("x")  # the plant's state is the last sample kept (_store)

    def _run(self, first: int, n: int, log: RunLog) -> NDArray[np.float64]:
        """The records of samples ``first .. first + n - 1`` (``(n, record.size)``); the carried
        state advances. Natively when it can; sample by sample in the virtual machine when a sample
        needs the backup solver, when the native batch returned an error, or without a native batch."""
        if self._fast is not None:
            with _NATIVE:
                records = self._call(self._fast, first, n, log)
            if self._fast.ret() == 0 and not records[:, self._backups].any():
                self.carry[:] = self._fast.outputs["carry_next"]
                return records
        rows = []
        for k in range(first, first + n):
            try:
                rows.append(self._call(self._exact, k, 1, log).copy())  # the buffer is reused
            except RuntimeError:
                if rows:
                    self._store(first, np.vstack(rows), log, math.nan)
                raise
            self.carry[:] = self._exact.outputs["carry_next"]
        return np.vstack(rows)

    def _call(self, call: BufferedFunction, first: int, n: int, log: RunLog) -> NDArray[np.float64]:
        """Evaluate ``call`` on samples ``first .. first + n - 1`` from the carried state."""
        ctrl, inputs = self.controller, call.inputs
        inputs["carry"][:] = self.carry
        window = ctrl.reference[first : first + n + ctrl.Np]
        inputs["reference"][: window.size] = window.ravel()  # (rows, 3) row-major: (3, rows)
        inputs["tau_d"][: 6 * n] = log.tau_d[first : first + n].ravel()
        noise = self.navigation_noise(slice(first, first + n))
        inputs["nav"][: noise.size] = noise.ravel()
        inputs["k"][0] = first
        inputs["n"][0] = n
        call()
        return call.outputs["records"].reshape(BATCH, self.record.size)[:n]

    def _store(self, first: int, records: NDArray[np.float64], log: RunLog, step_ms: float) -> int:
        """Rows ``first ..`` of ``log`` and the plant's state from ``records``, up to and including
        the first sample whose successor state diverged; its events. Returns the samples kept."""
        n = records.shape[0]
        states = records[:, self.record.parts["x"].slice]
        bad = np.flatnonzero(diverged(states[1:]))
        kept = int(bad[0]) + 1 if bad.size else n
        self.write(log, first, records[:kept])
        log.scalars["step_ms"][first : first + kept] = step_ms
        self.plant.x[:] = states[kept] if kept < n else self.carry[self.layout.parts["x"].slice]
        self.record_events(first, records[:kept], self._status)
        return kept
