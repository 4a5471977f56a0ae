"""The paper's scenarios (SPEC section 6) as named presets."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TypedDict

from app.config.schema import (
    AllocatorConfig,
    AttitudeBounds,
    ConstraintsConfig,
    CurrentConfig,
    DisturbanceConfig,
    FTTSMCConfig,
    InitialConfig,
    MetricsConfig,
    NavigationConfig,
    PMPCConfig,
    Prediction,
    RunConfig,
    TrajectoryConfig,
    VehicleConfig,
)

# REMUS-100-class actuator limits per axis (N, N, N, N m, N m, N m), for vehicle.tau_max; derivation and
# sources in docs/actuators.md. The paper's model is fully actuated and unlimited; a REMUS 100 has one
# propeller and two pairs of fins, whose authority at its top speed of 2.5 m/s is about this.
REMUS100_TAU_MAX = (60.0, 45.0, 45.0, 2.0, 30.0, 30.0)
# A disturbance scaled to a REMUS 100 (N, N m per axis, for disturbance.amplitude): a tenth of Eq. 54's
# 10 N / 10 N m, a hundredth in roll, where Eq. 54's 10 N m is five times the roll authority above
# (docs/actuators.md): the honest setting of a REMUS preset.
REMUS100_DISTURBANCE = (1.0, 1.0, 1.0, 0.1, 1.0, 1.0)

_CASE1_BOUNDS = AttitudeBounds(
    roll_min=-math.pi / 18, roll_max=math.pi / 18, pitch_min=-math.pi / 9, pitch_max=math.pi / 9
)

CASE1 = RunConfig(
    name="case1",
    description=(
        "Paper Case 1: spiral of Eq. 55 from eta(0) = [2, 2, 0, 0, 0, 0], roll within +-pi/18, pitch within "
        "+-pi/9, k_T1 = k_T2 = 1500 (step switch from SMPC to HMPC at 15 s), 20 s (the paper gives no "
        "duration). The paper's X_max/X_min pin z to 0; we read them as 'stay below the surface', z <= 0."
    ),
    duration=20.0,
    initial=InitialConfig(eta0=(2.0, 2.0, 0.0, 0.0, 0.0, 0.0)),
    trajectory=TrajectoryConfig(kind="spiral"),
    constraints=ConstraintsConfig(search=_CASE1_BOUNDS, docking=_CASE1_BOUNDS, z_max=0.0),
    allocator=AllocatorConfig(k_T1=1500, k_T2=1500),
)

CASE2 = RunConfig(
    name="case2",
    description=(
        "Paper Case 2, search and docking (Eqs. 56-57) from rest at the origin, 21 s: search bounds roll "
        "+-pi/36, pitch +-pi/9 (soft, SMPC); docking bounds roll +-pi/60, pitch +-pi/36 (hard, HMPC); "
        "transition k_T1 = 1400 to k_T2 = 1600. The docking line starts where the search path ends (x held "
        "at its t = 14 s value); see case2-literal for Eq. 57 as printed."
    ),
    duration=21.0,
    trajectory=TrajectoryConfig(kind="search-dock"),
    constraints=ConstraintsConfig(
        search=AttitudeBounds(
            roll_min=-math.pi / 36, roll_max=math.pi / 36, pitch_min=-math.pi / 9, pitch_max=math.pi / 9
        ),
        docking=AttitudeBounds(
            roll_min=-math.pi / 60, roll_max=math.pi / 60, pitch_min=-math.pi / 36, pitch_max=math.pi / 36
        ),
        z_max=0.0,
    ),
    allocator=AllocatorConfig(k_T1=1400, k_T2=1600),
)

CASE2_LITERAL = replace(
    CASE2,
    name="case2-literal",
    description=(
        "Case 2 with Eq. 57 exactly as printed: at t = 14 s the desired x jumps from about 2.44 m to 14 m, "
        "so the docking phase opens with an 11.6 m step in the reference."
    ),
    trajectory=TrajectoryConfig(kind="search-dock-literal"),
)

CASE2_LARGE_DISTURBANCE = replace(
    CASE2,
    name="case2-large-disturbance",
    description="Case 2 with the disturbance of Eq. 54 doubled (amplitude 20), as in the paper's Figs. 21-23.",
    disturbance=DisturbanceConfig(amplitude=(20.0,) * 6),
)


class _LTVFields(TypedDict):
    """The :class:`PMPCConfig` fields the LTV presets set."""

    prediction: Prediction
    sway_max: float
    heave_max: float
    velocity_bound_penalty: float
    roll_weight: float


# SPEC section 3b: the LTV reading and the prices of the levers it frees (prototype values)
_LTV: _LTVFields = {
    "prediction": "ltv",
    "sway_max": 0.5,
    "heave_max": 1.2,
    "velocity_bound_penalty": 1e4,
    "roll_weight": 1.0,
}
_LTV_NOTE = (
    " Beyond the paper: pmpc.prediction = ltv re-evaluates J along the predicted poses (SPEC 3b), so the MPC "
    "turns the vehicle like a torpedo instead of crabbing; sway and heave are held below 0.5 and 1.2 m/s "
    "(soft, L1 price 1e4) and roll is weighted 1, the two levers LTV frees that nothing else prices."
)

CASE1_LTV = replace(
    CASE1,
    name="case1-ltv",
    description="Case 1 under the LTV reading." + _LTV_NOTE,
    pmpc=PMPCConfig(**_LTV),
)

CASE2_LTV = replace(
    CASE2,
    name="case2-ltv",
    description="Case 2 (search and docking) under the LTV reading." + _LTV_NOTE,
    pmpc=PMPCConfig(**_LTV),
)

REMUS_SPIRAL = replace(
    CASE1,
    name="remus-spiral",
    description=(
        "Beyond the paper: the Case 1 spiral at REMUS speed. Eq. 55 asks for 10 m/s and 1 rad/s, four times what "
        "a REMUS 100 does; angular_rate = descent_rate = 0.25 gives the same 10 m spiral at 2.5 m/s, two loops in "
        "52 s, switch to HMPC at 40 s. LTV reading as in case1-ltv, plus heading_weight = 1 (line of sight along "
        "the path tangent), so that the vehicle runs forward along the slow spiral. Add vehicle.tau_max for "
        "REMUS-100-class actuator limits (docs/actuators.md)."
    ),
    duration=52.0,
    trajectory=TrajectoryConfig(kind="spiral", angular_rate=0.25, descent_rate=0.25),
    pmpc=PMPCConfig(**_LTV, heading_weight=1.0),
    allocator=AllocatorConfig(k_T1=4000, k_T2=4000),
)

# The vehicle's own speed bounds for the kinematic MPC (docs/smooth-control.md section 6): at 2.5 m/s a
# heave of w m/s costs a Munk pitch moment (Z_wdot - X_udot) u w = 86 w N m against 30 N m of fin authority,
# and a sway of v m/s a damping force 66.6 v + 1310 v^2 N against 45 N; at 0.1 m/s 8.6 N m and 20 N.
REMUS100_SPEED_BOUNDS = 0.1  # m/s, pmpc.sway_max and pmpc.heave_max of the REMUS presets

REMUS_SPIRAL_THRUSTERS = replace(
    REMUS_SPIRAL,
    name="remus-spiral-thrusters",
    description=(
        "Beyond the paper: remus-spiral from Case 1's start at rest on REMUS-100-class thrusters "
        "(vehicle.tau_max, docs/actuators.md) under a disturbance scaled to the vehicle (a tenth of Eq. 54, a "
        "hundredth in roll: Eq. 54's roll is five times the roll authority). Tracks to a millimetre after 10 s "
        "with commands beyond the limits in 16 % of the samples (surge, the catch-up from rest), through the "
        "kinematic loop asking only what the vehicle gives: sway and heave held below 0.1 m/s (soft; the Munk "
        "pitch moment of heave and the sway damping exceed the fins' authority beyond a few tenths), velocity "
        "increments within T tau_max / M_ii (pmpc.increment_bounds = actuators), SMPC weights P1 = P2 = 1, the "
        "implicit FTTSMC and conditional anti-windup (docs/smooth-control.md section 6)."
    ),
    vehicle=VehicleConfig(tau_max=REMUS100_TAU_MAX),
    disturbance=DisturbanceConfig(amplitude=REMUS100_DISTURBANCE),
    pmpc=replace(
        REMUS_SPIRAL.pmpc,
        sway_max=REMUS100_SPEED_BOUNDS,
        heave_max=REMUS100_SPEED_BOUNDS,
        P1=1.0,
        P2=1.0,
        increment_bounds="actuators",
    ),
    fttsmc=FTTSMCConfig(discretization="implicit", anti_windup="conditional"),
    metrics=MetricsConfig(motion_after=10.0),
)

REMUS_DOCK = replace(
    CASE2,
    name="remus-dock",
    description=(
        "Beyond the paper: the search-and-docking mission on a REMUS 100 (docs/smooth-control.md section 7). A "
        "40 s search leg (Eq. 56 at REMUS scale: 8 m sweeps decaying at 0.05 1/s, 1.5 m/s along y, diving "
        "0.05 m/s) then a 30 s docking line at 1.5 m/s into the funnel; launched at rest pointing along the path. "
        "REMUS-100-class thrusters and a disturbance scaled to the vehicle as in remus-spiral-thrusters, a "
        "0.2 m/s current across the docking line, acoustic navigation (USBL at the station, DVL, AHRS), the "
        "transition triggered at 30 m from the station (3 s, Eq. 31), the LTV reading with the nose steered "
        "along the path's velocity through the water (pmpc.heading_reference = water: the vehicle crabs 7.6 deg "
        "into the cross current; held on the path tangent it would need 66 N of sway force against 45 N), sway "
        "up to 0.5 m/s (the crab's), heave below 0.1 m/s, increments within the actuators' authority, SMPC "
        "weights P1 = P2 = 1, the implicit FTTSMC and conditional anti-windup. Docked in 200 of 200 runs of a "
        "study over navigation seeds, disturbance phases and current headings, at most 15 mm off the axis "
        "(docs/docking-study.md, made before the navigation of docs/navigation.md: the current known, "
        "white sensor noise)."
    ),
    duration=70.0,
    initial=InitialConfig(eta0=(0.0, 0.0, 0.0, 0.0, 0.0, math.atan2(1.5, 8.0 * 0.1))),  # along the path at t = 0
    trajectory=TrajectoryConfig(
        kind="search-dock",
        amplitude=8.0,
        angular_rate=0.1,
        decay=0.05,
        descent_rate=0.05,
        forward_speed=1.5,
        t_dock=40.0,
    ),
    vehicle=REMUS_SPIRAL_THRUSTERS.vehicle,
    disturbance=REMUS_SPIRAL_THRUSTERS.disturbance,
    current=CurrentConfig(speed=0.2, heading=0.0),
    navigation=NavigationConfig(kind="acoustic"),
    pmpc=replace(REMUS_SPIRAL_THRUSTERS.pmpc, sway_max=0.5, heading_reference="water"),
    allocator=AllocatorConfig(k_T1=4900, k_T2=5200, trigger="range", signal_range=30.0),
    fttsmc=REMUS_SPIRAL_THRUSTERS.fttsmc,
)

# What the fins give at remus-dock's 1.5 m/s (docs/actuators.md): a pair at 13.6 deg, 5.1 N of sway or heave
# and 3.3 N m of pitch or yaw; differentially, about 1.5 N m of roll; the propeller's full thrust, 41 N.
REMUS100_FINS_AT_1_5_MPS = (41.0, 5.0, 5.0, 1.0, 3.3, 3.3)

REMUS_DOCK_FINS = replace(
    REMUS_DOCK,
    name="remus-dock-fins",
    description=(
        "Beyond the paper: remus-dock on a REMUS 100's own actuators (vehicle.actuation = remus-fins, "
        "docs/actuators.md): a propeller and four fins with Prestero's lift, angle limit and a servo rate, the "
        "controller's force allocated to them, the plant given what they give. Steered as a torpedo is, through "
        "its heading and pitch, with existing options only: the kinematic loop sees 10 s ahead (T = 0.1 s, "
        "Np = 100) so that it turns before it moves instead of stopping; sway and heave held below 0.05 m/s (L1 "
        "price 100 s/m); pitch- and yaw-rate increments of 0.01 rad/s a sample (0.1 rad/s^2, a sixth of what the "
        "fins give at 1.5 m/s); vehicle.tau_max what the fins give at 1.5 m/s (anti-windup, increments); roll "
        "weighted in the prediction (roll_weight = 100) and in the allocation, roll, pitch and yaw over sway and "
        "heave (1000, 100, 100 against 0.001); the 3 s transition kept (k_T2 - k_T1 = 30 samples). It runs "
        "forward (surge 0 to 2.2 m/s), the fins within their limits, and ends within metres of the path where "
        "the paper's controller on the same fins ends 100 m off; but it does not dock reliably: 0 of 10 in a "
        "study over navigation seeds and current headings, and this very run docks or not by the rounding "
        "(1e-12 m off its start it misses by 2.3 m). The propeller's torque rolls it half a turn while the "
        "fins have no authority at launch (the paper's model has no righting moment), and on the docking line "
        "the hard roll bound (3 deg) leaves the HMPC infeasible. Measured step by step: docs/actuators.md."
    ),
    T=0.1,
    vehicle=replace(
        REMUS_DOCK.vehicle,
        actuation="remus-fins",
        tau_max=REMUS100_FINS_AT_1_5_MPS,
        allocation_weights=(1.0, 1e-3, 1e-3, 1000.0, 100.0, 100.0),
    ),
    pmpc=replace(
        REMUS_DOCK.pmpc,
        Np=100,
        roll_weight=100.0,
        sway_max=0.05,
        heave_max=0.05,
        velocity_bound_penalty=100.0,
        u_max=(0.8, 0.2, 0.2, 0.2, 0.01, 0.01),
        u_min=(-0.8, -0.2, -0.2, -0.2, -0.01, -0.01),
    ),
    allocator=replace(REMUS_DOCK.allocator, k_T1=490, k_T2=520),  # remus-dock's 3 s transition at T = 0.1 s
)

CASE2_SMOOTH = replace(
    CASE2,
    name="case2-smooth",
    description=(
        "Beyond the paper: Case 2 made smooth (docs/smooth-control.md). fttsmc.discretization = implicit (the "
        "reaching law and the sig^r_e(e) term by implicit Euler: no period-2 cycle) and SMPC weights P1 = 1, "
        "P2 = 1 (the velocity increments no longer dead-beat on their bounds). Neither alone suffices: "
        "chattering_N 7.4e6 (implicit only), 5.0e6 (weights only), 1.3e5 with both, against 1.3e7 for case2 "
        "and 1.4e5 for mpc-smc. It settles later (14.1 s against 5.3 s), 6 mm RMS after settling."
    ),
    pmpc=PMPCConfig(P1=1.0, P2=1.0),
    fttsmc=FTTSMCConfig(discretization="implicit"),
)

PRESETS: dict[str, RunConfig] = {
    p.name: p
    for p in (
        CASE1,
        CASE2,
        CASE2_LITERAL,
        CASE2_LARGE_DISTURBANCE,
        CASE1_LTV,
        CASE2_LTV,
        REMUS_SPIRAL,
        CASE2_SMOOTH,
        REMUS_SPIRAL_THRUSTERS,
        REMUS_DOCK,
        REMUS_DOCK_FINS,
    )
}
