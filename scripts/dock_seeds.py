"""Seeded runs of a docking preset over navigation seeds, disturbance phases and current headings.

``python -m scripts.dock_seeds remus-dock --runs 24`` prints one row per run and the totals that
docs/smooth-control.md section 7 quotes. Run ``i`` (0-based, chosen by rule, not by outcome) has
``navigation.seed = i``, the six disturbance phases drawn uniform on [0, 2 pi) from
``numpy.random.default_rng(i)`` and ``current.heading = 2 pi (i mod headings) / headings``: the
current is compiled into the plant, so each distinct heading costs one build, and a few headings
cover every direction relative to the docking line. The thrusters are judged on the commanded
force (the applied one is clipped by construction): the worst axis's share of samples commanded
beyond ``vehicle.tau_max``, over the run and over the docking phase.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from app.config.loader import load_config
from app.sim.phases import Phase
from app.simulate import RunResult, simulate


def overrides(i: int, headings: int) -> dict[str, object]:
    """The varied fields of run ``i``."""
    phases = np.random.default_rng(i).uniform(0.0, 2 * math.pi, 6)
    return {
        "navigation.seed": i,
        "disturbance.phases": [float(p) for p in phases],
        "current.heading": 2 * math.pi * (i % headings) / headings,
    }


def saturation(result: RunResult, docking: bool) -> float:
    """The worst axis's fraction of samples whose command was beyond the limit (docking phase only if asked)."""
    log = result.log
    n = log.n
    beyond = log.tau_cmd[:n] != log.tau[:n]
    if docking:
        beyond = beyond[log.phase[:n] == Phase.DOCKING]
    return float(beyond.mean(axis=0).max()) if beyond.size else 0.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("preset")
    parser.add_argument("--runs", type=int, default=24)
    parser.add_argument("--headings", type=int, default=8, help="current headings, evenly spaced")
    args = parser.parse_args(argv)
    docked, within, started = 0, 0, time.perf_counter()
    print("run | docked | miss m | heading err deg | pitch err deg | saturated (run) | saturated (docking) | reason")
    for i in range(args.runs):
        result = simulate(load_config(args.preset, overrides(i, args.headings)))
        m = result.metrics
        whole, final = saturation(result, False), saturation(result, True)
        docked += bool(m["docked"])
        within += whole <= 0.2
        miss = "-" if m["dock_miss_m"] is None else f"{m['dock_miss_m']:.3f}"
        heading = "-" if m["dock_heading_error_rad"] is None else f"{math.degrees(m['dock_heading_error_rad']):.1f}"
        pitch = "-" if m["dock_pitch_error_rad"] is None else f"{math.degrees(m['dock_pitch_error_rad']):.1f}"
        print(f"{i} | {m['docked']} | {miss} | {heading} | {pitch} | {whole:.3f} | {final:.3f} | {m['dock_reason']}")
        sys.stdout.flush()
    print(
        f"docked {docked}/{args.runs}; worst axis saturated in at most a fifth of the samples: {within}/{args.runs}; "
        f"{time.perf_counter() - started:.0f} s"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
