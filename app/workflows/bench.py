"""Speed figures of the simulation core, measured in one run so they compare as ratios.

Printed by ``uuv bench`` as JSON (and with ``--markdown`` written as docs/performance.md, with the
machine named): the per-step wall time of each PMPC sub-problem per solver on
states visited by a real case2 run, and whole-run wall time and real-time factor of case1 and case2
on the fast path and with ipopt, with the largest position difference between the two paths; the
workflow: case2's fast path best of 3, ``uuv run case2`` cold (empty cache) and warm,
with and without figures, the ``mpc`` baseline per step with each NMPC transcription, and with
``--compare`` the wall time of ``uuv compare case1`` and ``case2``; the two readings of the
kinematic prediction and the fused step per step. The service's sweep rate is in
benchmarks/bench_service.py.
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from app.config.loader import load_config
from app.control.mpc import QP_SOLVERS
from app.control.pmpc import PMPC
from app.sim.trajectory import run_reference
from app.simulate import RunResult, simulate


def machine() -> dict[str, str]:
    """What the figures were measured on: the CPU (as lscpu names it), cores, memory, Python, CasADi."""
    cpu = {}
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        cpu = dict(line.split(":", 1) for line in lscpu.splitlines() if ":" in line)
    except (OSError, subprocess.CalledProcessError):
        pass
    memory_gib = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    return {
        "CPU": " ".join(cpu.get(k, "").strip() for k in ("Vendor ID", "Model name")).strip() or platform.processor(),
        "cores": str(os.cpu_count()),
        "memory": f"{memory_gib:.0f} GiB",
        "load average when it started": " ".join(f"{v:.1f}" for v in os.getloadavg()),
        "Python": platform.python_version(),
        "CasADi": importlib.metadata.version("casadi"),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }


def _percentiles_us(samples: list[float]) -> dict[str, float]:
    us = np.asarray(samples) * 1e6
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)), "n": int(us.size)}


def step_times(states: int) -> dict[str, Any]:
    """Per-solve wall time of HMPC and SMPC per solver, on ``states`` poses of a case2 run."""
    cfg = load_config("case2")
    run = simulate(cfg)
    picks = np.linspace(1, run.log.n - 1, states).astype(int)
    eta, nu_prev = run.log.x[picks, :6], run.log.x[picks - 1, 6:]
    reference = run_reference(cfg)
    out: dict[str, Any] = {}
    for solver in (*QP_SOLVERS, "ipopt"):
        pmpc = PMPC(load_config("case2", {"solver.name": solver}))
        per_problem = {}
        for label, mpc in (("hmpc", pmpc.mpcs["hmpc"]), ("smpc", pmpc.mpcs["smpc"])):
            times, iters = [], []
            count = states if solver != "ipopt" else max(states // 5, 10)
            for j in range(count):
                k = picks[j]
                start = time.perf_counter()
                sol = mpc.solve(eta[j], nu_prev[j], reference[k + 1 : k + 1 + cfg.pmpc.Np])
                times.append(time.perf_counter() - start)
                iters.append(sol.iterations)
            per_problem[label] = {
                **_percentiles_us(times),
                "mean_iterations": float(np.nanmean(iters)) if np.isfinite(iters).any() else None,
            }
        out[solver] = per_problem
    return out


def whole_runs() -> dict[str, Any]:
    out: dict[str, Any] = {}
    for preset in ("case1", "case2"):
        results = {}
        for solver in ("daqp", "ipopt"):
            r = simulate(load_config(preset, {"solver.name": solver}))
            results[solver] = r
            out[f"{preset}/{solver}"] = {
                "status": r.status,
                "steps": r.log.n,
                "wall_time_s": r.metrics["wall_time_s"],
                "real_time_factor": r.metrics["real_time_factor"],
                "build_time_s": r.metrics["build_time_s"],
                "us_per_step": r.metrics["wall_time_s"] / r.log.n * 1e6,
            }
        diff = np.linalg.norm(results["daqp"].log.x[:, :3] - results["ipopt"].log.x[:, :3], axis=1)
        out[f"{preset}/max_position_difference_daqp_vs_ipopt_m"] = float(diff.max())
        out[f"{preset}/speedup_daqp_over_ipopt"] = (
            results["ipopt"].metrics["wall_time_s"] / results["daqp"].metrics["wall_time_s"]
        )
    return out


IPOPT_ONLY = ("mpc",)  # the traditional nonlinear MPC has no QP path


def controller_steps(duration: float) -> dict[str, Any]:
    """Per-step wall time and mean iterations of every controller on case1, with ipopt and with
    the fast path where the controller has one (the traditional MPC is ipopt only)."""
    from app.control.registry import CONTROLLERS
    from app.workflows.compare import mean_iterations

    out: dict[str, Any] = {}
    for name in CONTROLLERS:
        for solver in ("daqp", "ipopt"):
            if name in IPOPT_ONLY and solver != "ipopt":
                continue
            r = simulate(load_config("case1", {"controller": name, "solver.name": solver, "duration": duration}))
            out[f"{name}/{solver}"] = {
                "status": r.status,
                "us_per_step": r.metrics["wall_time_s"] / max(r.log.n, 1) * 1e6,
                "mean_iterations": mean_iterations(r),
            }
    slowest = max(out, key=lambda k: out[k]["us_per_step"])
    fastest_ipopt = min((k for k in out if k.endswith("/ipopt")), key=lambda k: out[k]["us_per_step"])
    out["slowest"] = slowest
    out[f"{slowest}_over_{fastest_ipopt}"] = out[slowest]["us_per_step"] / out[fastest_ipopt]["us_per_step"]
    return out


def best_of(preset: str, overrides: dict[str, Any], repeats: int) -> tuple[RunResult, float, list[float]]:
    """``repeats`` runs of ``preset``: the one with the shortest loop (its wall time excludes the
    build), the least CPU time of a whole run, and every run's build time (the first builds, the
    rest reuse)."""
    runs, cpu = [], []
    for _ in range(repeats):
        start = time.process_time()
        runs.append(simulate(load_config(preset, overrides)))
        cpu.append(time.process_time() - start)
    return min(runs, key=lambda r: r.metrics["wall_time_s"]), min(cpu), [r.metrics["build_time_s"] for r in runs]


def _us_per_step(run: RunResult) -> float:
    return float(run.metrics["wall_time_s"] / run.log.n * 1e6)


def fast_path(repeats: int = 3) -> dict[str, Any]:
    """case2 on the fast path (daqp), step by step and fused (native batches, app.control.fused): the
    best real-time factor of ``repeats`` runs each, and their ratio."""
    out: dict[str, Any] = {}
    for label, overrides in (("step_by_step", {"solver.fused": "off"}), ("fused", {"solver.fused": "on"})):
        best, cpu, builds = best_of("case2", overrides, repeats)
        out[label] = {
            "best_real_time_factor": best.metrics["real_time_factor"],
            "best_cpu_real_time_factor": best.log.n * best.config.T / cpu,  # whole run's CPU time: steadier here
            "us_per_step": _us_per_step(best),
            "build_time_s": builds,
        }
    out["fused_over_step_by_step"] = (
        out["fused"]["best_real_time_factor"] / out["step_by_step"]["best_real_time_factor"]
    )
    return out


COLD_LTV = (
    "from app.config.presets import PRESETS; from app.control.pmpc import kinematic_mpc; "
    "[kinematic_mpc(PRESETS['case2-ltv'], soft) for soft in (False, True)]"
)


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
    """The two readings of the kinematic prediction (SPEC 3b) and the fused step: the best per-step
    cost of ``repeats`` runs of case1 and case2 each way, and the cold compile of the LTV problems."""
    out: dict[str, Any] = {}
    for case in ("case1", "case2"):
        T = load_config(case).T
        row = {
            label: _us_per_step(best_of(preset, overrides, repeats)[0])
            for label, preset, overrides in (
                ("frozen-J", case, {"solver.fused": "off"}),
                ("ltv", f"{case}-ltv", {"solver.fused": "off"}),
                ("frozen-J fused", case, {"solver.fused": "on"}),
                ("ltv fused", f"{case}-ltv", {"solver.fused": "on"}),
            )
        }
        out[case] = {
            "us_per_step": row,
            "real_time_factor": {k: T * 1e6 / v for k, v in row.items()},
            "ltv_over_frozen": row["ltv"] / row["frozen-J"],
            "step_by_step_over_fused": row["frozen-J"] / row["frozen-J fused"],
        }
    out["cold_ltv_compile_s"] = cold_ltv_compile_s()
    return out


def _uuv(args: list[str], env: dict[str, str] | None = None, timeout: float = 1800) -> tuple[float, float]:
    """Wall time and CPU time (s, user + system) of one ``uuv`` process and its children,
    interpreter start included; raises if it fails. On a shared machine the CPU time is the steadier one."""
    from app.command import uuv_command

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([*uuv_command(), *args], check=True, capture_output=True, env=env, timeout=timeout)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _best(runs: list[tuple[float, float]]) -> dict[str, float]:
    return {"wall_s": min(w for w, _ in runs), "cpu_s": min(c for _, c in runs)}


def cli_runs() -> dict[str, Any]:
    """``uuv run case2``: cold (empty ``UUV_CACHE_DIR``: every library compiled) and warm, each
    without figures, and warm with figures (best of 2 each)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "run")
        cold = _best(
            [
                _uuv(
                    ["run", "case2", "--no-figures", "--quiet", "--out", out],
                    {**os.environ, "UUV_CACHE_DIR": str(Path(tmp) / f"cache{i}")},
                )
                for i in range(2)
            ]
        )
        warm = _best([_uuv(["run", "case2", "--no-figures", "--quiet", "--out", out]) for _ in range(2)])
        figures = _best([_uuv(["run", "case2", "--quiet", "--out", out]) for _ in range(2)])
    return {
        "cold_no_figures": cold,
        "warm_no_figures": warm,
        "warm_with_figures": figures,
        "figures_over_no_figures_wall": figures["wall_s"] / warm["wall_s"],
        "cold_over_warm_wall": cold["wall_s"] / warm["wall_s"],
    }


def nmpc_transcriptions(duration: float) -> dict[str, Any]:
    """The ``mpc`` baseline on the first ``duration`` s of case1 with each transcription: per-step
    solve time (ms), ipopt iterations, and the largest position difference between the two runs."""
    out: dict[str, Any] = {}
    runs = {}
    for transcription in ("multiple-shooting", "collocation"):
        cfg = load_config("case1", {"controller": "mpc", "duration": duration, "nmpc.transcription": transcription})
        simulate(replace(cfg, duration=cfg.T))  # build the NLP before the clock starts
        cpu = time.process_time()
        r = simulate(cfg)
        cpu = time.process_time() - cpu
        runs[transcription] = r
        ms = r.log.scalars["solve_ms_H"][: r.log.n]
        out[transcription] = {
            "status": r.status,
            "median_ms": float(np.median(ms)),
            "mean_ms": float(np.mean(ms)),
            "cpu_ms_per_step": cpu / r.log.n * 1e3,
            "mean_iterations": float(np.nanmean(r.log.scalars["iter_H"][: r.log.n])),
            "build_time_s": r.metrics["build_time_s"],
        }
    a, b = runs.values()
    n = min(a.log.n, b.log.n)
    out["max_position_difference_m"] = float(np.abs(a.log.x[:n, :3] - b.log.x[:n, :3]).max())
    out["speedup_median"] = out["multiple-shooting"]["median_ms"] / out["collocation"]["median_ms"]
    out["speedup_mean"] = out["multiple-shooting"]["mean_ms"] / out["collocation"]["mean_ms"]
    out["speedup_cpu"] = out["multiple-shooting"]["cpu_ms_per_step"] / out["collocation"]["cpu_ms_per_step"]
    return out


def comparisons() -> dict[str, Any]:
    """Wall and CPU time of ``uuv compare case1`` and ``uuv compare case2`` with the defaults."""
    with tempfile.TemporaryDirectory() as tmp:
        return {
            case: _best([_uuv(["compare", case, "--quiet", "--out", f"{tmp}/{case}"])]) for case in ("case1", "case2")
        }


def workflow(quick: bool = False, compare: bool = False) -> dict[str, Any]:
    """What a user waits for (the fast path, ``uuv run``, the ``mpc`` baseline), measured in one run."""
    out = {
        "case2_fast_path": fast_path(repeats=3),
        "uuv_run_case2": cli_runs(),
        "mpc_per_step": nmpc_transcriptions(duration=0.3 if quick else 1.0),
    }
    if compare:
        out["uuv_compare"] = comparisons()
    return out


def run_benchmarks(quick: bool = False) -> dict[str, Any]:
    steps = step_times(states=60 if quick else 300)
    ratio = {
        f"{p}_ipopt_over_{s}": steps["ipopt"][p]["median_us"] / steps[s][p]["median_us"]
        for s in QP_SOLVERS
        for p in ("hmpc", "smpc")
    }
    return {
        "pmpc_step": steps,
        "per_step_speed_ratio": ratio,
        "controllers_case1": controller_steps(duration=1.0 if quick else 3.0),
        "runs": whole_runs(),
        "workflow": workflow(quick=quick),
        "readings": prediction_readings(repeats=1 if quick else 3),
    }
