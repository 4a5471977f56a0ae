"""The simulated vehicle: Eqs. 1-2 integrated over one control sample.

``tau`` and ``tau_d`` are held constant over the sample (zero-order hold). The plant applies the
force it is given: beyond the paper, whose model is fully actuated and unlimited, the composition
clips the command per axis at ``vehicle.tau_max``, or ``vehicle.actuation`` models the propeller
and fins that give it (app.sim.actuators), before the plant (app.control.algorithm1). The sway
damping ``Y_v|v|`` makes the plant stiff at the sway speeds the frozen-J MPC produces (SPEC section
1), so each sample is split into ``substeps`` classical RK4 steps; tests/sim/test_plant.py shows
that halving the sub-step changes a closed-loop run by less than its stated tolerance.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.sim.actuators import Actuation, Actuators
from app.sim.buffered import BufferedBlock
from app.sim.compiled import compiled, shape_key
from app.sim.model import VehicleModel, state_derivative
from app.sim.params import VehicleParams


def rk4(f: Callable[[ca.SX], ca.SX], x0: ca.SX, T: float, substeps: int) -> ca.SX:
    """``x(T)`` of ``x_dot = f(x)`` from ``x0`` by ``substeps`` classical RK4 steps."""
    h = T / substeps
    x = x0
    for _ in range(substeps):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def plant_step_function(model: VehicleModel, T: float, substeps: int) -> ca.Function:
    """``x(t+T) = F(x(t), tau, tau_d, v_c)`` with the inputs held over the sample (Eqs. 1-2), in the
    ocean current ``v_c`` (NED, m/s; zero: still water, to the bit of the still-water model)."""
    x0, tau, tau_d, v_c = ca.SX.sym("x", 12), ca.SX.sym("tau", 6), ca.SX.sym("tau_d", 6), ca.SX.sym("v_c", 3)
    x = rk4(lambda x: state_derivative(model.params, x, tau, tau_d, v_c), x0, T, substeps)
    return ca.Function("plant_step", [x0, tau, tau_d, v_c], [x], ["x", "tau", "tau_d", "v_c"], ["x_next"])


def velocity_step_function(model: VehicleModel, T: float, substeps: int) -> ca.Function:
    """``nu(t+T) = F(nu(t), tau_total)``: Eq. 2 alone over one sample (it does not depend on eta)."""
    nu0, tau = ca.SX.sym("nu", 6), ca.SX.sym("tau", 6)
    zero = ca.SX.zeros(6)
    nu = rk4(lambda nu: state_derivative(model.params, ca.vertcat(zero, nu), tau, zero)[6:], nu0, T, substeps)
    return ca.Function("velocity_step", [nu0, tau], [nu], ["nu", "tau"], ["nu_next"])


def plant_step(params: VehicleParams, T: float, substeps: int) -> ca.Function:
    """:func:`plant_step_function` compiled, built only when its library is missing (kept in app.sim.cache):
    one library for every current."""
    key = shape_key(("app.sim.plant", "app.sim.model"), params=params, T=T, substeps=substeps)
    return compiled("plant_step", lambda: plant_step_function(VehicleModel(params), T, substeps), key)


class Plant(BufferedBlock):
    """Advances the vehicle state by one sample ``T``; the state lives in ``self.x`` (12,)."""

    PARAMETERS = ("v_c",)  # the current, read in place; the vehicle shapes the compiled step; its state is x

    def __init__(
        self,
        model: VehicleModel,
        T: float,
        substeps: int,
        x0: NDArray[np.float64],
        tau_max: tuple[float, ...] | None = None,
        current: tuple[float, float, float] | None = None,
        actuation: Actuation | None = None,
        allocation_weights: tuple[float, ...] = (1.0,) * 6,
    ) -> None:
        """``current``: the ocean current's velocity in NED (m/s), None in still water (the step's
        ``v_c`` input, a parameter: one library serves every current). ``actuation``: the propeller,
        fins and thrusters the command is allocated to (app.sim.actuators, with ``allocation_weights``
        per axis); None: the command clipped at ``tau_max``."""
        self.model = model
        self.T = T
        self.tau_max = None if tau_max is None else np.asarray(tau_max, dtype=float)
        super().__init__(plant_step(model.params, T, substeps))
        self.buffer.inputs["v_c"][:] = (0.0, 0.0, 0.0) if current is None else current
        self.x = np.array(x0, dtype=float)
        self.actuators = (
            None if actuation is None else Actuators(actuation, T, allocation_weights, self.buffer.inputs["v_c"])
        )

    @property
    def eta(self) -> NDArray[np.float64]:
        return self.x[:6]

    @property
    def nu(self) -> NDArray[np.float64]:
        return self.x[6:]

    def step(self, tau: NDArray[np.float64], tau_d: NDArray[np.float64]) -> NDArray[np.float64]:
        """Apply ``tau + tau_d`` over ``[t, t + T)`` and return the new state (a view on ``self.x``)."""
        out = self.buffer(x=self.x, tau=tau, tau_d=tau_d)["x_next"]
        self.x[:] = out
        return self.x
