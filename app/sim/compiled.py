"""Compiling CasADi functions to native code, cached on disk and in the process.

CasADi evaluates an SX function in a virtual machine; the unrolled RK4 of the plant costs tens of
microseconds there and a few as C. :func:`compiled` generates C for a function, builds a shared
library with the system C compiler once, and loads it with ``casadi.external``. Without a C
compiler, with ``UUV_NO_COMPILE=1``, or when the build fails (with a warning), the function is
returned as it is: same results, slower.

Two ways to name a library:

- ``compiled(name, build, key)``: the library is ``<name>_<hash of key>.so``; ``key`` (see
  :func:`shape_key`) holds what shapes the graph and a hash of the builder modules' source, so
  ``build()`` runs only when the library is missing or compilation is unavailable. Use this one.
- ``compiled(fn)``: keyed by a hash of the built graph itself (the graph is built every time).

``compiled_source(name, source)`` builds hand-written C in CasADi's external-function API the same
way (app.sim.clock). A graph may call libraries loaded here (its ``External`` functions: the
generated C calls them by name and the library is linked against them) and daqp (``conic(..., "daqp")``: CasADi generates its
call, linked with the static daqp that ships with CasADi). A daqp solve that fails returns its point
and lets the function go on, as in CasADi's virtual machine with ``error_on_fail=False`` (the
generated caller would otherwise end the whole function on the solver's non-fatal -1 and leave its
outputs unwritten). Any other solver in the graph (qpOASES, ipopt) cannot be generated; the build
fails and the graph runs uncompiled, with a warning.

A loaded library (and, without a compiler, a keyed graph) is kept in the process's bounded cache
(app.sim.cache), so later runs in a worker, a sweep or ``uuv compare`` load nothing again. CasADi releases the GIL and its graphs are not thread-safe: a thread that
builds or loads graphs holds :func:`casadi_graphs`, and lets it go while gcc compiles (a
subprocess), so a thread pool compiles different libraries in parallel (one lock per library; see
app/prepare.py) and a Dask worker's threads build their runs one at a time.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import warnings
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path
from types import ModuleType
from typing import cast

import casadi as ca

from app.sim.cache import CACHE

# -O1: the 16-sub-step plant compiles in 2.3 s of CPU instead of 3.0 s (-O2) and runs as fast (5.7 us
# per call); both keep IEEE arithmetic (no -ffast-math), so results are equal. -ffp-contract=off: no
# a*b+c fused into one rounding, as in CasADi's virtual machine, even where the compiler's default
# target has FMA (x86-64-v3 distributions); the generated C calls the C library for sin, cos, exp...
# as the virtual machine does (docs/repeatability.md).
CFLAGS = ("-O1", "-ffp-contract=off", "-shared", "-fPIC")
_LOCKS: dict[str, threading.Lock] = {}
_LOCKS_GUARD = threading.Lock()
GRAPHS: Counter[str] = Counter()  # graphs built per library name (by compiled's caller in the fn form)
LIBRARIES: Counter[str] = Counter()  # native libraries compiled per name


def cache_dir() -> Path:
    """Where compiled libraries live: ``$UUV_CACHE_DIR`` or ``~/.cache/uuv-docking``."""
    return Path(os.environ.get("UUV_CACHE_DIR", Path.home() / ".cache" / "uuv-docking"))


def can_compile() -> bool:
    """Whether :func:`compiled` builds native libraries here (a C compiler, ``UUV_NO_COMPILE`` unset)."""
    return _compiler() is not None


def _compiler() -> str | None:
    if os.environ.get("UUV_NO_COMPILE") == "1":
        return None
    return shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")


@cache
def source_hash(*module_names: str) -> str:
    """A hash of the source files of ``module_names`` (a changed model changes every key built on it)."""
    digest = hashlib.sha256()
    for name in sorted(module_names):
        module: ModuleType = sys.modules.get(name) or __import__(name, fromlist=["_"])
        digest.update(Path(module.__file__ or "").read_bytes())
    return digest.hexdigest()[:16]


def shape_key(modules: tuple[str, ...], **shaping: object) -> str:
    """A stable key of a library: its shaping arguments (``repr`` of hashable values) and the
    source hash of the modules whose code builds its graph."""
    args = ",".join(f"{k}={shaping[k]!r}" for k in sorted(shaping))
    return f"{args};src={source_hash(*modules)};casadi={ca.CasadiMeta.version()}"


def compiled(
    fn: ca.Function | str, build: Callable[[], ca.Function] | None = None, key: str | None = None
) -> ca.Function:
    """``compiled(name, build, key)`` or ``compiled(fn)``: the function as a native library (built on
    first use), or the plain function when it cannot be compiled."""
    links: tuple[str, ...] = ()
    if isinstance(fn, ca.Function):
        graph = fn
        try:
            links = _links(fn)
        except LookupError as exc:
            warnings.warn(f"running {fn.name()} uncompiled (slower): {exc}", RuntimeWarning, stacklevel=2)
            return fn
        name, digest = (
            fn.name(),
            hashlib.sha256(f"{fn.serialize()};{CFLAGS};{links};{_DAQP_FAILURE.pattern}".encode()).hexdigest()[:20],
        )
        GRAPHS[name] += 1  # the caller built it to call us
        make: Callable[[], ca.Function] = lambda: graph
    else:
        if build is None or key is None:
            raise TypeError("compiled(name, build, key) needs the builder and the key")
        name, digest, make = fn, hashlib.sha256(f"{fn};{key};{CFLAGS}".encode()).hexdigest()[:20], _counted(fn, build)
    compiler = _compiler()
    if compiler is None:
        return CACHE.get_or_build(("graph", name, digest), make) if build is not None else make()
    built: list[ca.Function] = []  # the graph, once made (what runs if the library cannot be made)

    def generate(library: Path) -> None:
        built.append(make())
        _build(built[0], name, library, compiler, links or _links(built[0]))  # a keyed graph's links: once made

    loaded = _library(name, cache_dir() / f"{name}_{digest}.so", generate, "running it uncompiled (slower)")
    return loaded if loaded is not None else (built[0] if built else make())


def compiled_source(name: str, source: str) -> ca.Function | None:
    """Hand-written C ``source`` defining ``name`` through CasADi's external API, as a native
    library (built on first use and linkable into generated graphs like any other here); None
    without a C compiler or when the build fails (with a warning)."""
    compiler = _compiler()
    if compiler is None:
        return None
    digest = hashlib.sha256(f"{source};{CFLAGS}".encode()).hexdigest()[:20]

    def write(library: Path) -> None:
        with _building(library) as tmp:
            path = tmp / f"{name}.c"
            path.write_text(source)
            _compile(compiler, path, tmp / library.name)

    return _library(name, cache_dir() / f"{name}_{digest}.so", write, "going without it")


def _library(name: str, library: Path, build: Callable[[Path], None], instead: str) -> ca.Function | None:
    """The loaded ``library`` (made by ``build(library)`` when missing; loaded once per process);
    None when it cannot be made or loaded, with a warning saying what happens ``instead``."""
    library_lock = _lock(str(library))
    with _outside_casadi():  # never wait for a library while holding CasADi: its holder may need CasADi
        library_lock.acquire()
    try:
        if (loaded := CACHE.get(("library", str(library)))) is not None:
            return cast(ca.Function, loaded)
        try:
            if not library.exists():
                LIBRARIES[name] += 1
                build(library)
            loaded = ca.external(name, str(library))
        except (OSError, subprocess.SubprocessError, RuntimeError) as exc:
            warnings.warn(f"no native {name}, {instead}: {exc}", RuntimeWarning, stacklevel=3)
            return None
        CACHE.put(("library", str(library)), loaded)
        return loaded
    finally:
        library_lock.release()


_CASADI = threading.Lock()
_HOLDING = threading.local()


@contextmanager
def casadi_graphs() -> Iterator[None]:
    """Hold the process's CasADi lock while building or loading graphs (re-entrant per thread)."""
    if getattr(_HOLDING, "held", False):
        yield
        return
    with _CASADI:
        _HOLDING.held = True
        try:
            yield
        finally:
            _HOLDING.held = False


@contextmanager
def _outside_casadi() -> Iterator[None]:
    """Let other threads use CasADi meanwhile, if this one holds it."""
    if not getattr(_HOLDING, "held", False):
        yield
        return
    _HOLDING.held = False
    _CASADI.release()
    try:
        yield
    finally:
        _CASADI.acquire()
        _HOLDING.held = True


def _counted(name: str, build: Callable[[], ca.Function]) -> Callable[[], ca.Function]:
    def run() -> ca.Function:
        GRAPHS[name] += 1
        return build()

    return run


def _lock(path: str) -> threading.Lock:
    with _LOCKS_GUARD:
        return _LOCKS.setdefault(path, threading.Lock())


_CASADI_DIR = Path(ca.__file__).parent


def _links(fn: ca.Function) -> tuple[str, ...]:
    """What the C of ``fn`` is linked with: the libraries of the loaded functions it calls, and
    CasADi's static daqp (with its headers) when it embeds a daqp solver."""
    library_of = {hash(loaded): str(key[1]) for key, loaded in CACHE.items() if key[0] == "library"}
    called = fn.find_functions()
    external = [f for f in called if f.class_name() == "External"]
    if unknown := [f.name() for f in external if hash(f) not in library_of]:
        raise LookupError(f"calls {', '.join(unknown)}, not loaded by compiled() in this process")
    libraries = sorted({library_of[hash(f)] for f in external})
    if any(f.class_name() == "DaqpInterface" for f in called):
        libraries += [f"-I{_CASADI_DIR / 'include'}", str(_CASADI_DIR / "libdaqpstat.a")]
    return (*libraries, "-Wl,-z,defs") if libraries else ()  # a symbol left undefined fails the link, not a call


_DAQP_FAILURE = re.compile(r"if \(!d_qp\.success\) \{\s*return -1;\s*\}")


def _continue_after_failed_solves(source: Path) -> None:
    """Drop the generated ``return -1`` after a failed daqp solve (see the module docstring)."""
    text, count = _DAQP_FAILURE.subn("", source.read_text())
    if count == 0:
        raise RuntimeError("no daqp failure return found in the generated code (CasADi changed its codegen?)")
    source.write_text(text)


def _build(fn: ca.Function, name: str, library: Path, compiler: str, links: tuple[str, ...] = ()) -> None:
    with _building(library) as tmp:
        source = tmp / f"{name}.c"
        generator = ca.CodeGenerator(source.name, {"with_header": False})
        generator.add(fn)
        generator.generate(f"{tmp}/")
        if any(link.endswith("libdaqpstat.a") for link in links):
            _continue_after_failed_solves(source)
        _compile(compiler, source, tmp / library.name, links)


@contextmanager
def _building(library: Path) -> Iterator[Path]:
    """A scratch folder beside ``library``; the library compiled in it replaces ``library`` atomically
    (concurrent processes never load a half-written library)."""
    library.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=library.parent) as tmp:
        yield Path(tmp)
        os.replace(Path(tmp) / library.name, library)


def _compile(compiler: str, source: Path, output: Path, links: tuple[str, ...] = ()) -> None:
    with _outside_casadi():
        subprocess.run(
            [compiler, *CFLAGS, "-o", str(output), str(source), *links, "-lm"],
            check=True,
            capture_output=True,
            timeout=300,
        )
