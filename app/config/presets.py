"""The paper's scenarios (SPEC section 6) as named presets."""

from __future__ import annotations

import math
from dataclasses import replace

from app.config.schema import (
    AllocatorConfig,
    AttitudeBounds,
    ConstraintsConfig,
    DisturbanceConfig,
    InitialConfig,
    RunConfig,
    TrajectoryConfig,
)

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

PRESETS: dict[str, RunConfig] = {p.name: p for p in (CASE1, CASE2, CASE2_LITERAL, CASE2_LARGE_DISTURBANCE)}
