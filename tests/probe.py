"""A real ``uuv serve`` process on loopback, driven from outside: the one launcher of the tests,
the benchmarks and ``scripts/reliability.py`` (start, wait until healthy, kill -9, restart on the
same data dir, measure).

Test code: nothing in the package uses it (scripts/ and benchmarks/ run as modules from the
repository's root, ``python -m scripts.reliability``, to import it).
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import json
import os
import signal
import socket
import subprocess
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, Self

import httpx
import psutil
import websockets

from app.command import uuv_command
from app.messages import ENDED

SHORT = {"preset": "case2", "overrides": {"duration": 0.5}, "figures": False}  # about 1 s of work
# paced, so that it lasts at least 10 s however fast the machine computes: time to act mid-run
LONG = {"preset": "case2", "overrides": {"duration": 60.0}, "figures": False, "pace": 6.0}


def free_port() -> int:
    """A TCP port free on 127.0.0.1 right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until(predicate: Callable[[], Any], timeout: float, what: str, poll: float = 0.05) -> Any:
    """Poll ``predicate`` until it returns something truthy; AssertionError after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(poll)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


async def follow(url: str) -> tuple[int, dict[str, Any]]:
    """Follow a job's websocket: the frames received before its final message, and that message."""
    frames = 0
    async with websockets.connect(url, open_timeout=30, max_size=None) as ws:
        while True:
            message = json.loads(await asyncio.wait_for(ws.recv(), 60))
            if message["type"] == "final":
                return frames, message
            frames += 1


def sha256_tree(folder: Path) -> dict[str, str]:
    """Relative path to SHA-256 of every file under ``folder``."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


class ServiceProcess:
    """``uuv serve`` on 127.0.0.1 and a free port, on ``data_dir``; an HTTP client for it.

    With ``scene=True`` the 3D scene runs too, on its own free port (``scene_base``); the server's
    output goes to ``log_path`` (by default beside the data dir)."""

    def __init__(
        self,
        data_dir: Path,
        workers: int = 2,
        token: str | None = None,
        extra: Sequence[str] = (),
        port: int | None = None,
        scene: bool = False,
        log_path: Path | None = None,
    ) -> None:
        self.data_dir = data_dir
        self.workers = workers
        self.token = token
        self.extra = list(extra)
        self.port = port or free_port()
        self.scene_port = free_port()
        self.scene = scene
        self.base = f"http://127.0.0.1:{self.port}"
        self.ws_base = f"ws://127.0.0.1:{self.port}"
        self.scene_base = f"http://127.0.0.1:{self.scene_port}"
        self.process: subprocess.Popen[bytes] | None = None
        self.log_path = log_path or data_dir.parent / f"{data_dir.name}-serve-{self.port}.log"
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.http = httpx.Client(base_url=self.base, headers=headers, timeout=30.0)

    def command(self) -> list[str]:
        return [
            *uuv_command(),
            "serve",
            "--host",
            "127.0.0.1",
            "--port",
            str(self.port),
            "--data-dir",
            str(self.data_dir),
            "--workers",
            str(self.workers),
            *(() if self.scene else ("--no-scene",)),
            "--scene-port",
            str(self.scene_port),
            *self.extra,
        ]

    def start(self, timeout: float = 60.0) -> float:
        """Start the server; the seconds until its health route answered."""
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        if self.token:
            env["UUV_API_TOKEN"] = self.token
        else:
            env.pop("UUV_API_TOKEN", None)
        self.data_dir.mkdir(parents=True, exist_ok=True)
        log = self.log_path.open("ab")
        started = time.monotonic()
        self.process = subprocess.Popen(self.command(), stdout=log, stderr=subprocess.STDOUT, env=env)
        log.close()
        wait_until(self.healthy, timeout, f"the server on port {self.port} to answer (log: {self.log_path})", 0.1)
        return time.monotonic() - started

    def healthy(self) -> bool:
        if self.process is not None and self.process.poll() is not None:
            raise AssertionError(f"the server exited with {self.process.returncode}: {self.log()[-2000:]}")
        try:
            if self.http.get("/api/health", timeout=2.0).status_code != 200:
                return False
            return not self.scene or httpx.get(self.scene_base, timeout=2.0).status_code == 200
        except httpx.TransportError:
            return False

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def worker_pids(self) -> list[int]:
        if self.process is None:
            return []
        try:
            return [c.pid for c in psutil.Process(self.process.pid).children(recursive=True)]
        except psutil.NoSuchProcess:
            return []

    def rss_bytes(self) -> tuple[int, int]:
        """Resident memory of the server process and of all its workers together (bytes)."""
        if self.process is None:
            return 0, 0
        try:
            server = psutil.Process(self.process.pid)
            own = server.memory_info().rss
            children = 0
            for child in server.children(recursive=True):
                try:
                    children += child.memory_info().rss
                except psutil.NoSuchProcess:
                    pass
            return own, children
        except psutil.NoSuchProcess:
            return 0, 0

    def kill9(self) -> list[int]:
        """SIGKILL the server process only (as a crash would); the pids of the workers it left."""
        assert self.process is not None, "the server is not running"
        orphans = self.worker_pids()
        self.process.send_signal(signal.SIGKILL)
        self.process.wait(10)
        self.process = None
        return orphans

    def stop(self) -> int | None:
        """Stop the server with SIGINT (SIGKILL after 20 s); its exit code."""
        if self.process is None:
            return None
        process, self.process = self.process, None
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(10)
        return process.returncode

    def close(self) -> None:
        self.stop()
        self.http.close()

    # the API

    def submit(self, body: dict[str, Any]) -> dict[str, Any]:
        answer = self.http.post("/api/jobs", json=body)
        if answer.status_code != 202:
            raise AssertionError(f"submission refused: {answer.status_code} {answer.text}")
        return answer.json()

    def job(self, job_id: str) -> dict[str, Any]:
        answer = self.http.get(f"/api/jobs/{job_id}")
        if answer.status_code != 200:
            raise AssertionError(f"job {job_id}: {answer.status_code} {answer.text}")
        return answer.json()

    def wait_ended(self, job_id: str, timeout: float = 60.0) -> dict[str, Any]:
        def ended() -> dict[str, Any] | None:
            job = self.job(job_id)
            return job if job["status"] in ENDED else None

        return wait_until(ended, timeout, f"job {job_id} to end", 0.1)

    def wait_progress(self, job_id: str, timeout: float = 60.0) -> dict[str, Any]:
        def going() -> dict[str, Any] | None:
            job = self.job(job_id)
            if job["status"] in ENDED:
                raise AssertionError(f"job ended before it could be caught mid-run: {job}")
            return job if job["status"] == "running" and job["progress"] > 0 else None

        return wait_until(going, timeout, f"job {job_id} to make progress", 0.1)

    def __enter__(self) -> Self:
        self.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


@contextlib.contextmanager
def tiny_disk(mount_point: Path, size: str) -> Iterator[str | None]:
    """A tmpfs of ``size`` (e.g. ``"8m"``) mounted at ``mount_point`` while the block runs (as root):
    yields None, or why mounting was refused (nothing is mounted then)."""
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mount_point)],
        check=False,
        capture_output=True,
        text=True,
    )
    if mounted.returncode != 0:
        yield mounted.stderr.strip() or f"mount exited {mounted.returncode}"
        return
    try:
        yield None
    finally:
        subprocess.run(["umount", "--lazy", str(mount_point)], check=False)


def fill(disk: Path, room: int) -> Path:
    """Fill ``disk`` to the last byte, then free ``room`` bytes; the filler file."""
    filler = disk / "filler"
    with filler.open("wb", buffering=0) as f:  # unbuffered: nothing is left to flush (and fail) on close
        try:
            while True:
                f.write(b"\0" * 65536)
        except OSError:
            pass
    os.truncate(filler, max(0, filler.stat().st_size - room))
    return filler
