"""A run's numbers do not depend on which SIMD kernels numpy and its BLAS pick for this CPU
(app.sim.libm, docs/repeatability.md)."""

import json
import math
import os
import subprocess
import sys

import numpy as np

from app.config.loader import load_config
from app.sim import libm
from app.simulate import RunResult, simulate

# case2 to 16 s: the search (the reference's exp), the disturbance (sin), the transition, and a
# crossing of the docking station's entry plane (the verdict's projections and norms)
OVERRIDES = {"duration": 16.0}
TIMINGS = ("solve_time_ms", "step_time_ms", "wall_time_s", "build_time_s", "real_time_factor")
RUN = f"""
import json, sys
import numpy as np
from app.config.loader import load_config
from app.simulate import simulate
run = simulate(load_config("case2", {OVERRIDES!r}))
np.savez(sys.argv[1], x=run.log.x, tau=run.log.tau)
print("RUN " + json.dumps({{"events": [[e.k, e.kind] for e in run.events], "metrics": run.metrics}}))
"""
# numpy without its AVX2 and AVX-512 kernels (X86_V3, X86_V4: a feature this CPU lacks is ignored
# with a warning) and OpenBLAS on its SSE3 kernels: the code paths of an x86-64 CPU of 2005
BASELINE_CPU = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR",
    "OPENBLAS_CORETYPE": "Prescott",
}


def measures(metrics: dict) -> dict:
    return json.loads(json.dumps({k: v for k, v in metrics.items() if k not in TIMINGS}))


def run_elsewhere(tmp_path, env: dict[str, str]) -> tuple[np.lib.npyio.NpzFile, dict]:
    logs = tmp_path / "run.npz"
    done = subprocess.run(
        [sys.executable, "-c", RUN, str(logs)], env=env, capture_output=True, text=True, timeout=300, check=False
    )
    assert done.returncode == 0, done.stderr[-2000:]
    line = next(line for line in reversed(done.stdout.splitlines()) if line.startswith("RUN "))
    return np.load(logs), json.loads(line.removeprefix("RUN "))


def test_a_run_is_the_same_to_the_bit_on_numpy_and_blas_baseline_kernels(tmp_path):
    here: RunResult = simulate(load_config("case2", OVERRIDES))
    logs, record = run_elsewhere(tmp_path, {**os.environ, **BASELINE_CPU})
    assert np.array_equal(logs["x"], here.log.x), f"x differs by {np.abs(logs['x'] - here.log.x).max():.2e}"
    assert np.array_equal(logs["tau"], here.log.tau), f"tau differs by {np.abs(logs['tau'] - here.log.tau).max():.2e}"
    assert record["events"] == [[e.k, e.kind] for e in here.events]
    assert measures(record["metrics"]) == measures(here.metrics)
    assert here.metrics["dock_crossing"] is not None, "the run crosses the entry plane: the verdict is measured"


def test_the_functions_are_the_c_librarys_element_by_element():
    t = np.linspace(0.0, 70.0, 701)
    phases = np.array([0.0, 0.5, 1.0, 1.5, 2.0, 2.5])
    grid = libm.sin(t[:, None] + phases)  # broadcast like numpy
    assert grid.shape == (701, 6) and grid.dtype == np.float64
    assert all(grid[i, j] == math.sin(t[i] + phases[j]) for i in range(701) for j in range(6))
    assert [float(v) for v in libm.exp(-t)] == [math.exp(-v) for v in t]
    assert [float(v) for v in libm.cos(t)] == [math.cos(v) for v in t]
    y, x = np.sin(t), np.cos(3 * t)
    assert [float(v) for v in libm.arctan2(y, x)] == [math.atan2(a, b) for a, b in zip(y, x, strict=True)]
    assert libm.exp(np.zeros((0, 3))).shape == (0, 3)
