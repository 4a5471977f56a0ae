"""Compiling CasADi functions to native code, cached on disk.

CasADi evaluates an SX function in a virtual machine; the unrolled RK4 of the plant costs tens of
microseconds there and a few as C. :func:`compiled` generates C for a function, builds a shared
library with the system C compiler once (keyed by a hash of the function, so a changed model gets
a new library), and loads it with ``casadi.external``. Without a C compiler, with ``UUV_NO_COMPILE=1``, or when the build fails (with
a warning), the function is returned as it is: same results, slower.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
import warnings
from pathlib import Path

import casadi as ca

_LOCK = threading.Lock()


def cache_dir() -> Path:
    """Where compiled libraries live: ``$UUV_CACHE_DIR`` or ``~/.cache/uuv-docking``."""
    return Path(os.environ.get("UUV_CACHE_DIR", Path.home() / ".cache" / "uuv-docking"))


def _compiler() -> str | None:
    if os.environ.get("UUV_NO_COMPILE") == "1":
        return None
    return shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")


def compiled(fn: ca.Function) -> ca.Function:
    """``fn`` as a native library (built on first use), or ``fn`` itself when no compiler is found."""
    compiler = _compiler()
    if compiler is None:
        return fn
    digest = hashlib.sha256(fn.serialize().encode()).hexdigest()[:20]
    name = fn.name()
    library = cache_dir() / f"{name}_{digest}.so"
    with _LOCK:
        try:
            if not library.exists():
                _build(fn, name, library, compiler)
            return ca.external(name, str(library))
        except (OSError, subprocess.SubprocessError, RuntimeError) as exc:
            warnings.warn(f"running {name} uncompiled (slower): {exc}", RuntimeWarning, stacklevel=2)
            return fn


def _build(fn: ca.Function, name: str, library: Path, compiler: str) -> None:
    library.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=library.parent) as tmp:
        source = Path(tmp) / f"{name}.c"
        generator = ca.CodeGenerator(source.name, {"with_header": False})
        generator.add(fn)
        generator.generate(f"{tmp}/")
        partial = Path(tmp) / library.name
        subprocess.run(
            [compiler, "-O2", "-shared", "-fPIC", "-o", str(partial), str(source), "-lm"],
            check=True,
            capture_output=True,
            timeout=300,
        )
        os.replace(partial, library)  # atomic: concurrent processes never load a half-written library
