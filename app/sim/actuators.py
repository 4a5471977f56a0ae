"""A REMUS 100's actuators (``vehicle.actuation``, beyond the paper's fully actuated Eq. 2): a propeller,
four fins and, on ``remus-hover``, four tunnel thrusters, each with its own model and limits; the
controller's generalized force is allocated to them (app.sim.allocation) and the plant gets what
they give. Coefficients and their sources: docs/actuators.md.

Each actuator has an *effort* (what the allocation chooses: the propeller's thrust in N, a fin's angle
in rad, a thruster's force in N), mapped to the generalized force (6,) by the speed-dependent
effectiveness matrix ``B(u_r)`` (:func:`effectiveness`), and a *state* carried from sample to sample
(revolutions in rev/s, angles in rad, forces in N). Over one sample of ``T`` s:

- a fin is a servo with an angle limit and a rate limit: ``delta' = delta + clip(clip(delta_c, +-delta_max)
  - delta, +-rate T)``; its lift is ``c u_r|u_r| delta`` (Prestero's ``Y_uu_delta_r``, ``Z_uu_delta_s``, a
  fin pair's, halved per fin) at its centre of pressure, so at rest it gives nothing;
- the propeller's revolutions follow their command with a first-order lag ``T_n`` within ``+-n_max``;
  its thrust is ``(1 - t) rho D^4 K_T n|n|`` and the roll moment the reaction to its torque ``rho D^5 K_Q
  n|n|`` (Fossen's REMUS 100 propeller at his design advance ratio);
- a tunnel thruster's force follows its command with a first-order lag within ``+-f_max``.

The force of the state reached at the end of the sample acts over the sample, with the fins' lift
at the surge speed through the water at its start: the plant (Eqs. 1-2) gets that force, never the
command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.sim.allocation import allocate
from app.sim.buffered import BufferedBlock
from app.sim.compiled import compiled, shape_key
from app.sim.model import relative_velocity

MAX_ACTUATORS = 9  # a record's actuator columns (remus-hover's nine; NaN beyond an actuation's own)
RHO = 1026.0  # density of sea water (kg/m^3), as Fossen's remus100


@dataclass(frozen=True)
class Propeller:
    """A propeller on the body's x axis (thrust forward for n > 0)."""

    name: str
    D: float  # diameter (m)
    K_T: float  # thrust coefficient (-)
    K_Q: float  # torque coefficient (-)
    t: float  # thrust deduction (-)
    n_max: float  # revolution limit (rev/s)
    T_n: float  # revolution time constant (s)

    @property
    def k_thrust(self) -> float:
        """Thrust per ``n|n|`` (N s^2)."""
        return (1 - self.t) * RHO * self.D**4 * self.K_T

    @property
    def torque_arm(self) -> float:
        """The roll moment on the vehicle per newton of thrust (m; the reaction to the shaft torque)."""
        return -RHO * self.D**5 * self.K_Q / self.k_thrust


@dataclass(frozen=True)
class Fin:
    """A control fin: lift ``c u_r|u_r| delta`` along body axis ``axis`` (1: y, a rudder; 2: z, a stern
    plane) at its centre of pressure ``position`` (m, body frame)."""

    name: str
    c: float  # lift per (m/s)^2 per rad (kg/m): half of a pair's Y_uu_delta_r or Z_uu_delta_s
    axis: int
    position: tuple[float, float, float]


@dataclass(frozen=True)
class Thruster:
    """A tunnel thruster: force ``f`` along ``direction`` (unit, body frame) at ``position`` (m)."""

    name: str
    direction: tuple[float, float, float]
    position: tuple[float, float, float]
    f_max: float  # thrust limit (N)
    T_f: float  # thrust time constant (s)


@dataclass(frozen=True)
class Actuation:
    """A vehicle's actuators (the state's order: propeller, fins, thrusters) and their limits."""

    kind: str
    propeller: Propeller
    fins: tuple[Fin, ...]
    delta_max: float  # fin angle limit (rad)
    fin_rate: float  # fin rate limit (rad/s)
    thrusters: tuple[Thruster, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        return (self.propeller.name, *(f.name for f in self.fins), *(t.name for t in self.thrusters))

    @property
    def n(self) -> int:
        return 1 + len(self.fins) + len(self.thrusters)

    @property
    def fin_states(self) -> range:
        """Where the fins stand in the state, the efforts and the commands (the propeller is first)."""
        return range(1, 1 + len(self.fins))

    @property
    def thruster_states(self) -> range:
        """Where the tunnel thrusters stand in the state, the efforts and the commands (after the fins)."""
        return range(1 + len(self.fins), self.n)

    @property
    def limits(self) -> NDArray[np.float64]:
        """Each actuator's state limit (rev/s, rad, N) (n,)."""
        fins = [self.delta_max] * len(self.fins)
        return np.array([self.propeller.n_max, *fins, *(t.f_max for t in self.thrusters)])

    @property
    def effort_scale(self) -> NDArray[np.float64]:
        """Each effort's full scale (N, rad, N) (n,): what the allocation's regularisation is relative to."""
        fins = [self.delta_max] * len(self.fins)
        p = self.propeller
        return np.array([p.k_thrust * p.n_max**2, *fins, *(t.f_max for t in self.thrusters)])


def _wrench(direction: NDArray[np.float64], position: tuple[float, float, float]) -> NDArray[np.float64]:
    """The generalized force (6,) of a unit force along ``direction`` at ``position``: ``[F; r x F]``."""
    return np.concatenate([direction, np.cross(np.asarray(position), direction)])


def effectiveness(act: Actuation, u_r: ca.SX) -> ca.SX:
    """``B(u_r)`` (6, n): the generalized force per unit effort at the surge speed through the water
    ``u_r`` (m/s)."""
    prop = np.zeros(6)
    prop[0], prop[3] = 1.0, act.propeller.torque_arm
    columns: list[ca.SX] = [ca.SX(ca.DM(prop))]
    for fin in act.fins:
        column = _wrench(np.eye(3)[fin.axis] * fin.c, fin.position)
        columns.append(ca.DM(column) * (u_r * ca.fabs(u_r)))
    columns += [ca.SX(ca.DM(_wrench(np.asarray(t.direction), t.position))) for t in act.thrusters]
    return ca.horzcat(*columns)


def _lag(T: float, time_constant: float) -> float:
    """The share of the way to its command a first-order lag goes in one sample."""
    return 1.0 - math.exp(-T / time_constant)


def reachable(act: Actuation, state: ca.SX, T: float) -> tuple[ca.SX, ca.SX]:
    """The efforts the actuators can reach by the end of the sample from ``state`` (n,), within their
    limits: ``(lower, upper)`` (n,) each."""
    p, n = act.propeller, state[0]
    a = _lag(T, p.T_n)
    n_lo, n_hi = n + a * (-p.n_max - n), n + a * (p.n_max - n)
    lower, upper = [p.k_thrust * n_lo * ca.fabs(n_lo)], [p.k_thrust * n_hi * ca.fabs(n_hi)]
    for j in act.fin_states:
        delta = state[j]
        lower.append(ca.fmax(-act.delta_max, delta - act.fin_rate * T))
        upper.append(ca.fmin(act.delta_max, delta + act.fin_rate * T))
    for j, thruster in zip(act.thruster_states, act.thrusters, strict=True):
        f, a_f = state[j], _lag(T, thruster.T_f)
        lower.append(f + a_f * (-thruster.f_max - f))
        upper.append(f + a_f * (thruster.f_max - f))
    return ca.vertcat(*lower), ca.vertcat(*upper)


def commands(act: Actuation, state: ca.SX, effort: ca.SX, T: float) -> ca.SX:
    """The commands (rev/s, rad, N) (n,) that bring the actuators from ``state`` to ``effort`` (a
    reachable one) by the end of the sample: the propeller's and thrusters' lags inverted."""
    p, n = act.propeller, state[0]
    n_target = ca.sign(effort[0]) * ca.sqrt(ca.fabs(effort[0]) / p.k_thrust)
    out = [ca.fmin(ca.fmax(n + (n_target - n) / _lag(T, p.T_n), -p.n_max), p.n_max)]
    out += [effort[j] for j in act.fin_states]
    for j, thruster in zip(act.thruster_states, act.thrusters, strict=True):
        f_cmd = state[j] + (effort[j] - state[j]) / _lag(T, thruster.T_f)
        out.append(ca.fmin(ca.fmax(f_cmd, -thruster.f_max), thruster.f_max))
    return ca.vertcat(*out)


def advance(act: Actuation, state: ca.SX, command: ca.SX, T: float) -> ca.SX:
    """Each actuator's model over one sample: its state at the end (n,) under ``command`` (n,)."""
    p = act.propeller
    n = state[0]
    out = [n + _lag(T, p.T_n) * (ca.fmin(ca.fmax(command[0], -p.n_max), p.n_max) - n)]
    step = act.fin_rate * T
    for j in act.fin_states:
        delta, target = state[j], ca.fmin(ca.fmax(command[j], -act.delta_max), act.delta_max)
        out.append(delta + ca.fmin(ca.fmax(target - delta, -step), step))
    for j, thruster in zip(act.thruster_states, act.thrusters, strict=True):
        target = ca.fmin(ca.fmax(command[j], -thruster.f_max), thruster.f_max)
        out.append(state[j] + _lag(T, thruster.T_f) * (target - state[j]))
    return ca.vertcat(*out)


def delivered(act: Actuation, state: ca.SX) -> ca.SX:
    """The efforts (N, rad, N) (n,) of the actuators at ``state``."""
    n = state[0]
    return ca.vertcat(act.propeller.k_thrust * n * ca.fabs(n), state[1:])


# Prestero (2001), Table 4.2 and Appendix: a fin pair's lift coefficients and the fins' station
Y_UU_DELTA_R = 9.64  # rudder pair's sway force per u^2 rad (kg/m)
N_UU_DELTA_R = -6.15  # rudder pair's yaw moment per u^2 rad (kg)
Z_UU_DELTA_S = -9.64  # stern-plane pair's heave force per u^2 rad (kg/m)
M_UU_DELTA_S = -6.15  # stern-plane pair's pitch moment per u^2 rad (kg)
X_FIN = N_UU_DELTA_R / Y_UU_DELTA_R  # the fins' centre of pressure aft of the origin, -0.638 m (Prestero's x_fin)
R_FIN = 0.0955 + 0.05  # their distance from the axis (m): the hull's radius and half a 0.10 m span (stated)
DELTA_MAX = math.radians(13.6)  # fin angle limit (Prestero)
FIN_RATE = math.radians(30.0)  # fin rate limit (rad/s): Fossen's 1 s servo at his 30 deg full range

FINS = (
    Fin("rudder_upper", Y_UU_DELTA_R / 2, 1, (X_FIN, 0.0, -R_FIN)),
    Fin("rudder_lower", Y_UU_DELTA_R / 2, 1, (X_FIN, 0.0, R_FIN)),
    Fin("stern_port", Z_UU_DELTA_S / 2, 2, (X_FIN, -R_FIN, 0.0)),
    Fin("stern_starboard", Z_UU_DELTA_S / 2, 2, (X_FIN, R_FIN, 0.0)),
)
# Fossen's remus100 (PythonVehicleSimulator): 0.14 m, Wageningen B3-71.8 at J = 0.6632, 1525 rpm, 1 s
PROPELLER = Propeller("prop", D=0.14, K_T=0.1798, K_Q=0.0312, t=0.1, n_max=1525 / 60, T_n=1.0)
# Tunnel thrusters as on hover-capable torpedo AUVs (Delphin2: two horizontal, two vertical, fore and
# aft); force, station and lag stated for a 0.19 m hull (docs/actuators.md), not a data sheet
TUNNEL_F_MAX, TUNNEL_T = 5.0, 0.2
THRUSTERS = (
    Thruster("tunnel_fore_y", (0.0, 1.0, 0.0), (0.45, 0.0, 0.0), TUNNEL_F_MAX, TUNNEL_T),
    Thruster("tunnel_aft_y", (0.0, 1.0, 0.0), (-0.45, 0.0, 0.0), TUNNEL_F_MAX, TUNNEL_T),
    Thruster("tunnel_fore_z", (0.0, 0.0, 1.0), (0.45, 0.0, 0.0), TUNNEL_F_MAX, TUNNEL_T),
    Thruster("tunnel_aft_z", (0.0, 0.0, 1.0), (-0.45, 0.0, 0.0), TUNNEL_F_MAX, TUNNEL_T),
)
ACTUATIONS = {  # vehicle.actuation's, beside generalized forces; an actuator's name stands for one model
    "remus-fins": Actuation("remus-fins", PROPELLER, FINS, DELTA_MAX, FIN_RATE),
    "remus-hover": Actuation("remus-hover", PROPELLER, FINS, DELTA_MAX, FIN_RATE, THRUSTERS),
}

LIMITS = {name: float(limit) for act in ACTUATIONS.values() for name, limit in zip(act.names, act.limits, strict=True)}


def actuator_step_function(act: Actuation, T: float, weights: tuple[float, ...]) -> ca.Function:
    """``(act, tau_cmd, x, v_c) -> (act_cmd, act_next, act_record, tau)``: one sample of the actuators
    (n,) commanded by the allocation of ``tau_cmd`` (6,; app.sim.allocation, ``weights`` per axis) at
    the state ``x`` (12,) in the current ``v_c`` (3,, NED); ``tau`` (6,) the force they give, the
    record's command and state padded with NaN to :data:`MAX_ACTUATORS`."""
    state, tau_cmd = ca.SX.sym("act", act.n), ca.SX.sym("tau_cmd", 6)
    x, v_c = ca.SX.sym("x", 12), ca.SX.sym("v_c", 3)
    u_r = relative_velocity(x[:6], x[6:], v_c)[0][0]
    B = effectiveness(act, u_r)
    lower, upper = reachable(act, state, T)
    problem = ca.Function("allocation_data", [state, tau_cmd, x, v_c], [B, lower, upper])
    s_state, s_tau, s_x, s_vc = (ca.MX.sym(name, size) for name, size in (("a", act.n), ("t", 6), ("x", 12), ("v", 3)))
    B_mx, lo, hi = problem(s_state, s_tau, s_x, s_vc)
    effort = allocate(B_mx, s_tau, lo, hi, np.asarray(weights), act.effort_scale)
    effort_sx = ca.SX.sym("effort", act.n)
    cmd = commands(act, state, effort_sx, T)
    nxt = advance(act, state, cmd, T)
    pad = ca.DM.nan(MAX_ACTUATORS - act.n)
    after = ca.Function(
        "actuator_response",
        [state, effort_sx, x, v_c],
        [ca.vertcat(cmd, pad), nxt, ca.vertcat(nxt, pad), ca.mtimes(B, delivered(act, nxt))],
    )
    outputs = after(s_state, effort, s_x, s_vc)
    return ca.Function(
        "actuators",
        [s_state, s_tau, s_x, s_vc],
        list(outputs),
        ["act", "tau_cmd", "x", "v_c"],
        ["act_cmd", "act_next", "act_record", "tau"],
    )


def actuator_step(act: Actuation, T: float, weights: tuple[float, ...]) -> ca.Function:
    """:func:`actuator_step_function` compiled (with daqp), built only when its library is missing."""
    key = shape_key(("app.sim.actuators", "app.sim.allocation", "app.sim.model"), act=act, T=T, weights=weights)
    return compiled("actuators", lambda: actuator_step_function(act, T, weights), key)


class Actuators(BufferedBlock):
    """The actuators as a block of the closed loop: their state ``act`` (n,) carried from sample to
    sample, the current ``v_c`` read in place from the plant's own array."""

    PARAMETERS = ("v_c",)
    STATE = ("act",)

    def __init__(self, act: Actuation, T: float, weights: tuple[float, ...], v_c: NDArray[np.float64]) -> None:
        self.actuation = act
        super().__init__(actuator_step(act, T, weights))
        self.buffer.bind_input("v_c", v_c)
