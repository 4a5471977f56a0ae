"""Worker processes of the workflows that run many simulations (compare, study): what native
libraries print goes to a log file, not over a progress bar."""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator
from pathlib import Path

NATIVE_LOG = "native.log"  # what native libraries (ipopt, casadi) print in the workers


@contextlib.contextmanager
def native_output_to(log_path: Path) -> Iterator[None]:
    """For the block, what this process prints (file descriptors 1 and 2, and Python's
    ``sys.stdout``/``sys.stderr``) goes to ``log_path``; restored afterwards."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved_fds, saved_streams = (os.dup(1), os.dup(2)), (sys.stdout, sys.stderr)
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        with open(1, "w", buffering=1, closefd=False) as stream:
            sys.stdout = sys.stderr = stream
            try:
                yield
            finally:
                ctypes.CDLL(None).fflush(None)
                stream.flush()
    finally:
        sys.stdout, sys.stderr = saved_streams
        for target, saved in zip((1, 2), saved_fds, strict=True):
            os.dup2(saved, target)
            os.close(saved)
        os.close(fd)


def quiet_worker(log_path: str) -> None:
    """Send what this worker prints to ``log_path``: file descriptors 1 and 2 (C code) and Python's
    ``sys.stdout``/``sys.stderr`` (CasADi prints through them)."""
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    sys.stdout = sys.stderr = open(1, "w", buffering=1, closefd=False)  # noqa: SIM115 - for the process's life
