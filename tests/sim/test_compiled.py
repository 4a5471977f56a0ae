"""Native compilation changes speed, never results, and falls back when it cannot build."""

import casadi as ca
import numpy as np
import pytest

from app.sim import compiled as native
from app.sim.cache import ProcessCache
from app.sim.clock import native_clock
from app.sim.compiled import compiled
from app.sim.model import VehicleModel
from app.sim.params import PAPER_REMUS
from app.sim.plant import plant_step_function


def test_compiled_plant_step_matches_the_casadi_vm(tmp_path, monkeypatch):
    monkeypatch.setenv("UUV_CACHE_DIR", str(tmp_path))
    fn = plant_step_function(VehicleModel(PAPER_REMUS), 0.01, 4)
    native = compiled(fn)
    assert native.class_name() != fn.class_name(), "expected a loaded native library"
    assert len(list(tmp_path.glob("plant_step_*.so"))) == 1
    rng = np.random.default_rng(1)
    for _ in range(5):
        x, tau, tau_d, v_c = rng.normal(size=12), rng.normal(size=6) * 100, rng.normal(size=6), rng.normal(size=3)
        assert np.array_equal(np.asarray(fn(x, tau, tau_d, v_c)), np.asarray(native(x, tau, tau_d, v_c)))


def test_unbuildable_falls_back_with_a_warning(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("UUV_CACHE_DIR", str(blocker / "cache"))
    x = ca.SX.sym("x")
    fn = ca.Function("square", [x], [x**2])
    with pytest.warns(RuntimeWarning, match="uncompiled"):
        assert compiled(fn) is fn


def test_a_graph_calling_a_library_unknown_here_runs_uncompiled(tmp_path, monkeypatch):
    """The generated C calls a library's function by name: unless this process loaded that library
    (and so knows which file to link), the graph is not compiled, rather than failing at its call."""
    monkeypatch.setenv("UUV_CACHE_DIR", str(tmp_path))
    x = ca.SX.sym("x")
    inner = compiled(ca.Function("cube", [x], [x**3]))
    assert inner.class_name() == "External"
    y = ca.MX.sym("y")
    outer = ca.Function("cube_plus_one", [y], [inner(y) + 1])
    linked = compiled(outer)
    assert linked.class_name() == "External" and float(linked(2.0)) == 9.0
    monkeypatch.setattr(native, "CACHE", ProcessCache())  # as if another process had loaded `cube`
    with pytest.warns(RuntimeWarning, match="cube, not loaded"):
        assert compiled(ca.Function("cube_plus_two", [y], [inner(y) + 2])).class_name() == "MXFunction"


def test_the_clock_times_what_runs_between_its_readings_in_generated_code(tmp_path, monkeypatch):
    """A reading fed the value it passed on follows the work on it, in the VM and as generated C
    linked against the clock's library; without a compiler there is no clock."""
    monkeypatch.setenv("UUV_CACHE_DIR", str(tmp_path))
    clock = native_clock()
    assert clock is not None and clock.class_name() == "External"
    x = ca.MX.sym("x")
    started, y = clock(x)
    for _ in range(3000):  # some microseconds of work on the passed-on value
        y = ca.sin(y) + ca.cos(y)
    ended, z = clock(y)
    graph = ca.Function("timed", [x], [z, ended - started])
    generated = compiled(graph)
    assert generated.class_name() == "External", "linked against the clock's library"
    for fn in (graph, generated):
        value, elapsed = (float(v) for v in fn(0.3))
        assert value == pytest.approx(float(graph(0.3)[0]), abs=0) and 0 < elapsed < 1.0, (fn.class_name(), elapsed)
    monkeypatch.setenv("UUV_NO_COMPILE", "1")
    assert native_clock() is None
