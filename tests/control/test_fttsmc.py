"""FTTSMC (Eqs. 35-42) drives the velocity error to zero within the bound of Eqs. 49 and 53.

In discrete time "zero" is a band: near e = 0 the sampled term ``T C2 sig^r_e(e)`` overshoots, and
the error settles on a period-2 cycle where one step's change ``T C1 |e| + T C2 |e|^(1/2)`` equals
``2 |e|`` (for r_e = 1/2), i.e. ``|e| = (T C2 / (2 - T C1))^2``: 4.5 cm/s in surge at the paper's
T = 0.01 and C2 = 35, 0.03 cm/s at T = 0.001. The test checks both sample times against it.

``fttsmc.discretization = implicit`` (docs/smooth-control.md) removes the cycle: the error falls
onto zero, to round-off, and stays on one side of it, while the explicit form keeps alternating.
"""

import casadi as ca
import numpy as np
import pytest
from numpy.typing import NDArray

from app.config.schema import FTTSMCConfig
from app.control.fttsmc import FTTSMC, implicit_root
from app.sim.model import VehicleModel
from app.sim.params import PAPER_REMUS
from app.sim.plant import Plant
from tests.control.blocks import step

Vector = NDArray[np.float64]
ZERO, UNLIMITED = np.zeros(6), np.full(6, np.inf)
BAND_MARGIN = 1.1  # the band formula neglects the reaching terms k1 s + k2 sig(s)


def lemma1_time(gamma_lin: Vector, gamma_frac: Vector, exponent: Vector, V0: Vector) -> Vector:
    """Eq. 13: settling time of V' <= -l1 V - l2 V^k (per axis)."""
    return np.log((gamma_lin * V0 ** (1 - exponent) + gamma_frac) / gamma_frac) / (gamma_lin * (1 - exponent))


def finite_time_bound(cfg: FTTSMCConfig, e0: Vector) -> Vector:
    """Eq. 53 per axis with no disturbance (t_r = 0, the sigma term vanishes): reaching (Eq. 49)
    plus sliding. Eq. 53's second term prints r_s; the sliding phase (Eq. 52) has exponent r_e."""
    k1, k2, C1, C2 = (np.asarray(getattr(cfg, n), dtype=np.float64) for n in ("k1", "k2", "C1", "C2"))
    r_s, r_e = np.asarray(cfg.r_s, dtype=np.float64), np.asarray(cfg.r_e, dtype=np.float64)
    V0 = e0**2 / 2  # s(0) = e(0): the integrals start at zero
    reach = lemma1_time(2 * k1, 2 ** ((r_s + 1) / 2) * k2, (r_s + 1) / 2, V0)
    slide = lemma1_time(2 * C1, 2 ** ((r_e + 1) / 2) * C2, (r_e + 1) / 2, V0)
    return reach + slide


def discrete_band(cfg: FTTSMCConfig, T: float) -> Vector:
    """Amplitude of the sampled controller's period-2 cycle around e = 0 (module docstring)."""
    C1, C2 = np.asarray(cfg.C1, dtype=np.float64), np.asarray(cfg.C2, dtype=np.float64)
    return (T * C2 / (2 - T * C1)) ** 2


def velocity_errors(cfg: FTTSMCConfig, T: float, duration: float) -> Vector:
    """``nu - nu_r`` (steps, 6) of the FTTSMC on the plant from rest, to a constant ``nu_r``."""
    model = VehicleModel(PAPER_REMUS)
    nu_r = np.array([1.0, 0.5, -0.3, 0.1, 0.05, -0.1])
    plant = Plant(model, T, 16, np.zeros(12))
    ctrl = FTTSMC(model, T, cfg)
    steps = round(duration / T)
    errors = np.empty((steps, 6))
    for k in range(steps):
        errors[k] = plant.nu - nu_r
        tau = step(ctrl, nu=plant.nu, nu_r=nu_r, nu_r_dot=ZERO, tau_d_hat=ZERO, tau_max=UNLIMITED)
        plant.step(tau, np.zeros(6))
    return errors


@pytest.mark.parametrize("T", [0.01, 0.001])
def test_velocity_error_reaches_zero_within_the_finite_time_bound(T):
    cfg = FTTSMCConfig()
    errors = velocity_errors(cfg, T, 10.0)
    steps = errors.shape[0]
    e0 = np.abs(errors[0])
    bound = finite_time_bound(cfg, e0)
    band = BAND_MARGIN * discrete_band(cfg, T)
    for i in range(6):
        outside = np.flatnonzero(np.abs(errors[:, i]) > band[i])
        assert outside.size == 0 or outside[-1] + 1 < steps, f"axis {i}: |e| never stayed within {band[i]:.2e}"
        reached = (outside[-1] + 1) * T if outside.size else 0.0
        assert reached <= bound[i], f"axis {i}: |e| within {band[i]:.2e} from {reached:.2f} s, bound {bound[i]:.2f} s"


def test_implicit_root_solves_its_monotone_equation():
    c, a, b, r = (ca.SX.sym(n) for n in "cabr")
    root = ca.Function("root", [c, a, b, r], [implicit_root(c, a, b, r)])
    for c_, a_, b_ in (
        (1e-12, 0.003, 0.001),
        (1e-6, 0.35, 0.35),
        (0.3, 0.003, 0.001),
        (-2.0, 0.0, 5.0),
        (50.0, 0.3, 0.1),
    ):
        for r_ in (0.05, 0.3, 0.5, 0.7, 0.95):
            x = float(root(c_, a_, b_, r_))
            residual = (1 + a_) * x + b_ * np.sign(x) * abs(x) ** r_ - c_
            assert abs(residual) <= 1e-12 * max(1.0, abs(c_)), f"c={c_} a={a_} b={b_} r={r_}: residual {residual:.1e}"
    assert float(root(0.0, 0.3, 0.1, 0.7)) == 0.0
    near_half = float(root(0.3, 0.003, 0.001, 0.5 + 1e-12))  # Newton, against the closed form of r = 1/2
    assert abs(near_half - float(root(0.3, 0.003, 0.001, 0.5))) <= 1e-9


def test_implicit_discretization_reaches_the_surface_without_the_period_2_cycle():
    T = 0.01
    explicit = velocity_errors(FTTSMCConfig(), T, 10.0)
    implicit = velocity_errors(FTTSMCConfig(discretization="implicit"), T, 10.0)
    band = discrete_band(FTTSMCConfig(), T)
    tail = slice(-100, None)  # the last second
    cycling = np.diff(np.sign(explicit[tail]), axis=0) != 0
    assert cycling.all(), "the explicit form should alternate around e = 0 at every sample"
    assert (np.abs(explicit[tail]) > 0.5 * band).all(), "the explicit cycle should keep its amplitude"
    final = np.abs(implicit[tail]).max(axis=0)
    assert (final <= 1e-4 * band).all(), f"implicit: |e| over the last second {final}, explicit band {band}"
    bound = finite_time_bound(FTTSMCConfig(), np.abs(implicit[0]))
    for i in range(6):
        reached = (np.flatnonzero(np.abs(implicit[:, i]) > 1e-3)[-1] + 1) * T
        assert reached <= bound[i], f"axis {i}: |e| <= 1 mm/s from {reached:.2f} s, bound {bound[i]:.2f} s"


def test_anti_windup_holds_or_bleeds_the_integrals_of_a_saturated_axis():
    """The vehicle held off its reference under a limit every command exceeds: without anti-windup
    the surface integrals grow sample after sample, conditional integration holds them where they
    started, back-calculation bleeds them back so that the command stays near the limit."""
    model = VehicleModel(PAPER_REMUS)
    nu, nu_r = np.zeros(6), np.array([1.0, 0.5, -0.3, 0.1, 0.05, -0.1])
    limit = np.full(6, 1.0)
    final: dict[str, tuple[Vector, Vector]] = {}
    for mode in ("none", "conditional", "back-calculation"):
        ctrl = FTTSMC(model, 0.01, FTTSMCConfig(discretization="implicit", anti_windup=mode))
        for _ in range(200):
            tau = step(ctrl, nu=nu, nu_r=nu_r, nu_r_dot=ZERO, tau_d_hat=ZERO, tau_max=limit)
        final[mode] = ctrl.state["int_e"].copy(), np.abs(tau)
    int_none, tau_none = final["none"]
    assert (np.abs(int_none) > 0.1 * np.abs(nu_r)).all(), f"without anti-windup the integrals wind up: {int_none}"
    int_held, _ = final["conditional"]
    assert np.array_equal(int_held, np.zeros(6)), f"conditional: the integrals move while saturated: {int_held}"
    _, tau_bled = final["back-calculation"]
    assert ((tau_bled < tau_none) & (tau_bled < 10 * limit)).all(), (
        f"back-calculation: |tau_cmd| {tau_bled} against {tau_none} without"
    )
