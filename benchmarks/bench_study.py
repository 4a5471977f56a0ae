"""Benchmark of a study (a Monte Carlo sweep of whole case2 runs) through ``uuv serve``; prints JSON.

In one run, over the same configs: the study's wall time through a real ``uuv serve`` process (its
default local workers, 2 here, or a local Dask cluster with ``--dask``; the 3D scene on, as
``uuv serve`` starts it; figures off), and one process looping ``simulate`` + ``write_run`` over the
configs the service ran (read back from it). Printed: both times, their ratio (the service's
throughput over the one process's), ``GET /api/health`` latency (p50, p99, max) polled every 100 ms
throughout the study, the server's resident memory at the start, middle and end of the study, the
CPU the server process and its workers used (in cores, and in CPU seconds per job beside the one
process's: on a machine shared with other work, these show the service's own costs whatever the
load), and the server's CPU while idle with the 3D scene on, before the study.

The study is followed through ``GET /api/health`` (queued and running counts) only: the sweep's own
``GET /api/sweeps/{id}`` rebuilds its table, and is read once, at the end.

Usage, from the repository root: ``.venv/bin/python -m benchmarks.bench_study [--jobs 96] [--dask]
[--no-baseline]`` (``--jobs 1000 --no-baseline``: the big study alone, its health and memory).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import tempfile
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import psutil

from tests.probe import ServiceProcess

HEALTH_EVERY_S = 0.1  # each GET /api/health costs the server about 2-4 ms of CPU
IDLE_S = 5.0  # how long the idle server's CPU is measured, before the study
MIB = 1 << 20


def study_body(samples: int, duration: float | None) -> dict[str, Any]:
    """A seeded Monte Carlo of case2 over its start position and the disturbance's phases."""
    return {
        "preset": "case2",
        "mode": "monte_carlo",
        "parameters": [
            {"field": "initial.eta0[0]", "low": -0.5, "high": 0.5},
            {"field": "initial.eta0[1]", "low": -0.5, "high": 0.5},
            {"field": "disturbance.phases[0]", "low": 0.0, "high": 6.283},
        ],
        "samples": samples,
        "seed": 19,
        "overrides": {} if duration is None else {"duration": duration},
    }


@dataclass
class Watch:
    """What a thread polling ``GET /api/health`` saw: latencies (s), and the server's RSS (bytes) when
    the study started, when half its jobs had ended, and at its end."""

    latencies: list[float] = field(default_factory=list)
    rss: dict[str, int] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    done: threading.Event = field(default_factory=threading.Event)


def watch_health(server: ServiceProcess, jobs: int, watch: Watch, stop: threading.Event) -> None:
    """Poll health every :data:`HEALTH_EVERY_S` until the queue is empty and nothing runs (or ``stop``)."""
    with httpx.Client(base_url=server.base, timeout=30) as client:
        watch.rss["start"] = server.rss_bytes()[0]
        while not stop.is_set():
            began = time.perf_counter()
            try:
                health = client.get("/api/health").json()
            except httpx.HTTPError as exc:
                watch.failures.append(repr(exc))
                continue
            watch.latencies.append(time.perf_counter() - began)
            left = health["queued"] + health["running"]
            if "middle" not in watch.rss and left <= jobs // 2:
                watch.rss["middle"] = server.rss_bytes()[0]
            if left == 0:
                watch.rss["end"] = server.rss_bytes()[0]
                watch.done.set()
                return
            stop.wait(max(0.0, HEALTH_EVERY_S - (time.perf_counter() - began)))


def cpu_seconds(server: ServiceProcess) -> tuple[float, float]:
    """CPU seconds (user + system) used so far by the server process, and by its workers."""
    assert server.process is not None
    own = psutil.Process(server.process.pid)
    times = own.cpu_times()
    workers = 0.0
    for child in own.children(recursive=True):
        with contextlib.suppress(psutil.NoSuchProcess):
            t = child.cpu_times()
            workers += t.user + t.system
    return times.user + times.system, workers


def warm(client: httpx.Client, workers: int, duration: float | None) -> None:
    """Run one job per worker at once (imports, native code, the first run's caches), and wait."""
    body = {"preset": "case2", "figures": False, "overrides": {} if duration is None else {"duration": duration}}
    ids = [client.post("/api/jobs", json=body).json()["id"] for _ in range(workers)]
    for job_id in ids:
        while (job := client.get(f"/api/jobs/{job_id}").json())["status"] in ("queued", "running"):
            time.sleep(0.1)
        if job["status"] != "succeeded":
            raise RuntimeError(f"warm-up job failed: {job['reason']}")


@contextlib.contextmanager
def dask_cluster(workers: int) -> Iterator[str]:
    """A local Dask cluster on loopback, one single-threaded worker process per job slot."""
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        yield cluster.scheduler_address


def through_service(jobs: int, workers: int, duration: float | None, dask: bool) -> dict[str, Any]:
    """The study through ``uuv serve``: its timings, and the configs its jobs ran."""
    limits = ["--max-sweep-jobs", str(jobs), "--max-queue", str(jobs), "--max-jobs-per-client", str(jobs)]
    with contextlib.ExitStack() as stack:
        data = Path(stack.enter_context(tempfile.TemporaryDirectory())) / "data"
        extra = list(limits)
        if dask:
            extra += ["--executor", "dask", "--scheduler", stack.enter_context(dask_cluster(workers))]
        server = stack.enter_context(ServiceProcess(data, workers=workers, extra=extra, scene=True))
        client = stack.enter_context(httpx.Client(base_url=server.base, timeout=120))
        warm(client, workers, duration)
        idle_before = cpu_seconds(server)[0]
        time.sleep(IDLE_S)
        idle = (cpu_seconds(server)[0] - idle_before) / IDLE_S
        watch, stop = Watch(), threading.Event()
        poller = threading.Thread(target=watch_health, args=(server, jobs, watch, stop), daemon=True)
        cpu_before, load_before = cpu_seconds(server), os.getloadavg()[0]
        start = time.perf_counter()
        sweep = client.post("/api/sweeps", json=study_body(jobs, duration))
        if sweep.status_code != 202:
            raise RuntimeError(f"the study was refused: {sweep.status_code} {sweep.text}")
        poller.start()
        if not watch.done.wait(3600):
            stop.set()
            raise RuntimeError("the study did not end within an hour")
        elapsed = time.perf_counter() - start
        cpu_after, load_after = cpu_seconds(server), os.getloadavg()[0]
        poller.join()
        table = client.get(f"/api/sweeps/{sweep.json()['id']}").json()["table"]
        failed = [row["job_id"] for row in table["rows"] if row["status"] != "succeeded"]
        if failed:
            raise RuntimeError(f"{len(failed)} study jobs failed: {failed[:3]}")
        configs = [client.get(f"/api/jobs/{row['job_id']}/config").json() for row in table["rows"]]
    lat = sorted(watch.latencies)
    server_cpu, workers_cpu = (after - before for after, before in zip(cpu_after, cpu_before, strict=True))
    return {
        "elapsed_s": elapsed,
        "configs": configs,
        "health_ms": {
            "polls": len(lat),
            "p50": round(1e3 * statistics.median(lat), 1),
            "p99": round(1e3 * lat[int(0.99 * (len(lat) - 1))], 1),
            "max": round(1e3 * lat[-1], 1),
            "failures": watch.failures[:5],
        },
        "server_rss_mib": {k: round(v / MIB, 1) for k, v in watch.rss.items()},
        "server_idle_cores": round(idle, 3),
        "cpu_cores": {
            "server": round(server_cpu / elapsed, 2),
            "workers": None if dask else round(workers_cpu / elapsed, 2),
        },
        "cpu_s_per_job": {
            "server": round(server_cpu / jobs, 3),
            "workers": None if dask else round(workers_cpu / jobs, 3),
        },
        "load_average": [round(load_before, 2), round(load_after, 2)],
    }


def in_one_process(configs: list[dict[str, Any]]) -> dict[str, Any]:
    """One warm process looping ``validate`` + ``simulate`` + ``write_run`` (no figures) over ``configs``
    (a worker starts from the same config dicts)."""
    from app.config.loader import validate
    from app.report.writer import write_run
    from app.simulate import simulate

    with tempfile.TemporaryDirectory() as out:
        write_run(simulate(validate(configs[0])), Path(out) / "warm", figures=False)  # as the workers are warm
        load_before, cpu_before = os.getloadavg()[0], time.process_time()
        start = time.perf_counter()
        for i, config in enumerate(configs):
            result = simulate(validate(config))
            if result.status != "succeeded":
                raise RuntimeError(f"run {i} {result.status}: {result.reason}")
            write_run(result, Path(out) / str(i), figures=False)
        elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu_before
    return {
        "elapsed_s": elapsed,
        "cpu_s_per_job": round(cpu / len(configs), 3),
        "load_average": [round(load_before, 2), round(os.getloadavg()[0], 2)],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=96, help="runs in the study (default 96)")
    parser.add_argument("--workers", type=int, default=2, help="local workers, or Dask worker processes")
    parser.add_argument("--dask", action="store_true", help="run the study on a local Dask cluster")
    parser.add_argument("--duration", type=float, default=None, help="override case2's duration (s)")
    parser.add_argument("--no-baseline", action="store_true", help="the study only, without the one-process loop")
    args = parser.parse_args()
    service = through_service(args.jobs, args.workers, args.duration, args.dask)
    configs = service.pop("configs")
    report: dict[str, Any] = {
        "jobs": args.jobs,
        "executor": "dask" if args.dask else "local",
        "workers": args.workers,
        "cpus": os.cpu_count(),
        "service_s": round(service["elapsed_s"], 2),
        "service_jobs_per_minute": round(60 * args.jobs / service["elapsed_s"], 1),
        **{k: v for k, v in service.items() if k not in ("elapsed_s", "load_average")},
        "load_average": {"service": service["load_average"]},
    }
    if not args.no_baseline:
        alone = in_one_process(configs)
        report["one_process_s"] = round(alone["elapsed_s"], 2)
        report["throughput_ratio"] = round(alone["elapsed_s"] / service["elapsed_s"], 3)
        report["one_process_cpu_s_per_job"] = alone["cpu_s_per_job"]
        report["load_average"]["one_process"] = alone["load_average"]
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
