"""The closed loop of a composed controller as one native call per batch of samples (``solver.fused``,
daqp only).

The sample is Algorithm 1 as composed once (app.control.algorithm1) and evaluated here on symbols:
the weight allocator's choice of sub-problems, SMPC and HMPC with the exact-penalty fallback chain
(SPEC section 3), the observer (Eq. 32-34), the FTTSMC (Eq. 41), the actuator limits and the plant
(Eqs. 1-2), around the same compiled pieces and QP solvers as the step-by-step evaluation
(app.control.staged). Sub-problems that do not run are skipped (``Function.conditional``). Warm
starts (Remark 6) and every other state travel in one carried vector, loaded from the components'
arrays and stored back into them; gains, weights and bounds are read in place from the
components' own arrays, so a live edit applies from the next batch, which starts right after the
callback that brought it (the runner ends a batch at every callback sample).

:data:`BATCH` samples are chained in one function, generated as C with daqp and linked against the
pieces' libraries (app.sim.compiled). The last link of the fallback chain, the second QP solver
(qpOASES), cannot be generated: the native batch reports a sample that needs it, and the batch
is run again sample by sample in CasADi's virtual machine with the whole chain, which is also the
path without a C compiler and the one that locates a sample whose evaluation raised. That sample
function is the run's own, built on its own solvers when the run first needs it (app.sim.fresh);
the native batch's daqp keeps nothing between calls.

Each solve is timed inside the graph (app.sim.clock: the solver's own call, without the Python
around it that the step-by-step evaluation times as well; NaN where nothing can be compiled), and
``step_ms`` is the batch's wall time per sample; daqp reports no iterations on either path. The
success of a solve is daqp's bound test (app.control.mpc.feasible) on every solver here; step by
step, qpOASES' own status decides instead, so the two could part on a sample where they disagree
(none in the tests). tests/control/test_fused.py holds the two evaluations to 1e-9 (they agree to
the bit), live edits included.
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
    plant_blocks,
)
from app.control.mpc import KinematicMPC, feasible
from app.sim.buffered import BufferedFunction
from app.sim.cache import CACHE
from app.sim.clock import native_clock
from app.sim.compiled import casadi_graphs, compiled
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
        self.blocks = {**controller.blocks, "plant": plant, **plant_blocks(plant)}
        self.symbols, self.state, self.clock, self.with_backup = symbols, state, clock, with_backup

    def solve(
        self, name: str, ran: ca.MX, eta: ca.MX, nu_prev: ca.MX, p_ref: ca.MX, nominal: ca.MX, water: ca.MX | None
    ) -> Solve:
        mpc, row = self.mpcs[name], self.chain.by_name[name]
        if row.role == "backup" and not self.with_backup:
            zero = ca.MX(0)
            return Solve(self.zeros(mpc.n_x), self.zeros(mpc.n_x), self.zeros(mpc.n_g), zero, zero, zero, self.zeros(6))
        solver = mpc.solver.evaluates if self.with_backup else mpc.solver.fn  # the VM's: the run's own
        block = ca.Function.conditional(
            f"{name}_if", _solve_block(mpc, solver, f"{name}_block", self.clock, water is not None)
        )
        warm = [self.state[key] for key in row.warm]
        arrays = [self.symbols[f"{name}_{key}"] for key in MPC_ARRAYS]
        estimated = [] if water is None else [water]  # the navigation's current (navigation only)
        x, lam_x, lam_g, ok, solve_ms, iterations = block(ran, eta, nu_prev, p_ref, nominal, *estimated, *arrays, *warm)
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


def _solve_block(
    mpc: KinematicMPC, fn: ca.Function, label: str, clock: ca.Function | None, estimated: bool
) -> ca.Function:
    """``(eta, nu_prev, p_ref, nominal, [water,] p, lbx, ubx, lbg, ubg, x0, lam_x0, lam_g0) -> (x, lam_x,
    lam_g, ok, solve_ms, iterations)``: one sub-problem's solve by its solver function ``fn``, its success
    daqp's bound test (app.control.mpc.feasible), its wall time read by ``clock`` (NaN without one); daqp
    reports no iterations. ``estimated``: the heading target's current is an input (the navigation's estimate)."""
    eta, nu_prev, nominal = ca.MX.sym("eta", 6), ca.MX.sym("nu_prev", 6), ca.MX.sym("nominal", 6 * mpc.Nc)
    p_ref = ca.MX.sym("p_ref", 3 * mpc.Np)
    p_buf = ca.MX.sym("p", mpc.n_p)
    lbx, ubx = ca.MX.sym("lbx", mpc.n_x), ca.MX.sym("ubx", mpc.n_x)
    lbg, ubg = ca.MX.sym("lbg", mpc.n_g), ca.MX.sym("ubg", mpc.n_g)
    x0, lam_x0, lam_g0 = ca.MX.sym("x0", mpc.n_x), ca.MX.sym("lam_x0", mpc.n_x), ca.MX.sym("lam_g0", mpc.n_g)
    water = [ca.MX.sym("water", 3)] if estimated else []
    p = mpc.fill_parameters(ca.MX(p_buf), eta, nu_prev, p_ref, nominal, *water)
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
    inputs = [eta, nu_prev, p_ref, nominal, *water, p_buf, lbx, ubx, lbg, ubg, x0, lam_x0, lam_g0]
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
        fast_fn = CACHE.get_or_build(self.graph_key("fused", self.clock is not None), self._native_function)
        self._fast = self._bound(fast_fn) if fast_fn.class_name() == "External" else None
        self._exact: BufferedFunction | None = None  # the sample in the virtual machine, once needed (_in_vm)

    def _bound(self, fn: ca.Function) -> BufferedFunction:
        """A batch function with buffers, its parameters read in place."""
        call = BufferedFunction(fn)
        for name, array in self.parameters.items():
            call.bind_input(name, array)
        call.inputs["tau_max"][:] = self.tau_max
        return call

    @property
    def native(self) -> bool:
        """Whether batches run as generated C (otherwise in CasADi's virtual machine)."""
        return self._fast is not None

    def _native_function(self) -> ca.Function:
        """The native batch without the fallback chain's last link (the graph where nothing can be
        compiled); kept in the process's cache (app.sim.cache) for each graph (Loop.graph_key)."""
        symbols = {name: ca.MX.sym(name, a.size) for name, a in self.parameters.items()}
        return compiled(self._batch_function(self._sample_function(symbols, with_backup=False), symbols))

    def _in_vm(self) -> BufferedFunction:
        """One sample with the whole fallback chain in CasADi's virtual machine, on this run's own
        solvers (their buffers' ``evaluates``, app.sim.fresh: the qpOASES backup hot starts from this
        run's solves only); built when the run first needs it (about 30 ms)."""
        if self._exact is None:
            with casadi_graphs():
                symbols = {name: ca.MX.sym(name, a.size) for name, a in self.parameters.items()}
                sample = self._sample_function(symbols, with_backup=True)
                self._exact = self._bound(self._batch_function(sample, symbols, size=1))
        return self._exact

    def _sample_function(self, symbols: dict[str, ca.MX], with_backup: bool) -> ca.Function:
        """``(carry, p_ref, tau_d, k, tau_max, nav, *parameters) -> (carry', record)``: the controller's
        composition of one sample ``k``, on symbols."""
        carry_in, inputs = ca.MX.sym("carry", self.layout.size), self.inputs.symbols()
        state = self.layout.split(carry_in)
        ev = SymbolicEvaluation(self.controller, self.plant, symbols, state, self.clock, with_backup)
        finals = self.trace_sample(ev, state, Inputs(**inputs))
        return ca.Function("fused_sample", [carry_in, *inputs.values(), *symbols.values()], list(finals))

    def _batch_function(self, sample: ca.Function, symbols: dict[str, ca.MX], size: int = BATCH) -> ca.Function:
        """``size`` samples chained: ``(carry, reference, tau_d, k, n, tau_max, nav, *parameters) ->
        (carry after n samples, records)``; sample ``j`` (number ``k + j``) runs if ``j < n``, on the
        reference rows ``j + 1 .. j + Np`` of the window (``(size + Np, 3)`` row-major)."""
        Np = self.controller.Np
        carry_in = ca.MX.sym("carry", self.layout.size)
        window, tau_d = ca.MX.sym("reference", 3, size + Np), ca.MX.sym("tau_d", 6, size)
        nav = ca.MX.sym("nav", self.inputs.parts["nav"].size, size)
        k, n, tau_max = ca.MX.sym("k"), ca.MX.sym("n"), ca.MX.sym("tau_max", 6)
        parameters = list(symbols.values())
        passed = sample.mx_in()
        skip = ca.Function("skip_sample", passed, [passed[0], ca.MX.zeros(self.record.size)])
        maybe = ca.Function.conditional("maybe_sample", [skip], sample)  # 0: skip; otherwise the sample
        carry, records = carry_in, []
        for j in range(size):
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
                rows.append(self._call(self._in_vm(), k, 1, log).copy())  # the buffer is reused
            except RuntimeError:
                if rows:
                    self._store(first, np.vstack(rows), log, math.nan)
                raise
            self.carry[:] = self._in_vm().outputs["carry_next"]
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
        return call.outputs["records"].reshape(-1, self.record.size)[:n]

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
