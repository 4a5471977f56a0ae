"""What the writer of a run's folder and its figures share: names of files and columns, and the
atomic write both use (so neither imports the other)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")  # eta (6,), nu (6,)
FIGURES_DIR = "figures"  # subfolder of a run's folder holding <name>.png


def atomic_write(path: Path, write: Callable[[Path], object]) -> None:
    """Run ``write(tmp)`` on a temporary file beside ``path``, then rename it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
