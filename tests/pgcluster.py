"""A throwaway PostgreSQL cluster on loopback, for the tests and ``scripts/``: made with Debian's
binaries (package ``postgresql``, under /usr/lib/postgresql/*/bin) in a fresh temporary folder,
started on a free 127.0.0.1 port, stopped and removed at the end. Never a server someone else runs.

PostgreSQL refuses to run as root; as root the cluster runs as the ``postgres`` system user (the
Debian package creates it), which owns the cluster's folder. The server trusts loopback
connections of its superuser ``uuv`` (nothing but this machine can reach it). Durability is off
(fsync, synchronous commit): a test cluster need not survive a power cut, and it is quicker.

Test code: nothing in the package uses it.
"""

from __future__ import annotations

import os
import pwd
import shutil
import subprocess
import tempfile
import uuid
from pathlib import Path
from typing import Any, Self

import psycopg

from tests.probe import free_port

SUPERUSER = "uuv"
SYSTEM_USER = "postgres"  # who runs the cluster when we are root
NOT_INSTALLED = "PostgreSQL's server binaries (Debian's postgresql package: `make system-test-deps`)"


def postgres_bin() -> Path:
    """The folder of the newest installed PostgreSQL's initdb and pg_ctl; FileNotFoundError if none."""
    found = sorted(Path("/usr/lib/postgresql").glob("*/bin/initdb"), key=lambda p: int(p.parent.parent.name))
    if found:
        return found[-1].parent
    on_path = shutil.which("initdb")
    if on_path is None:
        raise FileNotFoundError(NOT_INSTALLED)
    return Path(on_path).resolve().parent


class ThrowawayCluster:
    """``initdb`` + ``pg_ctl start`` in a new temporary folder; :meth:`create_database` hands out
    empty databases; :meth:`stop` (or leaving the ``with`` block) stops the server and removes it all."""

    def __init__(self) -> None:
        self.bin = postgres_bin()
        self.port = free_port()
        self.user = pwd.getpwnam(SYSTEM_USER) if os.geteuid() == 0 else None
        self.root: Path | None = None

    def _run(self, *args: str) -> None:
        """A PostgreSQL program, as the cluster's owner; its output in the error if it fails."""
        extra: dict[str, Any] = {"user": self.user.pw_uid, "group": self.user.pw_gid} if self.user else {}
        done = subprocess.run(
            [str(self.bin / args[0]), *args[1:]],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
            cwd=self.root,  # its own folder: the caller's may be closed to the postgres user
            **extra,
        )
        if done.returncode != 0:
            raise RuntimeError(f"{args[0]} failed ({done.returncode}): {done.stdout}{done.stderr}")

    def start(self) -> None:
        # /tmp itself, not pytest's tmp folders: those are root's, mode 0700, closed to the postgres user
        self.root = Path(tempfile.mkdtemp(prefix="uuv-pg-"))
        if self.user is not None:
            os.chown(self.root, self.user.pw_uid, self.user.pw_gid)
        data = self.root / "data"
        self._run("initdb", "-D", str(data), "-U", SUPERUSER, "--auth=trust", "-E", "UTF8", "--no-locale", "-N")
        options = (
            f"-c listen_addresses=127.0.0.1 -p {self.port} -k {self.root} "
            "-c fsync=off -c synchronous_commit=off -c full_page_writes=off -c max_connections=200"
        )
        self._run(
            "pg_ctl", "-D", str(data), "-l", str(self.root / "server.log"), "-o", options, "-w", "-t", "60", "start"
        )

    def stop(self) -> None:
        if self.root is None:
            return
        root, self.root = self.root, None
        try:
            if (root / "data" / "postmaster.pid").exists():
                self._run("pg_ctl", "-D", str(root / "data"), "-m", "fast", "-w", "-t", "60", "stop")
        finally:
            shutil.rmtree(root, ignore_errors=True)

    def url(self, database: str = "postgres", driver: str = "postgresql+psycopg") -> str:
        return f"{driver}://{SUPERUSER}@127.0.0.1:{self.port}/{database}"

    def create_database(self) -> str:
        """A new, empty database; its SQLAlchemy URL (``postgresql+psycopg://``)."""
        name = f"uuv_{uuid.uuid4().hex[:12]}"
        with psycopg.connect(self.url(driver="postgresql"), autocommit=True) as connection:
            connection.execute(f'CREATE DATABASE "{name}"')  # a generated name, not data
        return self.url(name)

    def log(self) -> str:
        path = None if self.root is None else self.root / "server.log"
        return path.read_text(errors="replace") if path is not None and path.exists() else ""

    def __enter__(self) -> Self:
        self.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self.stop()
