"""No rebuilds: libraries keyed without building the graph, built functions reused within a process,
and the libraries of a cold start built concurrently."""

import casadi as ca
import numpy as np
import pytest

from app.config.loader import load_config
from app.prepare import native_tasks, prepare
from app.sim import compiled as native
from app.sim.cache import CACHE, ProcessCache
from app.simulate import simulate


def _square() -> ca.Function:
    x = ca.SX.sym("x")
    return ca.Function("square", [x], [x**2])


def test_keyed_library_is_built_once_and_loaded_without_the_graph(tmp_path, monkeypatch):
    monkeypatch.setenv("UUV_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(native, "CACHE", ProcessCache())
    builds = []

    def build() -> ca.Function:
        builds.append(1)
        return _square()

    fn = native.compiled("square", build, "v1")
    assert fn.class_name() != _square().class_name(), "expected a loaded native library"
    assert float(fn(3.0)) == 9.0
    monkeypatch.setattr(native, "CACHE", ProcessCache())  # a new process: only the disk cache is left
    native.compiled("square", build, "v1")
    assert len(builds) == 1, "the graph was built again although its library exists"
    native.compiled("square", build, "v2")
    assert len(builds) == 2 and len(list(tmp_path.glob("square_*.so"))) == 2, "a new key builds a new library"


def test_keyed_library_falls_back_to_the_graph_without_a_compiler(monkeypatch):
    monkeypatch.setenv("UUV_NO_COMPILE", "1")
    fn = native.compiled("square", _square, "v1")
    assert fn.class_name() == _square().class_name() and float(fn(2.0)) == 4.0


def test_shape_key_changes_with_the_builder_source():
    a = native.shape_key(("app.sim.model",), T=0.01)
    assert a == native.shape_key(("app.sim.model",), T=0.01)
    assert a != native.shape_key(("app.sim.model",), T=0.02)
    assert a != native.shape_key(("app.sim.model", "app.sim.plant"), T=0.01)


@pytest.mark.parametrize("controller", ["pmpc-fttsmc", "mpc-smc", "mpc"])
def test_a_second_run_in_the_process_is_identical_and_builds_nothing(controller):
    """Every builder is memoised: the second run builds no graph (counted by app.sim.compiled),
    no NLP, and logs bit for bit the same."""
    cfg = load_config("case2", {"duration": 0.3 if controller == "mpc" else 2.0, "controller": controller})
    first = simulate(cfg)
    graphs, builds = native.GRAPHS.copy(), CACHE.builds.copy()
    second = simulate(cfg)
    assert native.GRAPHS == graphs, f"built again: {dict(native.GRAPHS - graphs)}"
    assert CACHE.builds == builds, f"built again: {dict(CACHE.builds - builds)}"
    for column in ("x", "tau", "nu_cmd", "tau_d_hat"):
        np.testing.assert_array_equal(getattr(second.log, column), getattr(first.log, column), err_msg=column)


@pytest.mark.parametrize(
    "varied",
    [
        {"navigation.seed": 7},
        {"disturbance.phases": [0.3, 1.1, 2.0, 0.5, 4.0, 6.0]},
        {"initial.eta0": [0.5, -0.2, 0, 0, 0, 0.1]},
        {"navigation.dvl_bias": 0.003, "navigation.initial_error": 1.0, "navigation.usbl_dropout_rate": 0.2},
    ],
    ids=["navigation.seed", "disturbance.phases", "initial.eta0", "navigation draws"],
)
def test_what_a_study_varies_builds_nothing_new(varied):
    """A docking study's runs differ in seeds, phases and starts: none of these shapes a graph, so
    after its first run a study compiles nothing (each new library would cost some 30 s here)."""
    base = {"duration": 1.0, "navigation.kind": "acoustic"}
    simulate(load_config("case2", base))
    graphs, builds = native.GRAPHS.copy(), CACHE.builds.copy()
    simulate(load_config("case2", {**base, **varied}))
    assert native.GRAPHS == graphs, f"built again: {dict(native.GRAPHS - graphs)}"
    assert CACHE.builds == builds, f"built again: {dict(CACHE.builds - builds)}"


@pytest.fixture
def fresh_process(tmp_path, monkeypatch):
    """As in a fresh process with an empty cache; the process's cache is cleared again after the
    test, so that later tests do not call libraries this one loaded from a folder that is gone."""
    monkeypatch.setenv("UUV_CACHE_DIR", str(tmp_path))
    CACHE.clear()
    yield
    CACHE.clear()


def test_prepare_builds_every_library_a_run_loads(tmp_path, fresh_process):
    """After prepare, the run itself compiles nothing."""
    cfg = load_config("case2", {"duration": 0.1})
    assert len(native_tasks(cfg)) == 7, "plant, allocator, observer, two QPs' data, FTTSMC, the clock"
    prepare(cfg)
    compiled_before = native.LIBRARIES.copy()
    assert simulate(cfg).status == "succeeded"
    assert native.LIBRARIES == compiled_before, f"the run compiled {dict(native.LIBRARIES - compiled_before)}"
    assert len(list(tmp_path.glob("*.so"))) == 8, "and the native batch, built after them"
