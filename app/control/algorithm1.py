"""Algorithm 1, one sample, written once: the compositions of the PMPC-FTTSMC and of the baselines.

A sample is composed of its components' sample functions: the weight allocator's choice of
sub-problems, the kinematic MPCs with their warm starts (Remark 6) and the fallback chain of SPEC
section 3 (app.control.subproblems), the observer (Eqs. 32-34), the velocity controller (FTTSMC,
Eq. 41, or the baseline's SMC), the actuators and the plant (Eqs. 1-2); the ``mpc`` baseline's NLP
takes the place of both loops. An :class:`Evaluation` decides what the operations are: CasADi
symbols traced into the native batch (app.control.fused) or into compiled stages cut at the solves
(app.control.staged), or numbers, one call at a time (app.control.debug: where a breakpoint here
stops). What differs per sample (a sub-problem skipped, a fallback whose predecessor succeeded) is
a flag of the composition (``select`` for a choice, products with 0/1 flags for the chain); the
evaluation decides how to skip.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import NamedTuple, Protocol

from app.control.arithmetic import Arithmetic, Value
from app.control.layout import Layout
from app.control.subproblems import WARM_START, Chain, SubProblem
from app.sim.actuators import MAX_ACTUATORS
from app.sim.navigation import NOISE

State = Mapping[str, Value]  # what a sample carries to the next, by name (app.control.composition.carried)

VECTORS = {"x": 12, "tau_cmd": 6, "tau": 6, "tau_d_hat": 6, "nu_cmd": 6, "eta_hat": 6, "v_c_hat": 3, "nav_sigma": 3}
VECTORS.update(dict.fromkeys(("act_cmd", "act"), MAX_ACTUATORS))  # (the actuators', NaN under generalized forces)
SCALARS = (  # a sample's record: its vectors, its scalars (the allocator's among them) and its sub-problems'
    "w_H", "solve_ms_S", "solve_ms_H", "iter_S", "iter_H", "phase", "station_distance", "triggered", "usbl_fix",
    "usbl_d2",
)  # fmt: skip  # flags (app.control.subproblems.Chain.flags)


class Solve(NamedTuple):
    """One sub-problem's outcome in a sample; all zero where it did not run."""

    x: Value  # the solver's point (n_x,)
    lam_x: Value
    lam_g: Value
    ok: Value  # ran and succeeded (1/0)
    solve_ms: Value
    iterations: Value  # NaN where the solver reports none (daqp)
    u0: Value  # the first increment u(k|k), x[:6]


class Inputs(NamedTuple):
    """What a sample reads besides its state: ``p_d(k+1 .. k+Np)`` (3 Np,: x, y, z of each sample in
    turn), the disturbance (6,), the sample's number ``k``, the actuator limit (6,; inf where unlimited)
    and the navigation's noise (app.sim.navigation.NOISE,; empty under perfect navigation)."""

    p_ref: Value
    tau_d: Value
    k: Value
    tau_max: Value
    nav: Value


def inputs_layout(Np: int, navigation: bool) -> Layout:
    """:class:`Inputs` as the parts of one vector, each of its size (the noise's only under navigation)."""
    sizes = (3 * Np, 6, 1, 6, NOISE if navigation else 0)
    return Layout(dict(zip(Inputs._fields, sizes, strict=True)))


class Evaluation(Arithmetic, Protocol):
    """How a composition is evaluated (on CasADi symbols: app.control.fused, app.control.staged)."""

    def solve(
        self, name: str, ran: Value, eta: Value, nu_prev: Value, p_ref: Value, nominal: Value, water: Value | None
    ) -> Solve:
        """Kinematic MPC ``name`` where ``ran`` (skipped otherwise: a zero :class:`Solve`), warm started
        from the state (Remark 6), its LTV prediction linearised around ``nominal``, its heading target
        allowing for the current ``water`` (3,; None: as configured)."""
        ...

    def call(self, name: str, **inputs: Value) -> dict[str, Value]:
        """Block ``name``'s sample function (observer, fttsmc, smc, plant) on ``inputs`` and its
        parameters (gains, weights: read in place, so a live edit applies from the next sample)."""
        ...

    def where(self, condition: Value, changes: Callable[[], dict[str, Value]]) -> dict[str, Value]:
        """The carried state's entries ``changes()`` where ``condition`` holds, and as they were elsewhere."""
        ...


@dataclass(frozen=True)
class Shapes:
    """What shapes a composition: its sub-problems and each one's increments, the sample time, an
    observer or none, a navigation estimate or the true pose."""

    chain: Chain
    n_u: Mapping[str, int]  # increments per sub-problem, 6 Nc
    T: float
    observer: bool
    navigation: bool = False


def next_warm_start(
    ops: Arithmetic, ok: Value, x: Value, lam_x: Value, lam_g: Value, warm: Mapping[str, Value], n_u: int
) -> tuple[Value, Value, Value]:
    """Remark 6: the next ``(x0, lam_x0, lam_g0)`` of a sub-problem that ran. After a solve that
    succeeded, the rest of its point ``x`` shifted by one sample (the slacks, which cover the whole
    horizon, kept) and its multipliers; after one that failed, a cold primal start and the ``warm``
    multipliers as they were. ``n_u`` = 6 Nc increments lead ``x``."""
    x0, lam_x0, lam_g0 = warm["x0"], warm["lam_x0"], warm["lam_g0"]
    shifted = ops.concat(x[6:n_u], ops.zeros(6), x[n_u:])
    return ops.select(ok, shifted, ops.zeros(x0.shape[0])), ops.select(ok, lam_x, lam_x0), ops.select(ok, lam_g, lam_g0)


def _warm_started(
    ev: Evaluation, row: SubProblem, shapes: Shapes, ran: Value, sol: Solve, state: State
) -> dict[str, Value]:
    """Sub-problem ``row``'s next warm start (:func:`next_warm_start`) as carried state, where it ran."""

    def changes() -> dict[str, Value]:
        warm = dict(zip(WARM_START, (state[carried] for carried in row.warm), strict=True))
        values = next_warm_start(ev, sol.ok, sol.x, sol.lam_x, sol.lam_g, warm, shapes.n_u[row.name])
        return dict(zip(row.warm, values, strict=True))

    return ev.where(ran, changes)


class Kinematics(NamedTuple):
    """A kinematics loop's outcome: the increment ``O`` (6,) and the record of its solves (SMPC's,
    then HMPC's with its fallbacks)."""

    O: Value
    solve_ms: tuple[Value, Value]
    iterations: tuple[Value, Value]
    flags: dict[str, Value]


def hard_chain(
    ev: Evaluation, shapes: Shapes, ran: Value, state: State, carried: dict[str, Value], p_ref: Value, seen: Seen
) -> Kinematics:
    """HMPC (Eq. 27) where ``ran``; if it fails, the exact-penalty fallback (the soft form with the
    same bounds), then the same problem with the second solver (SPEC section 3); when every one
    fails, the increment is zero: the velocity is held. Under LTV the fallbacks linearise where
    HMPC did. Their solve times and iterations add up; their warm starts go into ``carried``. ``seen``
    is what the controller sees (:func:`navigated`)."""
    link_ran = ran
    nu_prev = state["nu_prev"]
    hmpc = shapes.chain.role("hard")
    nominal = state[hmpc.warm[0]][: shapes.n_u[hmpc.name]]  # its shifted previous increments (LTV)
    O, solve_ms, iterations, flags = ev.zeros(6), 0.0, 0.0, {}
    solves = []
    for row in shapes.chain.hard:
        sol = ev.solve(row.name, link_ran, seen.eta, nu_prev, p_ref, nominal, seen.water)
        carried.update(_warm_started(ev, row, shapes, link_ran, sol, state))
        flags[row.ran], flags[row.ok] = link_ran, sol.ok
        solve_ms, iterations = solve_ms + sol.solve_ms, iterations + sol.iterations
        solves.append(sol)
        link_ran = link_ran * (1 - sol.ok)  # the next link runs where this one ran and failed
    for sol in reversed(solves):  # the first that succeeded
        O = ev.select(sol.ok, sol.u0, O)
    return Kinematics(O, (0.0, solve_ms), (0.0, iterations), flags)


def allocate(ev: Evaluation, state: State, carried: dict[str, Value], k: Value, position: Value) -> dict[str, Value]:
    """The weight allocator at sample ``k`` (Eqs. 29-31, app.control.allocator) for the ``position`` the
    controller sees (3,): ``w_H``, the phase, the distance to the station and whether the range trigger
    fired; its trigger carried on."""
    called = ev.call("allocator", k=k, k_T1=state["k_T1"], position=position)
    out = {name: value[0] for name, value in called.items()}  # its outputs are scalars, of shape (1,) on numbers
    carried["k_T1"] = out["k_T1_next"]
    return {
        "w_H": out["w_H"],
        "phase": out["phase"],
        "station_distance": out["distance"],
        "triggered": out["triggered"],
    }


def pmpc(
    ev: Evaluation, shapes: Shapes, state: State, carried: dict[str, Value], inputs: Inputs, seen: Seen, w_H: Value
) -> Kinematics:
    """The PMPC (Eqs. 23-31) from what the controller sees (``seen``): SMPC where ``w_H < 1``, HMPC
    and its fallbacks where ``w_H > 0`` (Algorithm 1), blended ``O_p = w_S O_S + w_H O_H`` (Eq. 23;
    a failed SMPC holds its share)."""
    s_ran, row = w_H < 1, shapes.chain.role("soft")
    nu_prev = state["nu_prev"]
    nominal = state[row.warm[0]][: shapes.n_u[row.name]]
    smpc = ev.solve(row.name, s_ran, seen.eta, nu_prev, inputs.p_ref, nominal, seen.water)
    carried.update(_warm_started(ev, row, shapes, s_ran, smpc, state))
    hard = hard_chain(ev, shapes, w_H > 0, state, carried, inputs.p_ref, seen)
    O_S = ev.select(smpc.ok, smpc.u0, ev.zeros(6))
    O_p = (1 - w_H) * O_S + w_H * hard.O
    flags = {row.ran: s_ran, row.ok: smpc.ok, **hard.flags}
    solve_ms, iterations = (smpc.solve_ms, hard.solve_ms[1]), (smpc.iterations, hard.iterations[1])
    return Kinematics(O_p, solve_ms, iterations, flags)


def pmpc_fttsmc_sample(
    ev: Evaluation, shapes: Shapes, state: State, inputs: Inputs
) -> tuple[dict[str, Value], dict[str, Value]]:
    """One sample of the PMPC-FTTSMC and the plant: ``(carried state, record)``."""
    carried: dict[str, Value] = {}
    seen = navigated(ev, shapes, state, carried, inputs)
    phase = {**allocate(ev, state, carried, inputs.k, seen.eta[:3]), **seen.scalars}
    w_H = phase["w_H"]
    kin = pmpc(ev, shapes, state, carried, inputs, seen, w_H)
    nu, nu_prev = seen.nu, state["nu_prev"]
    nu_r, nu_r_dot = _reference(shapes, state, kin.O)
    if shapes.observer:
        out = ev.call(
            "observer", nu=nu, nu_prev=nu_prev, tau_prev=state["tau_prev"],
            tau_d_hat_prev=state["tau_d_hat_prev"], z=state["z"], W=state["W"],
        )  # fmt: skip
        tau_d_hat = out["tau_d_hat"]
        carried.update({"z": out["z_next"], "W": out["W_next"], "tau_d_hat_prev": tau_d_hat})
    else:
        tau_d_hat = ev.zeros(6)
    out = ev.call(
        "fttsmc", nu=nu, nu_r=nu_r, nu_r_dot=nu_r_dot, tau_d_hat=tau_d_hat,
        int_e=state["int_e"], int_sig=state["int_sig"], tau_max=inputs.tau_max,
    )  # fmt: skip
    carried.update({"int_e": out["int_e_next"], "int_sig": out["int_sig_next"]})
    record = _actuated(ev, state, carried, inputs, out["tau"], tau_d_hat, nu_r, seen)
    carried.update({"nu_prev": nu, "tau_prev": record["tau"]})  # the observer's input: the force applied
    return carried, _record(ev, {**record, **phase}, kin, w_H < 1, w_H > 0, w_H)


def mpc_smc_sample(
    ev: Evaluation, shapes: Shapes, state: State, inputs: Inputs
) -> tuple[dict[str, Value], dict[str, Value]]:
    """One sample of the MPC-SMC baseline (SPEC section 5) and the plant: HMPC and its fallbacks on
    every sample, ``nu_r = nu(k-1) + O_H`` (Eq. 37), the SMC, no observer (``tau_d_hat`` NaN); the hard
    bounds those of the phase (app.control.phase_bounds)."""
    carried: dict[str, Value] = {}
    seen = navigated(ev, shapes, state, carried, inputs)
    phase = {**allocate(ev, state, carried, inputs.k, seen.eta[:3]), **seen.scalars}
    ev.call("bounds", docking=phase["phase"] > 0)
    hard = hard_chain(ev, shapes, 1, state, carried, inputs.p_ref, seen)
    kin = hard
    nu_r, nu_r_dot = _reference(shapes, state, kin.O)
    out = ev.call("smc", nu=seen.nu, nu_r=nu_r, nu_r_dot=nu_r_dot, int_e=state["int_e"])
    carried.update({"int_e": out["int_e_next"], "nu_prev": seen.nu})
    no_estimate = ev.zeros(6) + math.nan
    vectors = _actuated(ev, state, carried, inputs, out["tau"], no_estimate, nu_r, seen)
    return carried, _record(ev, {**vectors, **phase}, kin, 0, 1, 1.0)


def nmpc_sample(
    ev: Evaluation, shapes: Shapes, state: State, inputs: Inputs
) -> tuple[dict[str, Value], dict[str, Value]]:
    """One sample of the traditional MPC baseline (SPEC section 5) and the plant: the forces of one
    NLP over the vehicle model (app.control.nmpc; numbers only), no observer, no weight (the allocator
    only says the phase, whose hard bounds the NLP holds); it sees the true pose."""
    carried: dict[str, Value] = {}
    truth = _truth(ev, state)
    phase = {**allocate(ev, state, carried, inputs.k, state["x"][:3]), **truth.scalars}
    ev.call("bounds", docking=phase["phase"] > 0)
    out = ev.call("nmpc", x=state["x"], p_ref=inputs.p_ref)
    nan = math.nan
    no_estimate = ev.zeros(6) + nan
    kin = Kinematics(ev.zeros(6), (nan, out["solve_ms"]), (nan, out["iterations"]), {})
    vectors = _actuated(ev, state, carried, inputs, out["tau"], no_estimate, out["nu_r"], truth)
    return carried, _record(ev, {**vectors, **phase}, kin, 0, 1, nan)


class Seen(NamedTuple):
    """What the controller sees at a sample (:func:`navigated`)."""

    eta: Value  # the pose (6,)
    nu: Value  # the body velocity (6,)
    water: Value | None  # the current its heading target allows for (3,; None: the configured one)
    v_c_hat: Value  # the current's estimate (3,; NaN under perfect navigation: the record is filled with the truth)
    sigma: Value  # the position estimate's 1-sigma per axis (3,; zero under perfect navigation)
    scalars: dict[str, Value]  # usbl_fix (app.sim.navigation's codes; NaN: perfect) and usbl_d2 (NaN: no fix)


def _truth(ev: Evaluation, state: State) -> Seen:
    """Perfect navigation: the true pose and velocity, the configured current."""
    nan = math.nan
    return Seen(state["x"][:6], state["x"][6:], None, ev.zeros(3) + nan, ev.zeros(3), {"usbl_fix": nan, "usbl_d2": nan})


def navigated(ev: Evaluation, shapes: Shapes, state: State, carried: dict[str, Value], inputs: Inputs) -> Seen:
    """What the controller sees at this sample: the truth, or the acoustic navigation's estimates
    (app.sim.navigation), whose state goes into ``carried``."""
    if not shapes.navigation:
        return _truth(ev, state)
    out = ev.call("navigation", x=state["x"], noise=inputs.nav, nav=state["nav"])
    carried["nav"] = out["nav_next"]
    scalars = {"usbl_fix": out["fix"][0], "usbl_d2": out["d2"][0]}
    return Seen(out["eta_hat"], out["nu_hat"], out["water"], out["v_c_hat"], out["sigma"], scalars)


def _reference(shapes: Shapes, state: State, O: Value) -> tuple[Value, Value]:
    """Eq. 37: the dynamics loop's reference ``nu_r(k) = nu(k-1) + O(k)`` and ``nu_r_dot = O(k) / T``."""
    return state["nu_prev"] + O, O / shapes.T


def _actuated(
    ev: Evaluation,
    state: State,
    carried: dict[str, Value],
    inputs: Inputs,
    tau_cmd: Value,
    tau_d_hat: Value,
    nu_cmd: Value,
    seen: Seen,
) -> dict[str, Value]:
    """The actuators and the plant over the sample (Eqs. 1-2): the state carried on; the record's
    vectors (``nu_cmd`` the velocity commanded, ``seen`` what the controller saw). The actuators are
    the command clipped per axis at ``vehicle.tau_max``, or, where their state is carried
    (``vehicle.actuation``), the propeller, fins and thrusters the command is allocated to
    (app.sim.actuators): the plant gets what they give."""
    x = state["x"]
    if "act" in state:
        out = ev.call("actuators", act=state["act"], tau_cmd=tau_cmd, x=x)
        tau, act_cmd, act = out["tau"], out["act_cmd"], out["act_record"]
        carried["act"] = out["act_next"]
    else:
        tau = ev.clip(tau_cmd, inputs.tau_max)
        act_cmd = act = ev.zeros(MAX_ACTUATORS) + math.nan
    x_next = ev.call("plant", x=x, tau=tau, tau_d=inputs.tau_d)["x_next"]
    carried["x"] = x_next
    vectors = {"x": x, "tau_cmd": tau_cmd, "tau": tau, "tau_d_hat": tau_d_hat, "nu_cmd": nu_cmd, "eta_hat": seen.eta}
    return {**vectors, "v_c_hat": seen.v_c_hat, "nav_sigma": seen.sigma, "act_cmd": act_cmd, "act": act}


def _record(
    ev: Evaluation, vectors: dict[str, Value], kin: Kinematics, s_ran: Value, h_ran: Value, w_H: Value
) -> dict[str, Value]:
    """A sample's record: ``vectors`` (and the allocator's scalars), ``w_H``, solve times and iterations
    NaN where the sub-problem did not run."""
    (ms_S, ms_H), (it_S, it_H), nan = kin.solve_ms, kin.iterations, math.nan
    return {
        **vectors,
        "w_H": w_H,
        "solve_ms_S": ev.select(s_ran, ms_S, nan),
        "solve_ms_H": ev.select(h_ran, ms_H, nan),
        "iter_S": ev.select(s_ran, it_S, nan),
        "iter_H": ev.select(h_ran, it_H, nan),
        **kin.flags,
    }
