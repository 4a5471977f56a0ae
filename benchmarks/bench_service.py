"""Benchmark of the job service; prints JSON.

- jobs per minute for short runs with 1 and 2 local workers (warm workers, figures off);
- jobs per minute of a 24-job Monte Carlo sweep of whole case2 runs with 2 workers (target >= 600);
- websocket fan-out: 20 clients on one job, frames per second per client and lag
  (receipt time minus the frame's ``wall`` time stamp from the worker);
- the service's overhead: submit-to-ended latency of a job against a bare ``simulate`` +
  ``write_run`` of the same scenario in one warm process, and against a cold ``uuv run`` process.

Every server is a real ``serve`` process bound to 127.0.0.1 on a free port, with its own
temporary data dir. Usage, from the repository root: ``.venv/bin/python -m benchmarks.bench_service [--quick]``.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import websockets

from app.messages import ENDED
from tests.probe import ServiceProcess, wait_until


@contextlib.contextmanager
def serve(workers: int) -> Iterator[str]:
    """A service process with ``workers`` local workers on a fresh data dir; yields its base URL."""
    with tempfile.TemporaryDirectory() as data, ServiceProcess(Path(data) / "data", workers=workers) as server:
        yield server.base


def scenario(duration: float) -> dict[str, Any]:
    return {"preset": "case2", "overrides": {"duration": duration}, "figures": False}


def wait_ended(client: httpx.Client, job_id: str, timeout: float = 600) -> dict[str, Any]:
    """The job once ended, polled every 10 ms (the batch timings below depend on noticing at once)."""

    def ended() -> dict[str, Any] | None:
        job: dict[str, Any] = client.get(f"/api/jobs/{job_id}").json()
        return job if job["status"] in ENDED else None

    result: dict[str, Any] = wait_until(ended, timeout, f"job {job_id} to end", poll=0.01)
    return result


def run_batch(client: httpx.Client, n: int, duration: float) -> float:
    """Submit ``n`` jobs at once; seconds until all ended (each must succeed)."""
    start = time.perf_counter()
    ids = [client.post("/api/jobs", json=scenario(duration)).json()["id"] for _ in range(n)]
    jobs = [wait_ended(client, job_id) for job_id in ids]
    elapsed = time.perf_counter() - start
    bad = [j["reason"] for j in jobs if j["status"] != "succeeded"]
    if bad:
        raise RuntimeError(f"jobs failed: {bad}")
    return elapsed


def jobs_per_minute(workers: int, n: int, duration: float) -> dict[str, Any]:
    with serve(workers) as base, httpx.Client(base_url=base, timeout=30) as client:
        run_batch(client, workers, duration)  # warm every worker (imports, first CasADi build)
        elapsed = run_batch(client, n, duration)
    return {
        "workers": workers,
        "jobs": n,
        "duration_s": duration,
        "elapsed_s": round(elapsed, 3),
        "jobs_per_minute": round(60 * n / elapsed, 1),
    }


def sweep_jobs_per_minute(workers: int, samples: int) -> dict[str, Any]:
    """A Monte Carlo sweep of whole case2 runs (the initial x drawn in +-0.5 m) through the service:
    jobs per minute from submitting the sweep to its last job's end (warm workers, figures off)."""
    body = {
        "preset": "case2",
        "mode": "monte_carlo",
        "parameters": [{"field": "initial.eta0[0]", "low": -0.5, "high": 0.5}],
        "samples": samples,
    }
    with serve(workers) as base, httpx.Client(base_url=base, timeout=30) as client:
        run_batch(client, workers, 21.0)  # warm every worker on the same shape
        start = time.perf_counter()
        sweep = client.post("/api/sweeps", json=body).json()
        while (state := client.get(f"/api/sweeps/{sweep['id']}").json())["status"] != "done":
            time.sleep(0.01)
        elapsed = time.perf_counter() - start
    failed = [row["job_id"] for row in state["table"]["rows"] if row["status"] != "succeeded"]
    if failed:
        raise RuntimeError(f"sweep jobs failed: {failed}")
    return {
        "workers": workers,
        "jobs": samples,
        "elapsed_s": round(elapsed, 3),
        "jobs_per_minute": round(60 * samples / elapsed, 1),
    }


async def _watch(url: str) -> dict[str, Any]:
    """Frames received, the span from the first to the last one (s), and each frame's lag (s)."""
    arrivals, lags = [], []
    async with websockets.connect(url, max_size=None) as ws:
        async for raw in ws:
            message = json.loads(raw)
            if message["type"] == "final":
                break
            arrivals.append(time.time())
            if message.get("wall") is not None:
                lags.append(arrivals[-1] - message["wall"])
    return {"frames": len(arrivals), "seconds": arrivals[-1] - arrivals[0] if arrivals else 0.0, "lags": lags}


async def _fan_out(base: str, clients: int, rate: float, duration: float) -> dict[str, Any]:
    async with httpx.AsyncClient(base_url=base, timeout=30) as client:
        job = (await client.post("/api/jobs", json=scenario(duration))).json()
        url = f"{base.replace('http', 'ws')}/ws/jobs/{job['id']}?rate={rate}&replay=0"
        results = await asyncio.gather(*(_watch(url) for _ in range(clients)))
    lags = sorted(lag for r in results for lag in r["lags"])
    fps = [(r["frames"] - 1) / r["seconds"] for r in results if r["seconds"] > 0]
    return {
        "clients": clients,
        "rate_requested": rate,
        "duration_s": duration,
        "frames_per_s_per_client": {"mean": round(statistics.fmean(fps), 1), "min": round(min(fps), 1)},
        "lag_ms": {
            "p50": round(1e3 * lags[len(lags) // 2], 1),
            "p99": round(1e3 * lags[int(0.99 * (len(lags) - 1))], 1),
            "max": round(1e3 * lags[-1], 1),
        },
        "frames_total": sum(r["frames"] for r in results),
    }


def fan_out(clients: int, rate: float, duration: float) -> dict[str, Any]:
    with serve(1) as base:
        with httpx.Client(base_url=base, timeout=30) as client:
            run_batch(client, 1, 0.2)
        return asyncio.run(_fan_out(base, clients, rate, duration))


def bare_run(duration: float, out: Path) -> float:
    """Seconds of simulate + write_run (no figures) in this process."""
    from app.config.loader import load_config
    from app.report.writer import write_run
    from app.simulate import simulate

    start = time.perf_counter()
    write_run(simulate(load_config("case2", {"duration": duration})), out, figures=False)
    return time.perf_counter() - start


def cold_uuv_run(duration: float) -> float | None:
    """Seconds of a ``uuv run`` process (interpreter start and imports included), if the CLI has it."""
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "app.cli",
                "run",
                "case2",
                "--set",
                f"duration={duration}",
                "--no-figures",
                "--quiet",
                "--out",
                out,
            ],
            capture_output=True,
            timeout=600,
            check=False,
        )
        return time.perf_counter() - start if done.returncode == 0 else None


async def _latency(base: str, duration: float) -> float:
    """Seconds from submitting a job to its final websocket message (no polling load on the server)."""
    async with httpx.AsyncClient(base_url=base, timeout=30) as client:
        start = time.perf_counter()
        job = (await client.post("/api/jobs", json=scenario(duration))).json()
        async with websockets.connect(f"{base.replace('http', 'ws')}/ws/jobs/{job['id']}?rate=1&replay=0") as ws:
            async for raw in ws:
                message = json.loads(raw)
                if message["type"] == "final":
                    if message["status"] != "succeeded":
                        raise RuntimeError(message["reason"])
                    return time.perf_counter() - start
    raise RuntimeError("no final message")


def overhead(duration: float, repeats: int) -> dict[str, Any]:
    """Service latency against bare runs, alternated so both see the same machine load.

    On a shared machine the run time itself varies by tens of percent from run to run, so the
    service's own share is also given directly: a job's latency minus the time its worker spent
    in ``simulate`` (build and loop), which leaves queueing, messaging, files and HTTP.
    """
    cold = cold_uuv_run(duration)
    bare, service, own = [], [], []
    with serve(1) as base, httpx.Client(base_url=base, timeout=30) as client, tempfile.TemporaryDirectory() as out:
        run_batch(client, 1, duration)
        bare_run(duration, Path(out))  # warm-up, as the service's worker is warm
        for _ in range(repeats):
            bare.append(bare_run(duration, Path(out)))
            service.append(asyncio.run(_latency(base, duration)))
            metrics = client.get("/api/jobs", params={"limit": 1}).json()["data"][0]["metrics"]
            own.append(service[-1] - metrics["build_time_s"] - metrics["wall_time_s"])
    bare_s, service_s, own_s = statistics.median(bare), statistics.median(service), statistics.median(own)
    return {
        "duration_s": duration,
        "bare_simulate_and_write_s": round(bare_s, 3),
        "service_job_s": round(service_s, 3),
        "overhead_vs_bare": round(service_s / bare_s - 1, 3),
        "service_own_time_s": round(own_s, 3),
        "service_own_share_of_bare": round(own_s / bare_s, 3),
        "cold_uuv_run_s": None if cold is None else round(cold, 3),
        "overhead_vs_cold_uuv_run": None if cold is None else round(service_s / cold - 1, 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer jobs and repetitions")
    parser.add_argument("--sweep-only", action="store_true", help="only the 24-job case2 sweep with 2 workers")
    args = parser.parse_args()
    if args.sweep_only:
        print(json.dumps({"case2_sweep": sweep_jobs_per_minute(2, 24)}, indent=2))
        return
    n, repeats = (4, 5) if args.quick else (10, 9)
    report = {
        "jobs_per_minute": [jobs_per_minute(w, n, 0.5) for w in (1, 2)],
        "case2_sweep": sweep_jobs_per_minute(2, 24),
        "websocket_fan_out": fan_out(20, 25.0, 60.0),
        "overhead": overhead(5.0, repeats),
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
