"""``uuv bench``'s figures for the two readings of the kinematic prediction (SPEC 3b) and the fused
step: per-step cost of frozen-J and LTV on case1 and case2, step by step and fused, best of a few
runs in one process (ratios from the same run), and the cold compile time of the LTV problems."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from typing import Any

from app.config.loader import load_config
from app.simulate import simulate

COLD_LTV = (
    "from app.config.presets import PRESETS; from app.control.pmpc import kinematic_mpc; "
    "[kinematic_mpc(PRESETS['case2-ltv'], soft) for soft in (False, True)]"
)


def _best_us_per_step(preset: str, overrides: dict[str, Any], repeats: int) -> float:
    simulate(load_config(preset, {**overrides, "duration": 0.1}))  # build and load once
    best = float("inf")
    for _ in range(repeats):
        r = simulate(load_config(preset, overrides))
        best = min(best, r.metrics["wall_time_s"] / r.log.n * 1e6)
    return best


def cold_ltv_compile_s() -> float:
    """Seconds to build and compile the LTV HMPC and SMPC into an empty cache, in a fresh process."""
    with tempfile.TemporaryDirectory() as cache:
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, "-c", COLD_LTV],
            env={**os.environ, "UUV_CACHE_DIR": cache},
            check=True,
            capture_output=True,
        )
        return time.perf_counter() - start


def prediction_readings(repeats: int = 3) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for case in ("case1", "case2"):
        T = load_config(case).T
        row = {
            "frozen-J": _best_us_per_step(case, {}, repeats),
            "ltv": _best_us_per_step(f"{case}-ltv", {}, repeats),
            "frozen-J fused": _best_us_per_step(case, {"solver.fused": True}, repeats),
            "ltv fused": _best_us_per_step(f"{case}-ltv", {"solver.fused": True}, repeats),
        }
        out[case] = {
            "us_per_step": row,
            "real_time_factor": {k: T * 1e6 / v for k, v in row.items()},
            "ltv_over_frozen": row["ltv"] / row["frozen-J"],
            "step_by_step_over_fused": row["frozen-J"] / row["frozen-J fused"],
        }
    out["cold_ltv_compile_s"] = cold_ltv_compile_s()
    return out
