"""The one typed configuration tree of a run.

Every field carries its unit, its allowed range and a description (in its JSON schema, so a UI can
build forms from it). The tree is made of frozen pydantic dataclasses: they validate on
construction, so an invalid value never reaches the simulator. SI units and radians throughout.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Annotated, Any, Literal, TypeAlias

from pydantic import BeforeValidator, ConfigDict, Field, model_validator
from pydantic.dataclasses import dataclass

from app.config import environment
from app.config.units import Angle, angle

STRICT = ConfigDict(extra="forbid", allow_inf_nan=False)

MAX_DURATION_S = 600.0
MAX_HORIZON = 200


def param(default: Any, unit: str, description: str, **bounds: Any) -> Any:
    """A config field with its unit, description and bounds (``ge``, ``gt``, ``le``, ``lt``)."""
    return Field(default=default, description=description, json_schema_extra={"unit": unit}, **bounds)


def _broadcast(n: int) -> Callable[[Any], Any]:
    """A before-validator that broadcasts a scalar (not a bool) to an ``n``-tuple of floats."""

    def to_tuple(value: Any) -> Any:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return (float(value),) * n
        return value

    return to_tuple


# n-vectors of floats, each entry within its bounds; a scalar is broadcast to all entries.
Vec3Nonneg: TypeAlias = Annotated[
    tuple[Annotated[float, Field(ge=0.0)], ...], Field(min_length=3, max_length=3), BeforeValidator(_broadcast(3))
]
Vec2Current: TypeAlias = Annotated[  # m/s, a horizontal velocity (north, east)
    tuple[Annotated[float, Field(ge=-10.0, le=10.0)], ...],
    Field(min_length=2, max_length=2),
    BeforeValidator(_broadcast(2)),
]
Vec6: TypeAlias = Annotated[
    tuple[Annotated[float, Field()], ...], Field(min_length=6, max_length=6), BeforeValidator(_broadcast(6))
]
Vec6Pos: TypeAlias = Annotated[
    tuple[Annotated[float, Field(gt=0.0)], ...], Field(min_length=6, max_length=6), BeforeValidator(_broadcast(6))
]
Vec6Nonneg: TypeAlias = Annotated[
    tuple[Annotated[float, Field(ge=0.0)], ...], Field(min_length=6, max_length=6), BeforeValidator(_broadcast(6))
]
Vec6Neg: TypeAlias = Annotated[
    tuple[Annotated[float, Field(lt=0.0)], ...], Field(min_length=6, max_length=6), BeforeValidator(_broadcast(6))
]
Vec6Angle: TypeAlias = Annotated[  # rad; each entry, or one for all, may be given as "30deg"
    tuple[Angle, ...], Field(min_length=6, max_length=6), BeforeValidator(_broadcast(6)), BeforeValidator(angle)
]
Vec6Fraction: TypeAlias = Annotated[
    tuple[Annotated[float, Field(gt=0.0, lt=1.0)], ...],
    Field(min_length=6, max_length=6),
    BeforeValidator(_broadcast(6)),
]


@dataclass(frozen=True, config=STRICT)
class VehicleConfig:
    params: Literal["paper", "prestero"] = param(
        "paper", "-", "REMUS parameter set: the paper's Table 1 or Prestero's report (SPEC section 1)"
    )
    substeps: int = param(16, "-", "RK4 sub-steps per control sample (the plant is stiff in sway)", ge=1, le=64)
    tau_max: Vec6Pos | None = param(
        None,
        "N, N m",
        "Actuator limit per axis: the plant applies the commanded force saturated to +-tau_max "
        "(null: unlimited, as in the paper; REMUS-100-class values in docs/actuators.md); under an actuation "
        "other than generalized, what the controller knows of its actuators (anti-windup, increment bounds), "
        "the plant applying what the actuators give",
    )
    actuation: Literal["generalized", "remus-fins", "remus-hover"] = param(
        "generalized",
        "-",
        "generalized: the paper's six generalized forces, clipped at tau_max; remus-fins: a propeller and "
        "four fins (rudders, stern planes) with their own limits, lags and speed-dependent lift, the command "
        "allocated to them by weighted least squares; remus-hover: the same and four tunnel thrusters "
        "(docs/actuators.md)",
    )
    allocation_weights: Vec6Pos = param(
        (1.0,) * 6,
        "1/N^2, 1/(N m)^2",
        "remus-fins, remus-hover: the allocation's weight of each axis' shortfall from the command (surge, "
        "sway, heave, roll, pitch, yaw)",
    )


@dataclass(frozen=True, config=STRICT)
class InitialConfig:
    eta0: Vec6 = param((0.0,) * 6, "m, rad", "Initial pose [x, y, z, phi, theta, psi]")
    nu0: Vec6 = param((0.0,) * 6, "m/s, rad/s", "Initial body velocity [u, v, w, p, q, r]")
    perturbation: float = param(
        environment.perturbation(),
        "m",
        "Added to each of x, y and z of eta0 at launch: a stand-in for another CPU's rounding (a study's "
        "robustness check repeats each run with it; the environment's UUV_PERTURB is its default for "
        "every run of a process, a test suite's)",
        ge=0.0,
        le=environment.PERTURBATION_MAX,
    )

    @property
    def pose(self) -> tuple[float, ...]:
        """The pose at launch: ``eta0`` with :attr:`perturbation` added to x, y and z. (6,)."""
        d = self.perturbation
        return (*(p + d for p in self.eta0[:3]), *self.eta0[3:])


@dataclass(frozen=True, config=STRICT)
class TrajectoryConfig:
    kind: Literal["spiral", "search-dock", "search-dock-literal"] = param(
        "spiral",
        "-",
        "spiral: Eq. 55; search-dock: Eqs. 56-57 with the docking line starting where the search "
        "path ends; search-dock-literal: Eq. 57 as printed (x jumps to 14 m at t_dock)",
    )
    amplitude: float = param(10.0, "m", "Spiral radius / search sinusoid amplitude", gt=0.0, le=1000.0)
    angular_rate: float = param(1.0, "rad/s", "Angular rate of the spiral / search sinusoid", gt=0.0, le=100.0)
    decay: float = param(0.1, "1/s", "Decay rate of the search sinusoid (Eq. 56)", ge=0.0, le=10.0)
    descent_rate: float = param(1.0, "m/s", "Dive rate: z_d = -descent_rate * t", ge=0.0, le=100.0)
    forward_speed: float = param(1.0, "m/s", "Search/docking speed along y (Eqs. 56-57)", ge=0.0, le=100.0)
    t_dock: float = param(14.0, "s", "Time at which the docking line starts (Eq. 57)", gt=0.0, le=MAX_DURATION_S)


@dataclass(frozen=True, config=STRICT)
class DisturbanceConfig:
    kind: Literal["sinusoidal", "none"] = param("sinusoidal", "-", "Eq. 54 sinusoids, or no disturbance")
    amplitude: Vec6Nonneg = param((10.0,) * 6, "N, N m", "Amplitude per axis (Eq. 54: 10; doubled: 20)")
    frequency: float = param(1.0, "rad/s", "Angular frequency (Eq. 54: x = t)", ge=0.0, le=1000.0)
    phases: Vec6Angle = param(
        (0.0, math.pi / 2, math.pi / 3, math.pi / 3 + math.pi / 2, math.pi / 6, math.pi / 6 + math.pi / 2),
        "rad",
        "Phase per axis of tau_d = A sin(w t + phase); Eq. 54's cosines are phases + pi/2",
    )


@dataclass(frozen=True, config=STRICT)
class CurrentConfig:
    speed: float = param(0.0, "m/s", "Ocean current speed, constant and irrotational in NED (0: none)", ge=0.0, le=5.0)
    heading: Angle = param(0.0, "rad", "Direction the current flows to, from north (x) towards east (y)")


@dataclass(frozen=True, config=STRICT)
class NavigationConfig:
    """The acoustic navigation (SPEC sections 4c, 4d); the defaults from datasheets (docs/navigation.md)."""

    kind: Literal["perfect", "acoustic"] = param(
        "perfect", "-", "perfect: the controller sees the true pose; acoustic: USBL fixes, DVL and AHRS (SPEC 4c)"
    )
    usbl_rate: float = param(1.0, "Hz", "USBL fix rate (pings per second; EvoLogics S2C R USBL)", gt=0.0, le=100.0)
    usbl_range_floor: float = param(
        0.01, "m", "USBL range error floor (1 sigma; EvoLogics S2C R: 0.01 m)", ge=0.0, le=10.0
    )
    usbl_range_error: float = param(
        0.001, "-", "USBL range error beyond the floor, fraction of slant range (1 sigma)", ge=0.0, le=0.5
    )
    usbl_bearing_error: Angle = param(
        math.radians(0.1), "rad", "USBL bearing error (1 sigma; EvoLogics S2C R: 0.1 deg)", ge=0.0, le=0.5
    )
    usbl_outlier_rate: float = param(
        0.02, "-", "Share of USBL fixes off by metres (multipath; gated out by usbl_gate)", ge=0.0, le=1.0
    )
    usbl_outlier_error: float = param(3.0, "m", "An outlier's error per axis (1 sigma)", ge=0.0, le=1e3)
    usbl_dropout_rate: float = param(0.05, "-", "Share of USBL pings whose reply is lost", ge=0.0, le=1.0)
    usbl_gate: float = param(
        16.27, "-", "Gate on a fix's squared Mahalanobis distance (16.27: chi-square, 3 dof, 99.9 %)", gt=0.0, le=1e6
    )
    usbl_reset_after: int = param(
        3,
        "-",
        "Fixes rejected by the gate in a row after which the filter takes the next as its position (a reset: "
        "an estimate gone wrong, e.g. on an outlier taken at launch, would otherwise reject every true fix after it)",
        ge=1,
        le=1000,
    )
    dvl_bias: float = param(
        0.001, "m/s", "DVL velocity bias per axis, drawn per run (1 sigma; RDI Workhorse: 0.1 cm/s)", ge=0.0, le=1.0
    )
    dvl_scale_error: float = param(
        0.002, "-", "DVL scale-factor error per axis, drawn per run (1 sigma; RDI Workhorse: 0.2 %)", ge=0.0, le=0.1
    )
    dvl_error: float = param(
        0.003, "m/s", "DVL bottom-track noise per axis and sample (1 sigma; single ping)", ge=0.0, le=1.0
    )
    dvl_water_error: float = param(
        0.01, "m/s", "DVL water-track noise per axis and sample (1 sigma): the current's measure", ge=0.0, le=1.0
    )
    ahrs_heading_bias: Angle = param(
        math.radians(0.5), "rad", "AHRS heading bias, drawn per run (1 sigma; magnetic AHRS: 0.5 deg)", ge=0.0, le=0.5
    )
    ahrs_error: Angle = param(
        math.radians(0.1), "rad", "AHRS attitude noise per angle (1 sigma, at the filter's output)", ge=0.0, le=0.5
    )
    fusion_bandwidth: float = param(
        0.16, "Hz", "Bandwidth of the DVL and AHRS noise in the velocity and attitude fed to the controller "
        "(the inertial filter's crossover: 1 rad/s, Mahony et al. 2008)", gt=0.0, le=1e3,
    )  # fmt: skip
    correction_bandwidth: float = param(
        0.2, "Hz", "Bandwidth at which the filter's corrections (fixes, biases, current) reach the controller",
        gt=0.0, le=1e3,
    )  # fmt: skip
    initial_error: float = param(
        3.0, "m", "Launch position error per axis (1 sigma; the end of a transit), the first estimate drawn from it",
        ge=0.0, le=1e3,
    )  # fmt: skip
    initial_current: Vec2Current = param(
        (0.0, 0.0), "m/s", "The current's first estimate (north, east)", min_length=2, max_length=2
    )
    current_sigma: float = param(0.3, "m/s", "1-sigma of the current's first estimate per axis", gt=0.0, le=10.0)
    seed: int = param(0, "-", "Seed of the navigation noise (numpy Generator)", ge=0)


@dataclass(frozen=True, config=STRICT)
class AttitudeBounds:
    roll_min: Angle = param(-math.pi / 36, "rad", "Lower roll bound", ge=-math.pi / 2, le=math.pi / 2)
    roll_max: Angle = param(math.pi / 36, "rad", "Upper roll bound", ge=-math.pi / 2, le=math.pi / 2)
    pitch_min: Angle = param(-math.pi / 9, "rad", "Lower pitch bound", gt=-math.pi / 2, lt=math.pi / 2)
    pitch_max: Angle = param(math.pi / 9, "rad", "Upper pitch bound", gt=-math.pi / 2, lt=math.pi / 2)

    @model_validator(mode="after")
    def _ordered(self) -> AttitudeBounds:
        if self.roll_min >= self.roll_max:
            raise ValueError(f"roll_min ({self.roll_min}) must be below roll_max ({self.roll_max})")
        if self.pitch_min >= self.pitch_max:
            raise ValueError(f"pitch_min ({self.pitch_min}) must be below pitch_max ({self.pitch_max})")
        return self


@dataclass(frozen=True, config=STRICT)
class ConstraintsConfig:
    search: AttitudeBounds = param(AttitudeBounds(), "rad", "Soft attitude bounds of the search phase (SMPC)")
    docking: AttitudeBounds = param(
        AttitudeBounds(-math.pi / 60, math.pi / 60, -math.pi / 36, math.pi / 36),
        "rad",
        "Hard attitude bounds of the docking phase (HMPC)",
    )
    z_max: float | None = param(
        0.0, "m", "Upper bound on z over the horizon (0: stay below the surface; null: none)", ge=-1e4, le=1e4
    )


@dataclass(frozen=True, config=STRICT)
class PMPCConfig:
    Np: int = param(35, "samples", "Prediction horizon", ge=1, le=MAX_HORIZON)
    Nc: int = param(3, "samples", "Control horizon (inputs beyond it are zero)", ge=1, le=MAX_HORIZON)
    Q: Vec3Nonneg = param((1.0, 1.0, 1.0), "1/m^2", "Position tracking weight, diagonal of Q (Eq. 27)")
    R: Vec6Pos = param((1.0,) * 6, "s^2/m^2, s^2/rad^2", "Input weight, diagonal of R (Eq. 27)")
    P1: float = param(100.0, "-", "SMPC path-following priority (Eq. 28)", gt=0.0, le=1e8)
    P2: float = param(0.001, "-", "SMPC input-cost priority (Eq. 28)", gt=0.0, le=1e8)
    P3: float = param(1.0, "1/rad", "SMPC roll-violation priority (Eq. 28)", ge=0.0, le=1e8)
    P4: float = param(1.0, "1/rad", "SMPC pitch-violation priority (Eq. 28)", ge=0.0, le=1e8)
    u_max: Vec6Pos = param(
        (0.8, 0.2, 0.2, 0.2, 0.2, 0.2), "m/s, rad/s", "Upper bound of the velocity increment per sample"
    )
    u_min: Vec6Neg = param(
        (-0.8, -0.2, -0.2, -0.2, -0.2, -0.2), "m/s, rad/s", "Lower bound of the velocity increment per sample"
    )
    increment_bounds: Literal["fixed", "actuators"] = param(
        "fixed",
        "-",
        "fixed: u_min/u_max as given; actuators (beyond the paper): each axis also within T tau_max_i / M_ii "
        "(vehicle.tau_max, added mass included), what the thrusters can change in one sample (docs/smooth-control.md)",
    )
    infeasible_penalty: float = param(
        1e4, "1/rad", "Slack weight of the exact-penalty fallback when HMPC is infeasible", gt=0.0, le=1e10
    )
    prediction: Prediction = param(
        "frozen-J",
        "-",
        "frozen-J: J(eta) frozen over the horizon, the paper's Eq. 21 (the vehicle crabs); ltv: beyond the "
        "paper, poses rolled out with J at each predicted pose and linearised (SPEC 3b; it turns like a torpedo)",
    )
    roll_weight: float = param(
        0.0, "1/rad^2", "LTV only: weight on the predicted roll (nothing else restores roll under LTV)", ge=0.0, le=1e8
    )
    heading_weight: float = param(
        0.0,
        "1/rad^2",
        "LTV only: weight on pitch and heading toward the path tangent (line of sight; runs slow spirals forward)",
        ge=0.0,
        le=1e8,
    )
    heading_reference: Literal["path", "water"] = param(
        "path",
        "-",
        "LTV only, beyond the paper: the direction heading_weight steers the nose to; path: the path tangent; "
        "water: the path's velocity relative to the water (the tangent less the current.speed/heading, which "
        "the guidance is then told): the crab angle that leaves no sway through the water (docs/smooth-control.md)",
    )
    sway_max: float | None = param(
        None, "m/s", "LTV only: soft bound on |v| over the control horizon (null: none)", gt=0.0, le=100.0
    )
    heave_max: float | None = param(
        None, "m/s", "LTV only: soft bound on |w| over the control horizon (null: none)", gt=0.0, le=100.0
    )
    velocity_bound_penalty: float = param(
        0.0, "s/m", "LTV only: L1 price of sway/heave speed beyond sway_max/heave_max", ge=0.0, le=1e10
    )

    @model_validator(mode="after")
    def _horizons(self) -> PMPCConfig:
        if self.Nc > self.Np:
            raise ValueError(f"Nc ({self.Nc}) must not exceed Np ({self.Np})")
        return self


@dataclass(frozen=True, config=STRICT)
class AllocatorConfig:
    k_T1: int = param(1400, "samples", "Sample at which the transition from SMPC to HMPC starts (Eq. 29)", ge=0)
    k_T2: int = param(1600, "samples", "Sample at which HMPC has fully taken over (Eq. 29)", ge=0)
    trigger: Literal["time", "range"] = param(
        "time",
        "-",
        "time: the transition starts at k_T1; range: at the first sample whose navigated distance to the "
        "docking station is at most signal_range (paper section 2), lasting k_T2 - k_T1 samples (Eq. 31)",
    )
    signal_range: float = param(
        10.0, "m", "range trigger: the docking station's signal range (distance to the station)", gt=0.0, le=1e5
    )

    @model_validator(mode="after")
    def _ordered(self) -> AllocatorConfig:
        if self.k_T2 < self.k_T1:
            raise ValueError(f"k_T2 ({self.k_T2}) must not be before k_T1 ({self.k_T1})")
        return self


@dataclass(frozen=True, config=STRICT)
class FTTSMCConfig:
    C1: Vec6Pos = param((35.0, 26.0, 14.0, 23.0, 35.0, 35.0), "1/s", "Linear integral gain of the surface (Eq. 38)")
    C2: Vec6Pos = param((35.0, 26.0, 14.0, 23.0, 35.0, 35.0), "-", "Fractional integral gain (Eq. 38)")
    k1: Vec6Pos = param((0.3,) * 6, "1/s", "Linear reaching gain (Eq. 42)")
    k2: Vec6Pos = param((0.1,) * 6, "-", "Fractional reaching gain (Eq. 42)")
    r_e: Vec6Fraction = param((0.5,) * 6, "-", "Exponent of sig^r_e in the surface, 0 < r_e < 1 (Eq. 38)")
    r_s: Vec6Fraction = param((0.5,) * 6, "-", "Exponent of sig^r_s in the reaching law, 0 < r_s < 1 (Eq. 42)")
    discretization: Literal["explicit", "implicit"] = param(
        "explicit",
        "-",
        "explicit: Eqs. 41-42 sampled as printed (a period-2 cycle near the surface); implicit: the reaching law "
        "and the sig^r_e(e) term solved by implicit Euler per sample (docs/smooth-control.md)",
    )
    anti_windup: Literal["none", "conditional", "back-calculation"] = param(
        "none",
        "-",
        "none: the paper; conditional: the surface integrals (Eq. 38) hold while an axis saturates under "
        "vehicle.tau_max; back-calculation: they bleed back by the clipped force (docs/smooth-control.md)",
    )
    back_calculation_gain: float = param(
        1.0,
        "-",
        "back-calculation: share of the clipped force the surface integral gives back per sample (1: all)",
        gt=0.0,
        le=1.0,
    )


@dataclass(frozen=True, config=STRICT)
class SMCConfig:
    """Conventional sliding-mode velocity controller of the MPC-SMC baseline (SPEC section 5).

    ``s = e + lam * integral(e)``, ``tau = C nu + D nu + M (nu_r_dot - lam e) - K sat(s / phi)``.
    Defaults (docs/baselines.md): ``lam`` = the FTTSMC's linear surface gain ``C1``, so both sliding
    surfaces impose the same linear error pole; ``K`` = 30 N (N m) = 3x the amplitude of Eq. 54 (1.5x
    the doubled one); ``phi_i = 2 T K_i / M_ii``, so that inside the layer the switching term is a
    linear gain ``K / (M phi) = 1 / (2 T)`` on ``s``, the fastest the sampled loop takes without
    ringing.
    """

    lam: Vec6Pos = param((35.0, 26.0, 14.0, 23.0, 35.0, 35.0), "1/s", "Integral gain lambda of the linear surface")
    K: Vec6Pos = param((30.0,) * 6, "N, N m", "Switching gain; must exceed the disturbance bound |tau_d| per axis")
    phi: Vec6Pos = param(
        (0.0191, 0.0091, 0.0091, 2.43, 0.072, 0.112), "m/s, rad/s", "Boundary-layer width of sat(s / phi)"
    )


@dataclass(frozen=True, config=STRICT)
class NMPCConfig:
    """Traditional nonlinear MPC baseline over the full 6-DOF model (SPEC section 5).

    Horizons and the position weight ``Q`` are the PMPC's (``RunConfig.pmpc``). Default force weight
    (docs/baselines.md): ``R_tau_i = 0.01 R_i (T / M_ii)^2`` with the PMPC's ``R = 1``. A force held
    over one sample changes the velocity by about ``T tau_i / M_ii``, the increment that ``R_i``
    prices in Eq. 27; the factor 0.01 frees the forces the way the PMPC-FTTSMC's unweighted inner
    loop does (with the factor 1 the NMPC lags the spiral by a metre, with 1e-4 ipopt stops converging).
    """

    R_tau: Vec6Nonneg = param(
        (1.0e-9, 2.3e-10, 2.3e-10, 1.6e-5, 1.4e-8, 3.5e-8), "1/N^2, 1/(N m)^2", "Force weight, diagonal"
    )
    tau_max: Vec6Pos | None = param(None, "N, N m", "Symmetric force bound |tau_i| <= tau_max_i; null: unbounded")
    max_iter: int = param(200, "-", "ipopt iteration limit per solve", ge=1, le=100000)
    substeps: int = param(
        2, "-", "RK4 sub-steps per horizon sample in the prediction (2: stable up to ~14 m/s of sway)", ge=1, le=64
    )
    transcription: Literal["collocation", "multiple-shooting"] = param(
        "collocation",
        "-",
        "collocation: Radau IIA, 2 points per sample (fast); multiple-shooting: RK4 of nmpc.substeps (docs/baselines.md)",
    )


@dataclass(frozen=True, config=STRICT)
class ObserverConfig:
    kind: Literal["finite-time", "asymptotic", "none"] = param(
        "finite-time",
        "-",
        "finite-time: FTRBFDO of Eqs. 32-34; asymptotic: the same RBF network without the "
        "finite-time terms (Fig. 20); none: no disturbance estimate",
    )
    a: float = param(0.5, "-", "Gain of sig^m(nu - z) in Eq. 32", gt=0.0, le=1e4)
    b: float = param(0.5, "-", "Gain of sig^n(nu - z) in Eq. 32", gt=0.0, le=1e4)
    m: float = param(0.7, "-", "Exponent 0 < m < 1 of Eq. 32", gt=0.0, lt=1.0)
    n: float = param(1.1, "-", "Exponent n > 1 of Eq. 32", gt=1.0, le=5.0)
    mu1: Vec6Pos = param((500.0, 1100.0, 1100.0, 4.0, 140.0, 90.0), "-", "Learning rate of Proposition 1, per axis")
    mu2: float = param(1e-3, "1/s", "Leakage of Proposition 1", ge=0.0, le=1e3)
    neurons: int = param(7, "-", "Gaussian neurons per axis (r in Eq. 33)", ge=1, le=64)
    tau_span: Vec6Pos = param(
        (5e3, 2e5, 5e4, 50.0, 2e3, 5e3), "N, N m", "Neuron centres spread over +-tau_span in the tau input"
    )
    nu_span: Vec6Pos = param((10.0,) * 6, "m/s, rad/s", "Neuron centres spread over +-nu_span in the nu input")
    width_tau: Vec6Pos = param(
        (1e4, 4e5, 1e5, 100.0, 4e3, 1e4), "N, N m", "Gaussian width in the tau input (sigma in Eq. 33)"
    )
    width_nu: Vec6Pos = param((20.0,) * 6, "m/s, rad/s", "Gaussian width in the nu input (sigma in Eq. 33)")


Prediction = Literal["frozen-J", "ltv"]  # the paper's kinematic prediction, or the LTV one (SPEC 3b)
Fused = Literal["auto", "on", "off"]  # whether pmpc-fttsmc with daqp runs as native batches (app.control.fused)
Evaluation = Literal["compiled", "debug"]  # how a run step by step evaluates a sample (app.control.staged, .debug)
SolverName = Literal["daqp", "qpoases", "osqp", "ipopt"]


@dataclass(frozen=True, config=STRICT)
class SolverConfig:
    name: SolverName = param(
        "daqp", "-", "MPC solver: a QP solver through CasADi (fast path) or ipopt (paper-faithful iterations)"
    )
    max_iter: int = param(1000, "-", "Iteration limit per solve", ge=1, le=100000)
    tol: float = param(1e-8, "-", "Convergence tolerance (ipopt and osqp)", gt=0.0, le=1e-2)
    fused: Fused = param(
        "auto",
        "-",
        "Run the closed loop of pmpc-fttsmc with daqp as native batches of up to 25 samples: equal to the "
        "bit, about twice as fast, every solve still timed. auto: wherever that applies; on: required; off: "
        "step by step",
    )
    evaluation: Evaluation = param(
        "compiled",
        "-",
        "How a sample is evaluated step by step. compiled: as a few native functions; debug: Algorithm 1 "
        "evaluated on numbers (CasADi DM), one component and one solver call at a time, so a breakpoint in "
        "app/control/algorithm1.py stops in it (slow; the same numbers as compiled; never as native batches)",
    )


@dataclass(frozen=True, config=STRICT)
class MetricsConfig:
    settle_fraction: float = param(0.02, "-", "Settling band as a fraction of the initial error", gt=0.0, lt=1.0)
    settle_floor: float = param(0.05, "m", "Smallest settling band", gt=0.0, le=100.0)
    observer_after: float = param(2.0, "s", "Observer RMS error is taken after this time", ge=0.0)
    motion_after: float = param(
        2.0, "s", "Error RMS, sway/heave peaks and median surge are also reported after this time", ge=0.0
    )
    thruster_bandwidth_hz: float = param(
        2.0,
        "Hz",
        "Cut-off of the smoothness measure: the applied force's power above it (what a thruster cannot follow)",
        gt=0.0,
        le=1e4,
    )


@dataclass(frozen=True, config=STRICT)
class DockConfig:
    """The docking station at the end of the docking line and the tolerances of its verdict (SPEC 4c)."""

    funnel_radius: float = param(
        0.4,
        "m",
        "Funnel mouth radius: largest lateral miss from the station's axis at the entry plane",
        gt=0.0,
        le=100.0,
    )
    max_heading_error: Angle = param(
        math.radians(10.0),
        "rad",
        "Largest heading error from the station's axis at the entry plane",
        gt=0.0,
        le=math.pi,
    )
    max_pitch_error: Angle = param(
        math.radians(10.0), "rad", "Largest pitch error from the station's axis at the entry plane", gt=0.0, le=math.pi
    )
    max_speed: float | None = param(None, "m/s", "Largest speed at the entry plane (null: any)", gt=0.0, le=100.0)
    overrun: float = param(
        1.0,
        "m",
        "How far the docking line runs on past the entry plane (the station sits this far before the line's end, "
        "so that a vehicle trailing its reference still crosses the plane)",
        ge=0.0,
        le=1e4,
    )


@dataclass(frozen=True, config=STRICT)
class Edit:
    """One entry of a run's edit schedule: dotted overrides that take effect before sample ``k`` runs,
    as a live edit would (app.config.live says which fields may change mid-run)."""

    k: int = param(..., "-", "Sample from which the overrides apply", ge=1)
    overrides: dict[str, Any] = param(..., "-", 'Dotted fields and their new values, e.g. {"fttsmc.k1": 0.5}')


@dataclass(frozen=True, config=STRICT)
class RunConfig:
    name: str = param("custom", "-", "Scenario name", min_length=1, max_length=100)
    description: str = param("", "-", "What this scenario shows", max_length=2000)
    duration: float = param(20.0, "s", "Simulated time", gt=0.0, le=MAX_DURATION_S)
    T: float = param(0.01, "s", "Control sample time (zero-order hold)", ge=1e-4, le=0.1)
    controller: Literal["pmpc-fttsmc", "mpc", "mpc-smc"] = param(
        "pmpc-fttsmc", "-", "pmpc-fttsmc: the paper's method; mpc and mpc-smc: the paper's baselines"
    )
    solver: SolverConfig = param(SolverConfig(), "-", "MPC solver")
    vehicle: VehicleConfig = param(VehicleConfig(), "-", "Vehicle model")
    initial: InitialConfig = param(InitialConfig(), "-", "Initial state")
    trajectory: TrajectoryConfig = param(TrajectoryConfig(), "-", "Desired trajectory")
    disturbance: DisturbanceConfig = param(DisturbanceConfig(), "-", "Ocean disturbance tau_d")
    current: CurrentConfig = param(CurrentConfig(), "-", "Ocean current (through the relative velocity)")
    navigation: NavigationConfig = param(NavigationConfig(), "-", "What the controller sees of the pose")
    constraints: ConstraintsConfig = param(ConstraintsConfig(), "-", "State bounds per phase")
    pmpc: PMPCConfig = param(PMPCConfig(), "-", "Parallel MPC (kinematics loop)")
    allocator: AllocatorConfig = param(AllocatorConfig(), "-", "Weight allocator (Eqs. 29-31)")
    fttsmc: FTTSMCConfig = param(FTTSMCConfig(), "-", "Finite-time terminal sliding mode (dynamics loop)")
    observer: ObserverConfig = param(ObserverConfig(), "-", "RBF disturbance observer")
    smc: SMCConfig = param(SMCConfig(), "-", "Sliding-mode velocity controller of the mpc-smc baseline")
    nmpc: NMPCConfig = param(NMPCConfig(), "-", "Nonlinear MPC of the mpc baseline")
    metrics: MetricsConfig = param(MetricsConfig(), "-", "Measures")
    dock: DockConfig = param(DockConfig(), "-", "Docking station and its verdict (search-dock trajectories)")
    edits: tuple[Edit, ...] = param(
        (),
        "-",
        "Edit schedule: overrides applied at given samples, in order (a live-edited run records its edits "
        "here, so that running its config again repeats it to the bit)",
    )

    @property
    def steps(self) -> int:
        """Number of control samples in the run."""
        return round(self.duration / self.T)

    @property
    def prescribed_transition_s(self) -> float:
        """Prescribed transition time ``T~ = T k_T2 - T k_T1`` (Eq. 31)."""
        return self.T * (self.allocator.k_T2 - self.allocator.k_T1)

    @property
    def fused(self) -> bool:
        """Whether the closed loop runs as native batches (``solver.fused``; app.control.fused)."""
        applies = (
            self.controller == "pmpc-fttsmc" and self.solver.name == "daqp" and self.solver.evaluation == "compiled"
        )
        return applies and self.solver.fused != "off"  # "on" where it does not apply is refused below

    @model_validator(mode="after")
    def _consistent(self) -> RunConfig:
        if self.solver.fused == "on" and not self.fused:
            raise ValueError(
                "solver.fused = on needs controller pmpc-fttsmc, solver daqp and solver.evaluation compiled "
                f"(got {self.controller}, {self.solver.name}, {self.solver.evaluation}; auto runs the others step "
                "by step)"
            )
        if self.vehicle.actuation != "generalized" and self.controller == "mpc":
            raise ValueError(
                f"vehicle.actuation = {self.vehicle.actuation} needs a controller whose force is allocated after "
                "it (pmpc-fttsmc or mpc-smc): the mpc baseline's NLP optimises generalized forces"
            )
        if self.navigation.kind == "acoustic" and self.controller == "mpc":
            raise ValueError(
                "navigation.kind = acoustic needs a controller with a kinematic MPC (pmpc-fttsmc or mpc-smc)"
            )
        if self.steps < 1:
            raise ValueError(f"duration ({self.duration} s) must cover at least one sample of T ({self.T} s)")
        if self.allocator.trigger == "range" and (
            self.trajectory.kind == "spiral" or self.steps * self.T <= self.trajectory.t_dock
        ):
            raise ValueError(
                "allocator.trigger = range needs a docking station: a search-dock trajectory and a duration "
                f"past trajectory.t_dock ({self.trajectory.t_dock} s), where the docking line starts"
            )
        samples = [edit.k for edit in self.edits]
        if samples != sorted(samples) or (samples and samples[-1] >= self.steps):
            raise ValueError(
                f"edits: the samples k must be in order and below the run's {self.steps} samples (got {samples})"
            )
        return self
