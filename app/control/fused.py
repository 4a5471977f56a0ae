"""One compiled call per closed-loop step of the PMPC-FTTSMC (``solver.fused``, daqp only).

Algorithm 1 as one CasADi function: the weight allocator's choice of sub-problems, SMPC and HMPC
with the exact-penalty fallback chain (SPEC section 3), the observer (Eq. 32-34), the FTTSMC
(Eq. 41), the actuator limits and the plant (Eqs. 1-2), evaluated in CasADi's virtual machine
around the same compiled pieces and QP solvers as the step-by-step path, called through one
buffer. Sub-problems whose weight is zero, and fallbacks whose predecessor succeeded, are
skipped (``Function.conditional``). Warm starts (Remark 6) and every other state travel in one
carried vector; gains, weights and bounds are read in place from the component objects' own
arrays, so a live edit applies from the next sample exactly as on the step-by-step path.

What it gives up: a solve's own wall time (only the whole step is timed, as ``step_ms``). The
success of a solve is the test the step-by-step path makes for daqp, in the graph: the returned
point satisfies every bound to ``FEASIBILITY_TOL``; for the second solver of the fallback chain
(qpOASES) the step-by-step path reads the solver's own status instead, so the two paths could
part on a sample where they disagree (none in the tests). tests/control/test_fused.py holds the
two paths to 1e-9 (they agree to the bit), live edits included.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.control.compound import PMPCFTTSMC
from app.control.mpc import FEASIBILITY_TOL, KinematicMPC
from app.sim.buffered import BufferedFunction
from app.sim.plant import Plant
from app.sim.runner import StepInfo


@dataclass(frozen=True)
class _Part:
    """A slice of the carried state vector."""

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


def _solve_block(mpc: KinematicMPC, label: str) -> ca.Function:
    """``(eta, nu_prev, p_ref, nominal, p, lbx, ubx, lbg, ubg, x0, lam_x0, lam_g0) -> (u0, ok, x0',
    lam_x', lam_g')``: one sub-problem solved as :meth:`KinematicMPC.solve` does, with its warm
    start updated (shifted on success, reset on failure, Remark 6)."""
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
    sol = fn(x0=x0, p=ca.vertcat(*parts), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, lam_x0=lam_x0, lam_g0=lam_g0)
    x = sol["x"]
    ok = sol["violation"] <= FEASIBILITY_TOL  # NaN compares false
    n_u = 6 * mpc.Nc
    shifted = ca.vertcat(x[6:n_u], ca.MX.zeros(6), x[n_u:])
    inputs = [eta, nu_prev, p_ref, nominal, p_buf, lbx, ubx, lbg, ubg, x0, lam_x0, lam_g0]
    outputs = [
        x[:6],
        ok,
        ca.if_else(ok, shifted, ca.MX.zeros(mpc.n_x)),
        ca.if_else(ok, sol["lam_x"], lam_x0),
        ca.if_else(ok, sol["lam_g"], lam_g0),
    ]
    return ca.Function(label, inputs, outputs)


class FusedStep:
    """The closed-loop step of a :class:`~app.control.compound.PMPCFTTSMC` and its plant as one call.

    Built from the step-by-step objects, whose arrays keep holding the live parameters; its
    :meth:`step` replaces ``controller.step`` followed by ``plant.step``.
    """

    def __init__(self, controller: PMPCFTTSMC, plant: Plant) -> None:
        self.controller, self.plant = controller, plant
        pmpc = controller.pmpc
        self.mpcs = {"smpc": pmpc.smpc, "hmpc": pmpc.hmpc, "rescue": pmpc.rescue, "backup": pmpc.backup}
        observer = controller.observer
        T, Np = controller.T, controller.Np
        n_W = observer.weights.size if observer is not None else 0
        carry_sizes = {
            "x": 12, "nu_prev": 6, "tau_prev": 6, "z": 6, "W": n_W, "tau_d_hat_prev": 6, "int_e": 6, "int_sig": 6,
        }  # fmt: skip
        for name, mpc in self.mpcs.items():
            carry_sizes.update({f"{name}_x0": mpc.n_x, f"{name}_lam_x0": mpc.n_x, f"{name}_lam_g0": mpc.n_g})
        self.layout = _Layout(carry_sizes)
        carry_in = ca.MX.sym("carry", self.layout.size)
        c = self.layout.split(carry_in)
        p_ref, tau_d, w_H = ca.MX.sym("p_ref", 3 * Np), ca.MX.sym("tau_d", 6), ca.MX.sym("w_H")
        tau_max = ca.MX.sym("tau_max", 6)
        self._bound: list[tuple[ca.MX, NDArray[np.float64]]] = []  # parameters read in place (live edits)

        def bound(name: str, array: NDArray[np.float64]) -> ca.MX:
            sym = ca.MX.sym(name, array.size)
            self._bound.append((sym, array))
            return sym

        eta, nu = c["x"][:6], c["x"][6:]
        carried: dict[str, ca.MX] = {}

        def run(name: str, condition: ca.MX, nominal: ca.MX) -> tuple[ca.MX, ca.MX]:
            mpc = self.mpcs[name]
            block = ca.Function.conditional(f"{name}_if", _solve_block(mpc, f"{name}_block"))
            x0, lam_x0, lam_g0 = c[f"{name}_x0"], c[f"{name}_lam_x0"], c[f"{name}_lam_g0"]
            arrays = mpc.arrays
            u0, ok, x0_next, lam_x, lam_g = block(
                condition, eta, c["nu_prev"], p_ref, nominal,
                *(bound(f"{name}_{key}", arrays[key]) for key in ("p", "lbx", "ubx", "lbg", "ubg")),
                x0, lam_x0, lam_g0,
            )  # fmt: skip
            carried[f"{name}_x0"] = ca.if_else(condition, x0_next, x0)
            carried[f"{name}_lam_x0"] = ca.if_else(condition, lam_x, lam_x0)
            carried[f"{name}_lam_g0"] = ca.if_else(condition, lam_g, lam_g0)
            return u0, ok * condition

        # Algorithm 1: only the sub-controllers with a nonzero weight are solved; then the fallbacks
        s_ran, h_ran = w_H < 1, w_H > 0
        u_S, s_ok = run("smpc", s_ran, c["smpc_x0"][: 6 * pmpc.smpc.Nc])
        nominal = c["hmpc_x0"][: 6 * pmpc.hmpc.Nc]  # the fallbacks linearise where HMPC did
        u_H, h_ok = run("hmpc", h_ran, nominal)
        r_ran = h_ran * (1 - h_ok)
        u_R, r_ok = run("rescue", r_ran, nominal)
        b_ran = r_ran * (1 - r_ok)
        u_B, b_ok = run("backup", b_ran, nominal)
        hard_ok = ca.fmax(h_ok, ca.fmax(r_ok, b_ok))
        u_hard = ca.if_else(h_ok, u_H, ca.if_else(r_ok, u_R, u_B))
        O_p = (1 - w_H) * s_ok * u_S + w_H * hard_ok * u_hard  # Eq. 23 (a failed solve holds the velocity)
        nu_r = c["nu_prev"] + O_p  # Eq. 37

        if observer is not None:
            fn, inputs = observer.function, observer.parameters
            out = fn(
                nu=nu, nu_prev=c["nu_prev"], tau_prev=c["tau_prev"], tau_d_hat_prev=c["tau_d_hat_prev"],
                z=c["z"], W=ca.reshape(c["W"], fn.size_in("W")),
                **{k: ca.reshape(bound(f"observer_{k}", v), fn.size_in(k)) for k, v in inputs.items()},
            )  # fmt: skip
            tau_d_hat, z_next, W_next = out["tau_d_hat"], out["z_next"], ca.vec(out["W_next"])
        else:
            tau_d_hat, z_next, W_next = ca.MX.zeros(6), c["z"], c["W"]
        fttsmc = controller.fttsmc
        out = fttsmc.function(
            nu=nu, nu_r=nu_r, nu_r_dot=O_p / T, tau_d_hat=tau_d_hat, int_e=c["int_e"], int_sig=c["int_sig"],
            **{k: bound(f"fttsmc_{k}", v) for k, v in fttsmc.parameters.items()},
        )  # fmt: skip
        tau_cmd = out["tau"]
        tau = ca.fmin(ca.fmax(tau_cmd, -tau_max), tau_max)  # the actuators (vehicle.tau_max)
        x_next = plant.function(x=c["x"], tau=tau, tau_d=tau_d)["x_next"]
        carried.update(
            {
                "x": x_next, "nu_prev": nu, "tau_prev": tau, "z": z_next, "W": W_next,
                "tau_d_hat_prev": tau_d_hat, "int_e": out["int_e_next"], "int_sig": out["int_sig_next"],
            }
        )  # fmt: skip
        record = ca.vertcat(tau_cmd, tau_d_hat, nu_r, s_ran, s_ok, h_ran, h_ok, r_ran, r_ok, b_ran, b_ok)
        bound_names = [sym.name() for sym, _ in self._bound]
        fn = ca.Function(
            "fused_step",
            [carry_in, p_ref, tau_d, w_H, tau_max, *(sym for sym, _ in self._bound)],
            [self.layout.join(carried), record],
            ["carry", "p_ref", "tau_d", "w_H", "tau_max", *bound_names],
            ["carry_next", "record"],
        )
        self._call = BufferedFunction(fn)
        for name, (_, array) in zip(bound_names, self._bound, strict=True):
            self._call.bind_input(name, array)
        limit = plant.tau_max
        self._call.inputs["tau_max"][:] = math.inf if limit is None else limit
        self._load_state()

    def _load_state(self) -> None:
        """The carried vector from the step-by-step objects' current state."""
        ctrl, parts, carry = self.controller, self.layout.parts, self._call.inputs["carry"]
        values = {"x": self.plant.x, "nu_prev": ctrl.nu_prev, "tau_prev": ctrl.tau_prev}
        if ctrl.observer is not None:
            values.update(ctrl.observer.state)
        values.update(ctrl.fttsmc.state)
        for name, mpc in self.mpcs.items():
            values.update({f"{name}_{key}": value for key, value in mpc.warm_start.items()})
        for name, value in values.items():
            carry[parts[name].slice] = value

    def step(self, k: int, tau_d: NDArray[np.float64]) -> tuple[StepInfo, NDArray[np.float64]]:
        """Sample ``k``: the controller's record and the force applied; the plant's state advances."""
        ctrl, call, parts = self.controller, self._call, self.layout.parts
        inputs = call.inputs
        inputs["p_ref"][:] = ctrl.reference[k + 1 : k + 1 + ctrl.Np].ravel()  # (Np, 3) row-major: (3, Np)
        inputs["tau_d"][:] = tau_d
        w_H = ctrl.pmpc.weight(k)
        inputs["w_H"][0] = w_H
        start = time.perf_counter()
        call()
        step_ms = (time.perf_counter() - start) * 1e3
        record, carry = call.outputs["record"], call.outputs["carry_next"]
        info = StepInfo(
            tau=record[:6].copy(), tau_d_hat=record[6:12].copy(), nu_r=record[12:18].copy(), w_H=w_H, step_ms=step_ms
        )
        s_ran, s_ok, h_ran, h_ok, r_ran, r_ok, b_ran, b_ok = record[18:26]
        if s_ran and not s_ok:
            ctrl.pmpc.record(k, "smpc_failed", "SMPC infeasible or failed (daqp); velocity held")
        if h_ran and not h_ok:
            ctrl.pmpc.record(k, "hmpc_infeasible", "HMPC infeasible (daqp); exact-penalty fallback")
        if r_ran and not r_ok:
            backup = self.mpcs["backup"].solver_name
            ctrl.pmpc.record(k, "fallback_retried", f"fallback infeasible (daqp); retried with {backup}")
        if b_ran and not b_ok:
            ctrl.pmpc.record(k, "fallback_failed", "fallback infeasible; velocity held")
        inputs["carry"][:] = carry
        self.plant.x[:] = carry[parts["x"].slice]
        return info, carry[parts["tau_prev"].slice].copy()
