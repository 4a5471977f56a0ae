"""REMUS vehicle parameters (paper Table 1), kept as data with units.

Two parameter sets are offered (SPEC section 1): the paper's Table 1 as printed (the default) and
Prestero's REMUS report, which differs in two entries (``N_rdot`` and ``M_qq``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace


@dataclass(frozen=True)
class VehicleParams:
    """Rigid-body, added-mass and damping coefficients of Eqs. 6-9."""

    name: str
    m: float  # mass (kg)
    I_xx: float  # roll moment of inertia (kg m^2)
    I_yy: float  # pitch moment of inertia (kg m^2)
    I_zz: float  # yaw moment of inertia (kg m^2)
    X_udot: float  # surge added mass (kg)
    Y_vdot: float  # sway added mass (kg)
    Z_wdot: float  # heave added mass (kg)
    K_pdot: float  # roll added inertia (kg m^2/rad)
    M_qdot: float  # pitch added inertia (kg m^2/rad)
    N_rdot: float  # yaw added inertia (kg m^2/rad)
    X_u: float  # linear surge damping (N s/m)
    Y_v: float  # linear sway damping (N s/m)
    Z_w: float  # linear heave damping (N s/m)
    K_p: float  # linear roll damping (N m s/rad)
    M_q: float  # linear pitch damping (N m s/rad)
    N_r: float  # linear yaw damping (N m s/rad)
    X_uu: float  # quadratic surge damping (N s^2/m^2)
    Y_vv: float  # quadratic sway damping (N s^2/m^2)
    Z_ww: float  # quadratic heave damping (N s^2/m^2)
    K_pp: float  # quadratic roll damping (N m s^2/rad^2)
    M_qq: float  # quadratic pitch damping (N m s^2/rad^2)
    N_rr: float  # quadratic yaw damping (N m s^2/rad^2)
    W: float  # weight (N)
    B: float  # buoyancy (N)
    r_g: tuple[float, float, float]  # centre of gravity in the body frame (m)
    r_b: tuple[float, float, float]  # centre of buoyancy in the body frame (m)


PAPER_REMUS = VehicleParams(
    name="paper",
    m=30.4791,
    I_xx=0.177,
    I_yy=3.45,
    I_zz=3.45,
    X_udot=-0.93,
    Y_vdot=-35.5,
    Z_wdot=-35.5,
    K_pdot=-0.0704,
    M_qdot=-4.88,
    N_rdot=-1.93,
    X_u=-13.5,
    Y_v=-66.6,
    Z_w=-66.6,
    K_p=-0.2,
    M_q=-6.87,
    N_r=-6.87,
    X_uu=-1.62,
    Y_vv=-1310.0,
    Z_ww=-131.0,
    K_pp=-0.13,
    M_qq=-94.0,
    N_rr=-94.0,
    W=306.0,
    B=306.0,
    r_g=(0.0, 0.0, 0.0),
    r_b=(0.0, 0.0, 0.0),
)

PRESTERO_REMUS = replace(PAPER_REMUS, name="prestero", N_rdot=-4.88, M_qq=-188.0)

VEHICLES: dict[str, VehicleParams] = {p.name: p for p in (PAPER_REMUS, PRESTERO_REMUS)}
