"""The closed loop of the PMPC-FTTSMC as one native call per batch of samples (``solver.fused``, daqp only).

Algorithm 1 as one CasADi function of a sample: the weight allocator's choice of sub-problems,
SMPC and HMPC with the exact-penalty fallback chain (SPEC section 3), the observer (Eq. 32-34),
the FTTSMC (Eq. 41), the actuator limits and the plant (Eqs. 1-2), around the same compiled pieces
and QP solvers as the step-by-step path. Sub-problems whose weight is zero, and fallbacks whose
predecessor succeeded, are skipped (``Function.conditional``). Warm starts (Remark 6) and every
other state travel in one carried vector; gains, weights and bounds are read in place from the
component objects' own arrays, so a live edit applies from the next batch, which starts right
after the callback that brought it (the runner ends a batch at every callback sample).

:data:`BATCH` samples are chained in one function, generated as C with daqp and linked against the
pieces' libraries (app.sim.compiled). The last link of the fallback chain, the second QP solver
(qpOASES), cannot be generated: the native batch reports a sample that needs it, and the batch
is run again sample by sample in CasADi's virtual machine with the whole chain, which is also the
path without a C compiler and the one that locates a sample whose evaluation raised.

Each solve is timed inside the graph (app.sim.clock: the solver's own call, without the Python
around it that the step-by-step path times as well; NaN where nothing can be compiled), and
``step_ms`` is the batch's wall time per sample; daqp reports no iterations on either path. The
success of a solve is the test the step-by-step path makes for daqp, in the graph: the returned
point satisfies every bound to ``FEASIBILITY_TOL``; for qpOASES the step-by-step path reads the
solver's own status instead, so the two paths could part on a sample where they disagree (none in
the tests). tests/control/test_fused.py holds the two paths to 1e-9 (they agree to the bit), live
edits included.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.control.compound import PMPCFTTSMC
from app.control.mpc import FEASIBILITY_TOL, KinematicMPC
from app.control.pmpc import EVENT_DETAILS
from app.sim.buffered import BufferedFunction
from app.sim.clock import native_clock
from app.sim.compiled import can_compile, compiled
from app.sim.plant import Plant
from app.sim.runner import RunLog, diverged

BATCH = 25  # samples per native call at most (a batch also ends at every callback sample)
MPC_ARRAYS = ("p", "lbx", "ubx", "lbg", "ubg")  # a kinematic MPC's parameter and bound arrays
_FUNCTIONS: dict[tuple[object, ...], tuple[ca.Function, ca.Function]] = {}  # built batches, per graph
# The generated code checks its solvers' memory out of static pools without a lock: one native
# batch at a time per process (a Dask worker runs jobs in threads).
_NATIVE = threading.Lock()


@dataclass(frozen=True)
class _Part:
    """A slice of a flat vector."""

    start: int
    size: int

    @property
    def slice(self) -> slice:
        return slice(self.start, self.start + self.size)


class _Layout:
    """Names and sizes of the parts of a flat vector, in order."""

    def __init__(self, sizes: dict[str, int]) -> None:
        self.parts, start = {}, 0
        for name, size in sizes.items():
            self.parts[name] = _Part(start, size)
            start += size
        self.size = start

    def split(self, v: ca.MX) -> dict[str, ca.MX]:
        return {name: v[part.start : part.start + part.size] for name, part in self.parts.items()}

    def join(self, values: dict[str, ca.MX]) -> ca.MX:
        return ca.vertcat(*[values[name] for name in self.parts])


# What a sample leaves in the log: its state, the force commanded and applied, the estimate, the
# reference velocity, the HMPC weight, the solve times of SMPC and of HMPC with its fallbacks (as
# the step-by-step path sums them), and for each sub-problem whether it ran and succeeded.
FLAGS = ("s_ran", "s_ok", "h_ran", "h_ok", "r_ran", "r_ok", "b_ran", "b_ok")
SOLVE_TIMES = ("solve_ms_S", "solve_ms_H")
RECORD = _Layout(
    {"x": 12, "tau_cmd": 6, "tau": 6, "tau_d_hat": 6, "nu_r": 6, "w_H": 1, **dict.fromkeys(SOLVE_TIMES + FLAGS, 1)}
)
_X, _W_H = RECORD.parts["x"].slice, RECORD.parts["w_H"].start
_TIMED = [
    (name, RECORD.parts[name].start, RECORD.parts[ran].start) for name, ran in zip(SOLVE_TIMES, ("s_ran", "h_ran"))
]
_LOGGED = [(name, RECORD.parts[name].slice) for name in ("x", "tau_cmd", "tau", "tau_d_hat", "nu_r")]
_RAN = [RECORD.parts[name].start for name in FLAGS[0::2]]  # columns of s_ran, h_ran, r_ran, b_ran
_OK = [RECORD.parts[name].start for name in FLAGS[1::2]]


def _solve_block(mpc: KinematicMPC, label: str, clock: ca.Function | None) -> ca.Function:
    """``(eta, nu_prev, p_ref, nominal, p, lbx, ubx, lbg, ubg, x0, lam_x0, lam_g0) -> (u0, ok,
    solve_ms, x0', lam_x', lam_g')``: one sub-problem solved as :meth:`KinematicMPC.solve` does,
    with its warm start updated (shifted on success, reset on failure, Remark 6), and the solve's
    wall time read by ``clock`` (app.sim.clock; NaN without one)."""
    fn = mpc.solver.fn
    eta, nu_prev, nominal = ca.MX.sym("eta", 6), ca.MX.sym("nu_prev", 6), ca.MX.sym("nominal", 6 * mpc.Nc)
    p_ref = ca.MX.sym("p_ref", 3 * mpc.Np)
    p_buf = ca.MX.sym("p", mpc.n_p)
    lbx, ubx = ca.MX.sym("lbx", mpc.n_x), ca.MX.sym("ubx", mpc.n_x)
    lbg, ubg = ca.MX.sym("lbg", mpc.n_g), ca.MX.sym("ubg", mpc.n_g)
    x0, lam_x0, lam_g0 = ca.MX.sym("x0", mpc.n_x), ca.MX.sym("lam_x0", mpc.n_x), ca.MX.sym("lam_g0", mpc.n_g)
    parts = [eta, nu_prev, p_ref, p_buf[mpc.weights_slice]]
    if mpc.prediction == "ltv":
        parts += [nominal, p_buf[mpc.ltv_weights_slice]]
    p = ca.vertcat(*parts)
    if clock is not None:  # read before the solve (it takes the passed-through p[0]) and after (x[0])
        started, p_first = clock(p[0])
        p = ca.vertcat(p_first, p[1:])
    sol = fn(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, lam_x0=lam_x0, lam_g0=lam_g0)
    x = sol["x"]
    if clock is not None:
        ended, x_first = clock(x[0])
        u0, solve_ms = ca.vertcat(x_first, x[1:6]), 1e3 * (ended - started)
    else:
        u0, solve_ms = x[:6], ca.MX(math.nan)
    ok = sol["violation"] <= FEASIBILITY_TOL  # NaN compares false
    n_u = 6 * mpc.Nc
    shifted = ca.vertcat(x[6:n_u], ca.MX.zeros(6), x[n_u:])
    inputs = [eta, nu_prev, p_ref, nominal, p_buf, lbx, ubx, lbg, ubg, x0, lam_x0, lam_g0]
    outputs = [
        u0,
        ok,
        solve_ms,
        ca.if_else(ok, shifted, ca.MX.zeros(mpc.n_x)),
        ca.if_else(ok, sol["lam_x"], lam_x0),
        ca.if_else(ok, sol["lam_g"], lam_g0),
    ]
    return ca.Function(label, inputs, outputs)


class FusedStep:
    """The closed loop of a :class:`~app.control.compound.PMPCFTTSMC` and its plant, a batch per call.

    Built from the step-by-step objects, whose arrays keep holding the live parameters; its
    :meth:`advance` replaces ``controller.step`` followed by ``plant.step`` sample after sample.
    """

    def __init__(self, controller: PMPCFTTSMC, plant: Plant) -> None:
        self.controller, self.plant = controller, plant
        pmpc = controller.pmpc
        self.mpcs = {"smpc": pmpc.smpc, "hmpc": pmpc.hmpc, "rescue": pmpc.rescue, "backup": pmpc.backup}
        observer = controller.observer
        n_W = observer.weights.size if observer is not None else 0
        carry_sizes = {
            "x": 12, "nu_prev": 6, "tau_prev": 6, "z": 6, "W": n_W, "tau_d_hat_prev": 6, "int_e": 6, "int_sig": 6,
        }  # fmt: skip
        for name, mpc in self.mpcs.items():
            carry_sizes.update({f"{name}_x0": mpc.n_x, f"{name}_lam_x0": mpc.n_x, f"{name}_lam_g0": mpc.n_g})
        self.layout = _Layout(carry_sizes)
        self.clock = native_clock()
        self.parameters = self._parameter_arrays()  # read in place at every call (live edits)
        exact_fn, fast_fn = self._functions()
        self._exact = BufferedFunction(exact_fn)
        self._fast = BufferedFunction(fast_fn) if fast_fn.class_name() == "External" else None
        for call in (self._exact, self._fast):
            if call is None:
                continue
            for name, array in self.parameters.items():
                call.bind_input(name, array)
            limit = plant.tau_max
            call.inputs["tau_max"][:] = math.inf if limit is None else limit
        self._carry = np.zeros(self.layout.size)
        self._load_state()

    @property
    def native(self) -> bool:
        """Whether batches run as generated C (otherwise in CasADi's virtual machine)."""
        return self._fast is not None

    def _parameter_arrays(self) -> dict[str, NDArray[np.float64]]:
        """The components' parameter arrays (gains, weights, bounds) by input name, in input order."""
        ctrl = self.controller
        arrays = {f"{name}_{key}": mpc.arrays[key] for name, mpc in self.mpcs.items() for key in MPC_ARRAYS}
        if ctrl.observer is not None:
            arrays.update({f"observer_{k}": v for k, v in ctrl.observer.parameters.items()})
        arrays.update({f"fttsmc_{k}": v for k, v in ctrl.fttsmc.parameters.items()})
        return arrays

    def _functions(self) -> tuple[ca.Function, ca.Function]:
        """The batch with the whole fallback chain (virtual machine) and the native batch without its
        last link; built once per process for each graph (the pieces are memoised, so their
        identities, with the sizes, say which graph)."""
        ctrl = self.controller
        pieces = [mpc.solver.fn for mpc in self.mpcs.values()] + [ctrl.fttsmc.function, self.plant.function]
        if ctrl.observer is not None:
            pieces.append(ctrl.observer.function)
        key = (
            tuple(hash(f) for f in pieces),
            tuple(self.layout.parts.items()),
            tuple((name, a.size) for name, a in self.parameters.items()),
            tuple((mpc.prediction, mpc.Nc, mpc.Np) for mpc in self.mpcs.values()),
            ctrl.T,
            can_compile(),
            self.clock is not None,
        )
        if key not in _FUNCTIONS:
            symbols = {name: ca.MX.sym(name, a.size) for name, a in self.parameters.items()}
            exact = self._batch_function(self._sample_function(symbols, with_backup=True), symbols)
            fast = compiled(self._batch_function(self._sample_function(symbols, with_backup=False), symbols))
            _FUNCTIONS[key] = exact, fast
        return _FUNCTIONS[key]

    def _sample_function(self, symbols: dict[str, ca.MX], with_backup: bool) -> ca.Function:
        """``(carry, p_ref, tau_d, w_H, tau_max, *parameters) -> (carry', record)``: one sample of
        Algorithm 1 and the plant; ``with_backup=False`` leaves out the second QP solver of the
        fallback chain (its ``b_ran`` flag still says when a sample needed it)."""
        controller, pmpc, observer = self.controller, self.controller.pmpc, self.controller.observer
        carry_in = ca.MX.sym("carry", self.layout.size)
        c = self.layout.split(carry_in)
        p_ref, tau_d, w_H = ca.MX.sym("p_ref", 3 * controller.Np), ca.MX.sym("tau_d", 6), ca.MX.sym("w_H")
        tau_max = ca.MX.sym("tau_max", 6)
        eta, nu = c["x"][:6], c["x"][6:]
        carried: dict[str, ca.MX] = {}

        def run(name: str, condition: ca.MX, nominal: ca.MX) -> tuple[ca.MX, ca.MX, ca.MX]:
            mpc = self.mpcs[name]
            block = ca.Function.conditional(f"{name}_if", _solve_block(mpc, f"{name}_block", self.clock))
            x0, lam_x0, lam_g0 = c[f"{name}_x0"], c[f"{name}_lam_x0"], c[f"{name}_lam_g0"]
            u0, ok, solve_ms, x0_next, lam_x, lam_g = block(
                condition, eta, c["nu_prev"], p_ref, nominal,
                *(symbols[f"{name}_{key}"] for key in MPC_ARRAYS),
                x0, lam_x0, lam_g0,
            )  # fmt: skip
            carried[f"{name}_x0"] = ca.if_else(condition, x0_next, x0)
            carried[f"{name}_lam_x0"] = ca.if_else(condition, lam_x, lam_x0)
            carried[f"{name}_lam_g0"] = ca.if_else(condition, lam_g, lam_g0)
            return u0, ok * condition, solve_ms  # 0 where it did not run

        # Algorithm 1: only the sub-controllers with a nonzero weight are solved; then the fallbacks
        s_ran, h_ran = w_H < 1, w_H > 0
        u_S, s_ok, ms_S = run("smpc", s_ran, c["smpc_x0"][: 6 * pmpc.smpc.Nc])
        nominal = c["hmpc_x0"][: 6 * pmpc.hmpc.Nc]  # the fallbacks linearise where HMPC did
        u_H, h_ok, ms_H = run("hmpc", h_ran, nominal)
        r_ran = h_ran * (1 - h_ok)
        u_R, r_ok, ms_R = run("rescue", r_ran, nominal)
        b_ran = r_ran * (1 - r_ok)
        if with_backup:
            u_B, b_ok, ms_B = run("backup", b_ran, nominal)
        else:  # the native batch: a sample with b_ran is run again in the virtual machine
            u_B, b_ok, ms_B = ca.MX.zeros(6), ca.MX(0), ca.MX(0)
            carried.update({name: c[name] for name in ("backup_x0", "backup_lam_x0", "backup_lam_g0")})
        hard_ok = ca.fmax(h_ok, ca.fmax(r_ok, b_ok))
        u_hard = ca.if_else(h_ok, u_H, ca.if_else(r_ok, u_R, u_B))
        O_p = (1 - w_H) * s_ok * u_S + w_H * hard_ok * u_hard  # Eq. 23 (a failed solve holds the velocity)
        nu_r = c["nu_prev"] + O_p  # Eq. 37

        if observer is not None:
            fn = observer.function
            out = fn(
                nu=nu, nu_prev=c["nu_prev"], tau_prev=c["tau_prev"], tau_d_hat_prev=c["tau_d_hat_prev"],
                z=c["z"], W=ca.reshape(c["W"], fn.size_in("W")),
                **{k: ca.reshape(symbols[f"observer_{k}"], fn.size_in(k)) for k in observer.parameters},
            )  # fmt: skip
            tau_d_hat, z_next, W_next = out["tau_d_hat"], out["z_next"], ca.vec(out["W_next"])
        else:
            tau_d_hat, z_next, W_next = ca.MX.zeros(6), c["z"], c["W"]
        fttsmc = controller.fttsmc
        out = fttsmc.function(
            nu=nu, nu_r=nu_r, nu_r_dot=O_p / controller.T, tau_d_hat=tau_d_hat, int_e=c["int_e"],
            int_sig=c["int_sig"], **{k: symbols[f"fttsmc_{k}"] for k in fttsmc.parameters},
        )  # fmt: skip
        tau_cmd = out["tau"]
        tau = ca.fmin(ca.fmax(tau_cmd, -tau_max), tau_max)  # the actuators (vehicle.tau_max)
        x_next = self.plant.function(x=c["x"], tau=tau, tau_d=tau_d)["x_next"]
        carried.update(
            {
                "x": x_next, "nu_prev": nu, "tau_prev": tau, "z": z_next, "W": W_next,
                "tau_d_hat_prev": tau_d_hat, "int_e": out["int_e_next"], "int_sig": out["int_sig_next"],
            }
        )  # fmt: skip
        flags = dict(zip(FLAGS, (s_ran, s_ok, h_ran, h_ok, r_ran, r_ok, b_ran, b_ok), strict=True))
        record = RECORD.join(
            {
                "x": c["x"], "tau_cmd": tau_cmd, "tau": tau, "tau_d_hat": tau_d_hat, "nu_r": nu_r, "w_H": w_H,
                "solve_ms_S": ms_S, "solve_ms_H": ms_H + ms_R + ms_B, **flags,
            }
        )  # fmt: skip
        parameters = list(symbols.values())
        return ca.Function(
            "fused_sample",
            [carry_in, p_ref, tau_d, w_H, tau_max, *parameters],
            [self.layout.join(carried), record],
        )

    def _batch_function(self, sample: ca.Function, symbols: dict[str, ca.MX]) -> ca.Function:
        """``BATCH`` samples chained: ``(carry, reference, tau_d, w_H, n, tau_max, *parameters) ->
        (carry after n samples, records)``; sample ``j`` runs if ``j < n``, on the reference rows
        ``j + 1 .. j + Np`` of the window (``(BATCH + Np, 3)`` row-major)."""
        Np = self.controller.Np
        carry_in = ca.MX.sym("carry", self.layout.size)
        window, tau_d = ca.MX.sym("reference", 3, BATCH + Np), ca.MX.sym("tau_d", 6, BATCH)
        w_H, n, tau_max = ca.MX.sym("w_H", BATCH), ca.MX.sym("n"), ca.MX.sym("tau_max", 6)
        parameters = list(symbols.values())
        passed = sample.mx_in()
        skip = ca.Function("skip_sample", passed, [passed[0], ca.MX.zeros(RECORD.size)])
        maybe = ca.Function.conditional("maybe_sample", [skip], sample)  # 0: skip; otherwise the sample
        carry, records = carry_in, []
        for j in range(BATCH):
            p_ref = ca.vec(window[:, j + 1 : j + 1 + Np])
            carry, record = maybe(j < n, carry, p_ref, tau_d[:, j], w_H[j], tau_max, *parameters)
            records.append(record)
        return ca.Function(
            "fused_batch",
            [carry_in, window, tau_d, w_H, n, tau_max, *parameters],
            [carry, ca.horzcat(*records)],
            ["carry", "reference", "tau_d", "w_H", "n", "tau_max", *symbols],
            ["carry_next", "records"],
        )

    def _load_state(self) -> None:
        """The carried vector from the step-by-step objects' current state."""
        ctrl, parts, carry = self.controller, self.layout.parts, self._carry
        values = {"x": self.plant.x, "nu_prev": ctrl.nu_prev, "tau_prev": ctrl.tau_prev}
        if ctrl.observer is not None:
            values.update(ctrl.observer.state)
        values.update(ctrl.fttsmc.state)
        for name, mpc in self.mpcs.items():
            values.update({f"{name}_{key}": value for key, value in mpc.warm_start.items()})
        for name, value in values.items():
            carry[parts[name].slice] = value

    def advance(self, start: int, stop: int, log: RunLog) -> None:
        """Samples ``start .. stop - 1`` into ``log`` and the plant; stops after a sample whose
        successor state diverged (the runner reads it from the plant)."""
        for first in range(start, stop, BATCH):
            n = min(BATCH, stop - first)
            began = time.perf_counter()
            records = self._run(first, n, log)
            if self._store(first, records, log, (time.perf_counter() - began) * 1e3 / n) < n:
                return

    def _run(self, first: int, n: int, log: RunLog) -> NDArray[np.float64]:
        """The records of samples ``first .. first + n - 1`` (``(n, RECORD.size)``); the carried
        state advances. Natively when it can; sample by sample in the virtual machine when a sample
        needs the backup solver, when the native batch returned an error, or without a native batch."""
        if self._fast is not None:
            with _NATIVE:
                records = self._call(self._fast, first, n, log)
            if self._fast.ret() == 0 and not records[:, _RAN[-1]].any():
                self._carry[:] = self._fast.outputs["carry_next"]
                return records
        rows = []
        for k in range(first, first + n):
            try:
                rows.append(self._call(self._exact, k, 1, log).copy())  # the buffer is reused
            except RuntimeError:
                if rows:
                    self._store(first, np.vstack(rows), log, math.nan)
                raise
            self._carry[:] = self._exact.outputs["carry_next"]
        return np.vstack(rows)

    def _call(self, call: BufferedFunction, first: int, n: int, log: RunLog) -> NDArray[np.float64]:
        """Evaluate ``call`` on samples ``first .. first + n - 1`` from the carried state."""
        ctrl, inputs = self.controller, call.inputs
        inputs["carry"][:] = self._carry
        window = ctrl.reference[first : first + n + ctrl.Np]
        inputs["reference"][: window.size] = window.ravel()  # (rows, 3) row-major: (3, rows)
        inputs["tau_d"][: 6 * n] = log.tau_d[first : first + n].ravel()
        w_H = inputs["w_H"]
        for j in range(n):
            w_H[j] = ctrl.pmpc.weight(first + j)
        inputs["n"][0] = n
        call()
        return call.outputs["records"].reshape(BATCH, RECORD.size)[:n]

    def _store(self, first: int, records: NDArray[np.float64], log: RunLog, step_ms: float) -> int:
        """Rows ``first ..`` of ``log`` and the plant's state from ``records``, up to and including
        the first sample whose successor state diverged; its events. Returns the samples kept."""
        n = records.shape[0]
        states = records[:, _X]
        bad = np.flatnonzero(diverged(states[1:]))
        kept = int(bad[0]) + 1 if bad.size else n
        rows = slice(first, first + kept)
        for name, columns in _LOGGED:
            getattr(log, name)[rows] = records[:kept, columns]
        log.scalars["w_H"][rows] = records[:kept, _W_H]
        for name, column, ran in _TIMED:  # NaN where the sub-problem did not run, as step by step
            log.scalars[name][rows] = np.where(records[:kept, ran] > 0, records[:kept, column], math.nan)
        log.scalars["step_ms"][rows] = step_ms
        log.n = first + kept
        self.plant.x[:] = states[kept] if kept < n else self._carry[self.layout.parts["x"].slice]
        failed = records[:kept, _RAN] > records[:kept, _OK]  # ran and did not succeed
        if failed.any():
            self._record_events(first, failed)
        return kept

    def _record_events(self, first: int, failed: NDArray[np.bool_]) -> None:
        """The controller's events of these samples (``failed``: per sample, which of SMPC, HMPC, the
        fallback and its retry failed), in the order the step-by-step path records them."""
        backup = self.mpcs["backup"].solver_name
        events = (  # the fused graph knows a failure, not its solver status: daqp's bound test failed
            ("smpc_failed", {"status": "infeasible or failed (daqp)"}),
            ("hmpc_infeasible", {"status": "infeasible (daqp)"}),
            ("fallback_retried", {"status": "infeasible (daqp)", "backup": backup}),
            ("fallback_failed", {"status": "infeasible"}),
        )
        for j in np.flatnonzero(failed.any(axis=1)):
            for (kind, fields), happened in zip(events, failed[j], strict=True):
                if happened:
                    self.controller.pmpc.record(first + int(j), kind, EVENT_DETAILS[kind].format(**fields))
