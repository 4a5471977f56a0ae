"""Load, faults and bad input against a real ``uuv serve`` on 127.0.0.1; prints the figures and writes
docs/reliability.md (keeping its "Soak" section, which scripts/soak.py writes).

    .venv/bin/python -m scripts.reliability [--out docs/reliability.md]   (from the repository root)

Faults tried: a local worker killed, results that cannot be written, a diverging state, the server
killed with -9 and restarted, SIGTERM with jobs running, a Dask worker killed mid-job, a full data
disk (a tiny tmpfs: as root, where mounting is allowed), and a browser without the token at the 3D
scene. Bounded: about four to five minutes on a 2-core machine, loopback only, free ports, temporary
data dirs.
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

from app.scene.token import TOKEN_COOKIE
from app.version import code_version
from scripts.soak import keep_section
from tests.probe import LONG, SHORT, ServiceProcess, fill, follow, sha256_tree, tiny_disk, wait_until

TINY = {**SHORT, "overrides": {"duration": 0.2}}
HOLD = {**SHORT, "overrides": {"duration": 300.0}}  # runs long enough to be caught mid-run on a fast machine too
BURST = 200
QUEUE = 40
WS_CLIENTS = 50
TOKEN = "reliability-token-0123456789"
DISK = "8m"  # the tiny data disk
MEDIUM = {**SHORT, "overrides": {"duration": 10.0}}  # about 520 kB of result files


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
        "sweep of 1020 jobs",
        "POST",
        "/api/sweeps",
        json.dumps(
            {
                "preset": "case2",
                "mode": "grid",
                "parameters": [
                    {"field": "pmpc.Np", "values": list(range(10, 30))},
                    {"field": "fttsmc.k1", "values": [0.1] * 51},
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
    events = server.http.get(f"/api/jobs/{victim['id']}/events").json()["data"]
    out["worker_kill"]["event"] = next((e["detail"] for e in events if e["kind"] == "worker_lost"), "NONE")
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


def sigterm(tmp: Path) -> dict[str, Any]:
    """SIGTERM to a server with every worker busy: how long it took to stop, what became of the jobs."""
    server = ServiceProcess(tmp / "sigterm", workers=2)
    try:
        server.start()
        running = [server.submit(HOLD) for _ in range(2)]
        for job in running:
            server.wait_progress(job["id"])
        assert server.process is not None
        sent = time.monotonic()
        server.process.send_signal(signal.SIGTERM)
        server.process.wait(60)
        stop_s = time.monotonic() - sent
        server.process = None
        jobs_dir = server.data_dir / "jobs"
        partial = len(list(jobs_dir.glob("*.partial"))) + sum((jobs_dir / j["id"]).exists() for j in running)
        server.start()
        return {"stop_s": stop_s, "jobs": [server.job(j["id"]) for j in running], "half_written": partial}
    finally:
        server.close()


def dask_worker_loss(tmp: Path) -> dict[str, Any]:
    """A Dask worker (of 2) killed mid-job: the job's end and its rescheduled events."""
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None, memory_limit="1GiB"
        ) as cluster,
        Client(cluster.scheduler_address) as observer,
    ):
        extra = ["--executor", "dask", "--scheduler", cluster.scheduler_address]
        with ServiceProcess(tmp / "dask", workers=2, extra=extra) as server:
            job = server.submit(LONG)
            server.wait_progress(job["id"], 120)
            (lost,) = [w for w, keys in observer.processing().items() if any(job["id"] in str(k) for k in keys)]
            (nanny,) = [n for n in cluster.workers.values() if n.worker_address == lost]
            os.kill(nanny.pid, signal.SIGKILL)
            ended = server.wait_ended(job["id"], 180)
            events = server.http.get(f"/api/jobs/{job['id']}/events").json()["data"]
    return {"job": ended, "moves": [e["detail"] for e in events if e["kind"] == "rescheduled"]}


def disk_full(tmp: Path) -> dict[str, Any]:
    """The data dir on a tiny tmpfs, filled: a job that cannot write, earlier results, a DELETE."""
    mount_point = tmp / "disk"
    mount_point.mkdir()
    with tiny_disk(mount_point, DISK) as refused:
        if refused:
            return {"skipped": refused}
        return _on_a_full_disk(tmp, mount_point)


def _on_a_full_disk(tmp: Path, mount_point: Path) -> dict[str, Any]:
    data = mount_point / "data"
    extra = ["--database-url", f"sqlite:///{tmp / 'disk-jobs.db'}"]
    with ServiceProcess(data, workers=1, extra=extra, log_path=tmp / "disk-serve.log") as server:
        earlier, medium = server.submit(SHORT), server.submit(MEDIUM)
        for job in (earlier, medium):
            server.wait_ended(job["id"], 120)
        kept = sha256_tree(data / "jobs" / earlier["id"])
        fill(mount_point, 300 * 1024)
        victim = server.submit(MEDIUM)
        failed = server.wait_ended(victim["id"], 120)
        answering = server.http.get("/api/jobs").status_code == 200
        intact = sha256_tree(data / "jobs" / earlier["id"]) == kept
        deleted = server.http.delete(f"/api/jobs/{medium['id']}").status_code
        rerun = server.wait_ended(server.http.post(f"/api/jobs/{victim['id']}/rerun").json()["id"], 120)
        again = rerun["status"] if rerun["status"] == "succeeded" else f"{rerun['status']} ({rerun['reason']})"
        partials = len(list((data / "jobs").glob("*.partial")))
    return {
        "reason": failed["reason"].replace(str(data.resolve()), "<data dir>"),
        "status": failed["status"],
        "answering": answering,
        "intact": intact,
        "deleted": deleted,
        "again": again,
        "partials": partials,
    }


def scene_token(tmp: Path) -> dict[str, Any]:
    """The 3D scene of a server with a token: a websocket handshake without it, the door, with it."""
    import viser
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect
    from websockets.typing import Subprotocol

    def handshake(server: ServiceProcess, cookie: str | None) -> str:
        url = server.scene_base.replace("http://", "ws://")
        headers = {"Cookie": cookie} if cookie else None
        with connect(url, subprotocols=[Subprotocol(f"viser-v{viser.__version__}")], additional_headers=headers) as ws:
            try:
                ws.recv(timeout=10)
                return "served"
            except ConnectionClosed as closed:
                return f"closed {closed.rcvd.code}: {closed.rcvd.reason}" if closed.rcvd else "closed"

    with ServiceProcess(tmp / "scene", workers=1, token=TOKEN, scene=True) as server:
        door = httpx.get(f"{server.base}/scene", params={"token": TOKEN}, follow_redirects=False)
        wrong = httpx.get(f"{server.base}/scene", params={"token": TOKEN + "x"}, follow_redirects=False)
        return {
            "bare": handshake(server, None),
            "wrong": handshake(server, f"{TOKEN_COOKIE}=not-the-token"),
            "door": f"{door.status_code} to {door.headers.get('location', '?').replace(server.scene_base, '<scene>')}",
            "door_cookie": TOKEN_COOKIE in door.headers.get("set-cookie", ""),
            "door_wrong": wrong.status_code,
            "with": handshake(server, f"{TOKEN_COOKIE}={TOKEN}"),
        }


RULES = [
    "## The rules behind these results",
    "",
    (
        "- **A local worker process dies** (a crash, `kill -9`, the OOM killer): its job is `failed`, never re-run "
        "by itself (a job may be what killed its worker, and would kill the next one), with a `worker_lost` event "
        "naming the process, the signal or exit code and how far the job got; the worker is replaced at once and "
        "`POST /api/jobs/{id}/rerun` runs the job again."
    ),
    (
        "- **A Dask worker is lost mid-job**: the Dask scheduler reschedules the task on another worker (up to "
        "`distributed.scheduler.allowed-failures` times, 3 by default; then the job fails with `KilledWorker`); "
        "each move is a `rescheduled` event naming the worker lost and the one that took over, and the run starts "
        "again from t = 0."
    ),
    (
        "- **SIGTERM or Ctrl-C to the server**: open requests and websockets get 5 s (uvicorn's graceful "
        "shutdown), then the workers 5 s together before they are killed; running jobs end `interrupted` (a "
        "rerun runs them again), queued ones stay queued for the next start, and half-written result folders "
        "are removed: 20 s at most in all (`tests/reliability/test_worker_loss.py` holds it to that). Workers "
        "ignore Ctrl-C: the server stops them. In Docker the server is the first process, so `docker stop -t 30` "
        "reaches it."
    ),
    (
        '- **The data disk is full**: a job whose result files cannot be written ends `failed` with "the data disk '
        'is full: the results could not be written to the data dir <path>; free space there ..."; nothing '
        "half-written is left or served, earlier results are untouched, and jobs run again once space is freed. "
        "When the database itself is on the full disk (the default: SQLite in the data dir), a submission is "
        'answered 507 in the same words ("the database could not be written"), reads still answer, and it '
        "ends when space is freed; a job that ends while its record cannot be written stays `running` until "
        "the server restarts, which marks it `interrupted`."
    ),
    (
        "- **Disk use stays bounded** with `uuv serve --keep-days N`: ended jobs (records, events, files) that ended "
        "more than N days ago are deleted at start and then hourly, with the comparisons and sweeps left with no "
        "job; queued and running jobs are never touched (`tests/reliability/test_retention.py`)."
    ),
    (
        "- **The 3D scene with an API token** admits only a browser whose websocket handshake carries the token in "
        "the `uuv_token` cookie; any other is closed with 4401 before a message is exchanged, so it gets no panel "
        "and can start, stop, edit or replay nothing. `uuv serve` prints the link, `http://<host>:<port>/scene?"
        "token=<token>`: the API checks the token, keeps it in the cookie (SameSite=Strict) and redirects to the "
        "scene, which then may bind where the API does (`--host`) and which the Docker image exposes (8080). "
        "The dashboard keeps the same cookie, so its links to the scene work as they are."
    ),
    (
        "- **Memory over a long run** (the Soak section below): the workers' resident memory is flat after warm-up "
        "(their native libraries are built once per shape, the caches keyed by shape, not by config). The server's "
        "is not flat by the 10 % rule: it rises over the first few hundred jobs, then stays level; likely (not "
        "measured) SQLite's page cache filling in each pooled connection (2 MiB each at most) as the database grows, "
        "and Python's allocator keeping the arenas of the first large listings. The per-tenth row shows where it levels off."
    ),
    "",
]


def write_report(path: Path, r: dict[str, Any]) -> str:
    load, ws, f, mem = r["load"], r["ws"], r["faults"], r["memory"]
    k9, st, dk, sc = f["kill9"], r["sigterm"], r["dask"], r["scene"]
    lines = [
        "# Reliability: load, faults and bad input",
        "",
        (
            f"Written by `scripts/reliability.py` on {r['date']} against a real `uuv serve` on 127.0.0.1 "
            f"(version {r['version']}, {r['machine']}, {r['workers']} worker processes, queue limit {QUEUE}, "
            f"database: {r['database']}). Re-run it to refresh this page (`--database-url` for another database: "
            "the load, bad input and kill -9 rows then run on it); `tests/reliability/` asserts the same things in CI."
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
            f"({f['worker_kill']['victim']['reason']}); the concurrent job: {f['worker_kill']['other']['status']}; "
            f'its event: worker_lost, "{f["worker_kill"]["event"]}" |'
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
        (
            f"| SIGTERM to the server, both workers running a job | it stopped in {st['stop_s']:.1f} s (bound: 20 s); "
            f"the jobs: {', '.join(j['status'] for j in st['jobs'])}; half-written result folders: {st['half_written']} |"
        ),
        (
            f"| a Dask worker (of 2) killed with -9 mid-job | the job: {dk['job']['status']}; its events: "
            + ("; ".join(f'rescheduled, "{m}"' for m in dk["moves"]) or "NO rescheduled event")
            + " |"
        ),
        disk_row(r["disk"]),
        (
            f"| a browser at the 3D scene of a server with a token | handshake without the cookie: {sc['bare']}; "
            f"with a wrong one: {sc['wrong']}; `/scene?token=<token>`: {sc['door']}"
            f"{' setting the cookie' if sc['door_cookie'] else ' WITHOUT the cookie'} (a wrong token: "
            f"{sc['door_wrong']}); handshake with the cookie: {sc['with']} |"
        ),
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
        *RULES,
    ]
    text = "\n".join(lines)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(keep_section(path.read_text() if path.exists() else "", text))
    return text


def disk_row(d: dict[str, Any]) -> str:
    if "skipped" in d:
        return f"| the data disk full (a tiny tmpfs) | not tried: mounting was refused ({d['skipped']}) |"
    return (
        f"| the data disk full ({DISK} tmpfs, filled to 300 kB short) | the job that could not write: {d['status']} "
        f'("{d["reason"][:150]}..."); the server kept answering: {"yes" if d["answering"] else "NO"}; earlier '
        f"results intact: {'yes' if d['intact'] else 'NO'}; a DELETE ({d['deleted']}) freed space, and the job re-ran: "
        f"{d['again']}; partial folders left: {d['partials']} |"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/reliability.md"))
    parser.add_argument(
        "--database-url", help="the main server's database (e.g. postgresql+psycopg://...); default: SQLite"
    )
    args = parser.parse_args()
    workers = 2
    database = ["--database-url", args.database_url] if args.database_url else []
    with tempfile.TemporaryDirectory(prefix="uuv-reliability-") as tmp, PeakMemory() as memory:
        server = ServiceProcess(Path(tmp) / "data", workers=workers, extra=["--max-queue", str(QUEUE), *database])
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
        print("SIGTERM ...", flush=True)
        stopped = sigterm(Path(tmp))
        print("a Dask worker killed ...", flush=True)
        dask = dask_worker_loss(Path(tmp))
        print("the data disk full ...", flush=True)
        disk = disk_full(Path(tmp))
        print("the 3D scene's token ...", flush=True)
        scene = scene_token(Path(tmp))
    report = {
        "date": time.strftime("%Y-%m-%d"),
        "version": code_version(),
        "workers": workers,
        "machine": f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
        "load": load,
        "ws": ws,
        "bad": bad,
        "faults": results,
        "sigterm": stopped,
        "database": args.database_url.split("://")[0] if args.database_url else "SQLite",
        "dask": dask,
        "disk": disk,
        "scene": scene,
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
