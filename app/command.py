"""How to start the ``uuv`` command of this interpreter's environment (for ``uuv bench``, which times
whole commands, and for the tests that drive the command line)."""

from __future__ import annotations

import sys
from pathlib import Path


def uuv_command() -> list[str]:
    """The ``uuv`` entry point beside this interpreter (``python -m app.cli`` if it is not installed)."""
    script = Path(sys.executable).with_name("uuv")
    return [str(script)] if script.exists() else [sys.executable, "-m", "app.cli"]
