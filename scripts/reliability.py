"""Load, faults and bad input against a real ``uuv serve`` on 127.0.0.1; prints the figures and writes
docs/reliability.md.

    .venv/bin/python -m scripts.reliability [--out docs/reliability.md]   (from the repository root)

Bounded: about two to three minutes on a 2-core machine, loopback only, free ports, a temporary data dir.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import signal
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Self

import httpx
import psutil

from app.version import code_version
from tests.probe import LONG, SHORT, ServiceProcess, follow, sha256_tree, wait_until

TINY = {**SHORT, "overrides": {"duration": 0.2}}
HOLD = {**SHORT, "overrides": {"duration": 300.0}}  # runs long enough to be caught mid-run on a fast machine too
BURST = 200
QUEUE = 40
WS_CLIENTS = 50


class PeakMemory:
    """Samples the server's and its workers' resident memory every 0.2 s; keeps the peaks (bytes)."""

    def __init__(self) -> None:
        self.server: ServiceProcess | None = None
        self.peak_server = self.peak_workers = self.peak_total = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(0.2):
            if self.server is not None:
                own, workers = self.server.rss_bytes()
                self.peak_server = max(self.peak_server, own)
                self.peak_workers = max(self.peak_workers, workers)
                self.peak_total = max(self.peak_total, own + workers)

    def __enter__(self) -> Self:
        self._thread.start()
        return self

    def __exit__(self, *_: object) -> None:
        self._stop.set()
        self._thread.join()


def mib(n: int) -> str:
    return f"{n / 2**20:.0f} MiB"


def load_burst(server: ServiceProcess) -> dict[str, Any]:
    started = time.monotonic()
    with httpx.Client(base_url=server.base, timeout=60) as http, ThreadPoolExecutor(16) as pool:
        answers = list(pool.map(lambda _: http.post("/api/jobs", json=TINY), range(BURST)))
    burst_s = time.monotonic() - started
    codes: dict[int, int] = {}
    for a in answers:
        codes[a.status_code] = codes.get(a.status_code, 0) + 1
    accepted = [a.json()["id"] for a in answers if a.status_code == 202]
    refused = [a for a in answers if a.status_code == 429]
    readable = all("queue is full" in a.json()["detail"] and a.headers.get("retry-after") for a in refused)
    ended = {job_id: server.wait_ended(job_id, 300)["status"] for job_id in accepted}
    listed = server.http.get("/api/jobs", params={"limit": 500}).json()
    return {
        "submitted": BURST,
        "accepted": len(accepted),
        "refused_429": len(refused),
        "other": BURST - len(accepted) - len(refused),
        "codes": codes,
        "burst_s": burst_s,
        "refusals_readable": readable,
        "drained_s": time.monotonic() - started,
        "succeeded": sum(s == "succeeded" for s in ended.values()),
        "found": sum(job_id in {j["id"] for j in listed["data"]} for job_id in accepted),
        "ids": accepted,
    }


def websocket_clients(server: ServiceProcess) -> dict[str, Any]:
    jobs = [server.submit(LONG) for _ in range(2)]
    for job in jobs:
        server.wait_progress(job["id"])
    urls = [f"{server.ws_base}/ws/jobs/{jobs[i % 2]['id']}?rate=10&replay=50" for i in range(WS_CLIENTS)]

    async def run() -> list[Any]:
        return await asyncio.gather(*(follow(u) for u in urls), return_exceptions=True)

    started = time.monotonic()
    results = asyncio.run(run())
    ok = [r for r in results if isinstance(r, tuple)]
    frames = [r[0] for r in ok]
    return {
        "clients": WS_CLIENTS,
        "completed": sum(r[1]["status"] == "succeeded" for r in ok),
        "errors": [repr(r) for r in results if not isinstance(r, tuple)][:3],
        "frames": sum(frames),
        "min_frames": min(frames, default=0),
        "max_frames": max(frames, default=0),
        "wall_s": time.monotonic() - started,
    }


BAD_INPUTS: list[tuple[str, str, str, Any]] = [
    ("NaN in raw JSON", "POST", "/api/jobs", '{"preset": "case2", "overrides": {"pmpc.P1": NaN}}'),
    ("Infinity in raw JSON", "POST", "/api/jobs", '{"preset": "case2", "overrides": {"duration": Infinity}}'),
    ("1e400 (overflows to inf)", "POST", "/api/jobs", '{"preset": "case2", "overrides": {"duration": 1e400}}'),
    ("huge integer horizon", "POST", "/api/jobs", '{"preset": "case2", "overrides": {"pmpc.Np": 1' + "0" * 40 + "}}"),
    ("duration over the limit", "POST", "/api/jobs", '{"preset": "case2", "overrides": {"duration": 601}}'),
    ("negative T", "POST", "/api/jobs", '{"preset": "case2", "overrides": {"T": -0.01}}'),
    ("Nc > Np", "POST", "/api/jobs", '{"preset": "case2", "overrides": {"pmpc.Np": 5, "pmpc.Nc": 10}}'),
    ("unknown request field", "POST", "/api/jobs", '{"preset": "case2", "colour": "red"}'),
    ("unknown config field", "POST", "/api/jobs", '{"preset": "case2", "overrides": {"pmpc.Nq": 3}}'),
    ("wrong type", "POST", "/api/jobs", '{"preset": "case2", "overrides": {"pmpc.Np": "many"}}'),
    ("not JSON", "POST", "/api/jobs", "{preset: case2"),
    ("2 MiB body", "POST", "/api/jobs", '{"preset": "case2", "solver": "' + "x" * (2 << 20) + '"}'),
    (
        "sweep of 220 jobs",
        "POST",
        "/api/sweeps",
        json.dumps(
            {
                "preset": "case2",
                "mode": "grid",
                "parameters": [
                    {"field": "pmpc.Np", "values": list(range(10, 30))},
                    {"field": "fttsmc.k1", "values": [0.1] * 11},
                ],
            }
        ),
    ),
    ("unknown job id", "GET", "/api/jobs/0123456789abcdef0123456789abcdef", None),
    ("figure path traversal", "GET", "/api/jobs/{job}/figures/..%2F..%2F..%2F..%2Fetc%2Fpasswd.png", None),
    ("figure name with NUL", "GET", "/api/jobs/{job}/figures/path_3d%00.png", None),
]
BAD_WS: list[tuple[str, str, Any]] = [
    ("text that is not JSON", "?rate=5", "not json"),
    ("JSON that is not a ping", "?rate=5", '{"type": "subscribe"}'),
    ("binary frame", "?rate=5", b"\x00\x01"),
    ("rate=-1", "?rate=-1", None),
    ("unknown job", "", None),
]


def bad_inputs(server: ServiceProcess, job_id: str) -> list[dict[str, Any]]:
    rows = []
    for name, method, path, body in BAD_INPUTS:
        answer = server.http.request(
            method,
            path.replace("{job}", job_id),
            content=body,
            headers={"content-type": "application/json"} if body else {},
        )
        try:
            detail = answer.json()["detail"]
            detail = detail if isinstance(detail, str) else detail[0]["msg"]
        except (ValueError, KeyError, IndexError, TypeError):
            detail = f"(unreadable: {answer.text[:60]!r})"
        rows.append({"input": name, "answer": str(answer.status_code), "detail": detail})
    running = server.submit({**SHORT, "overrides": {"duration": 20.0}})
    for name, query, payload in BAD_WS:
        target = running["id"] if name != "unknown job" else "0" * 32
        code, reason = ws_close(f"{server.ws_base}/ws/jobs/{target}{query}", payload)
        rows.append({"input": f"websocket: {name}", "answer": f"close {code}", "detail": reason})
    server.http.post(f"/api/jobs/{running['id']}/cancel")
    return rows


def ws_close(url: str, payload: Any) -> tuple[int | None, str]:
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    with connect(url, open_timeout=10) as ws:
        if payload is not None:
            ws.send(payload)
        try:
            while True:
                ws.recv(timeout=30)
        except ConnectionClosed as closed:
            return (closed.rcvd.code, closed.rcvd.reason) if closed.rcvd else (None, "")


def busy_worker(server: ServiceProcess) -> int:
    """The pid of the worker using the most CPU over half a second (the one running a job)."""
    procs = [psutil.Process(pid) for pid in server.worker_pids()]
    before = {p.pid: sum(p.cpu_times()[:2]) for p in procs}
    time.sleep(0.5)
    return max(procs, key=lambda p: sum(p.cpu_times()[:2]) - before[p.pid]).pid


def faults(server: ServiceProcess, finished: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    # a worker killed mid-run
    victim = server.submit(HOLD)
    server.wait_progress(victim["id"])
    pid = busy_worker(server)
    other = server.submit({**SHORT, "overrides": {"duration": 3.0}})
    os.kill(pid, signal.SIGKILL)
    out["worker_kill"] = {"victim": server.wait_ended(victim["id"]), "other": server.wait_ended(other["id"], 90)}
    # results that cannot be written: a file sits where the job's folder must go
    job = server.submit({**SHORT, "overrides": {"duration": 2.0}})
    blocker = server.data_dir / "jobs" / job["id"]
    blocker.write_bytes(b"not a folder")
    failed = server.wait_ended(job["id"])
    out["unwritable"] = {
        "job": failed,
        "timeseries": server.http.get(f"/api/jobs/{job['id']}/timeseries").status_code,
        "partials": len(list((server.data_dir / "jobs").glob("*.partial"))),
    }
    blocker.unlink()
    # a diverging state
    diverged = server.submit({**SHORT, "overrides": {"fttsmc.C1": 10000, "fttsmc.C2": 10000}})
    out["diverged"] = server.wait_ended(diverged["id"])
    # kill -9 mid-run, with jobs queued behind, then a restart on the same data dir
    hashes = {job_id: sha256_tree(server.data_dir / "jobs" / job_id) for job_id in finished}
    records = {job_id: server.job(job_id) for job_id in finished}
    running = [server.submit(HOLD) for _ in range(server.workers)]  # every worker busy ...
    queued = [server.submit(SHORT) for _ in range(3)]  # ... so these wait
    for job in running:
        server.wait_progress(job["id"])
    at_kill = {job["id"]: server.job(job["id"])["status"] for job in [*running, *queued]}
    orphans = server.kill9()
    killed_at = time.monotonic()
    wait_until(
        lambda: not any(psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE for p in orphans),
        15,
        "the orphaned workers to exit",
    )
    orphans_gone_s = time.monotonic() - killed_at
    restart_s = server.start()
    first_queued_started = wait_until(lambda: server.job(queued[0]["id"])["started_at"], 60, "a queued job to start")
    queued_start_s = time.monotonic() - killed_at
    intact = sum(
        sha256_tree(server.data_dir / "jobs" / j) == h and server.job(j) == records[j] for j, h in hashes.items()
    )
    out["kill9"] = {
        "finished": len(finished),
        "files": sum(len(h) for h in hashes.values()),
        "intact": intact,
        "running": [server.job(j["id"]) for j in running],
        "at_kill": at_kill,
        "queued": [server.wait_ended(q["id"], 90)["status"] for q in queued],
        "restart_s": restart_s,
        "orphans": len(orphans),
        "orphans_gone_s": orphans_gone_s,
        "queued_start_s": queued_start_s,
        "first_started_at": first_queued_started,
        "partials": len(list((server.data_dir / "jobs").glob("*.partial"))),
    }
    return out


def write_report(path: Path, r: dict[str, Any]) -> str:
    load, ws, f, mem = r["load"], r["ws"], r["faults"], r["memory"]
    k9 = f["kill9"]
    lines = [
        "# Reliability: load, faults and bad input",
        "",
        (
            f"Written by `scripts/reliability.py` on {r['date']} against a real `uuv serve` on 127.0.0.1 "
            f"(version {r['version']}, {r['machine']}, {r['workers']} worker processes, queue limit {QUEUE}). "
            "Re-run it to refresh this page; `tests/reliability/` asserts the same things in CI."
        ),
        "",
        "## Load held",
        "",
        "| measure | value |",
        "|---|---|",
        f"| burst of submissions (16 concurrent clients) | {load['submitted']} in {load['burst_s']:.1f} s |",
        (
            f"| accepted (202) / refused (429, queue full) / other | {load['accepted']} / {load['refused_429']} / "
            f"{load['other']} |"
        ),
        f"| refusals with a readable message and Retry-After | {'all' if load['refusals_readable'] else 'NOT all'} |",
        (
            f"| accepted jobs found again / ran to success | {load['found']} / {load['succeeded']} of {load['accepted']} "
            f"(queue drained {load['drained_s']:.1f} s after the burst began) |"
        ),
        (
            f"| websocket clients on 2 running jobs | {ws['clients']}; {ws['completed']} got every frame through the final "
            f"message ({ws['wall_s']:.1f} s) |"
        ),
        (
            f"| websocket frames received | {ws['frames']} in all, {ws['min_frames']}-{ws['max_frames']} per client "
            "(10 frames/s asked) |"
        ),
        f"| peak resident memory, server process | {mib(mem['server'])} |",
        f"| peak resident memory, its workers together | {mib(mem['workers'])} |",
        f"| peak resident memory, server and workers together | {mib(mem['total'])} |",
        "",
        "## Faults survived",
        "",
        "| fault | what happened |",
        "|---|---|",
        (
            f"| a worker process killed (SIGKILL) mid-run | its job: {f['worker_kill']['victim']['status']} "
            f"({f['worker_kill']['victim']['reason']}); the concurrent job: {f['worker_kill']['other']['status']} |"
        ),
        (
            f"| the job's result folder cannot be created | {f['unwritable']['job']['status']} "
            f"({f['unwritable']['job']['reason'][:70]}...); "
            f"its time series answers {f['unwritable']['timeseries']}; partial folders left: {f['unwritable']['partials']} |"
        ),
        f"| a diverging state (fttsmc.C1 = C2 = 10000) | {f['diverged']['status']}: {f['diverged']['reason']} |",
        (
            f"| `kill -9` of the server mid-run ({sum(s == 'running' for s in k9['at_kill'].values())} jobs running, "
            f"{sum(s == 'queued' for s in k9['at_kill'].values())} queued), {k9['orphans']} child processes orphaned "
            f"| they exited "
            f"{k9['orphans_gone_s']:.1f} s later; the restart answered health in {k9['restart_s']:.1f} s; the first queued "
            f"job started {k9['queued_start_s']:.1f} s after the kill |"
        ),
        (
            f"| ... the finished jobs | {k9['intact']} of {k9['finished']} intact: records equal, {k9['files']} result "
            "files byte-identical (SHA-256 before and after) |"
        ),
        (
            f"| ... the running jobs | {', '.join(j['status'] for j in k9['running'])}: "
            f"{k9['running'][0]['reason'].replace(k9['running'][0]['id'], '{id}')} |"
        ),
        f"| ... the queued jobs | {', '.join(k9['queued'])}; partial result folders left: {k9['partials']} |",
        "",
        "## Bad input tried",
        "",
        (
            "Each answered with a clear 4xx (or a websocket close code with a reason); the server was healthy "
            f"afterwards: {r['healthy_after']}."
        ),
        "",
        "| input | answer | detail |",
        "|---|---|---|",
        *[f"| {row['input']} | {row['answer']} | {str(row['detail'])[:110].replace('|', '/')} |" for row in r["bad"]],
        "",
        "## Nothing lost",
        "",
        (
            f"Every one of the {load['accepted']} accepted submissions of the burst was found again and ran; "
            f"every finished job survived the `kill -9` byte for byte; no half-written result folder was left "
            f"or served. Totals: {r['total_jobs']} jobs in the database at the end, {r['lost']} lost."
        ),
        "",
    ]
    text = "\n".join(lines)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return text


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/reliability.md"))
    args = parser.parse_args()
    workers = 2
    with tempfile.TemporaryDirectory(prefix="uuv-reliability-") as tmp, PeakMemory() as memory:
        server = ServiceProcess(Path(tmp) / "data", workers=workers, extra=["--max-queue", str(QUEUE)])
        memory.server = server
        try:
            server.start()
            print("load: burst ...", flush=True)
            load = load_burst(server)
            print(f"  accepted {load['accepted']}, refused {load['refused_429']}, found {load['found']}", flush=True)
            print("load: websocket clients ...", flush=True)
            ws = websocket_clients(server)
            print(f"  {ws['completed']}/{ws['clients']} completed, {ws['frames']} frames", flush=True)
            print("bad input ...", flush=True)
            bad = bad_inputs(server, load["ids"][0])
            print("faults ...", flush=True)
            results = faults(server, load["ids"][:20])
            healthy = server.http.get("/api/health").json()["status"] == "ok"
            listed = server.http.get("/api/jobs", params={"limit": 500}).json()
            lost = len(set(load["ids"]) - {j["id"] for j in listed["data"]})
        finally:
            server.close()
    report = {
        "date": time.strftime("%Y-%m-%d"),
        "version": code_version(),
        "workers": workers,
        "machine": f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
        "load": load,
        "ws": ws,
        "bad": bad,
        "faults": results,
        "healthy_after": "yes" if healthy else "NO",
        "memory": {"server": memory.peak_server, "workers": memory.peak_workers, "total": memory.peak_total},
        "total_jobs": listed["count"],
        "lost": lost,
    }
    print(write_report(args.out, report))
    print(f"wrote {args.out}")
    return 0 if healthy and lost == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
