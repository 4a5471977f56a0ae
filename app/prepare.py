"""Cold start: build the native libraries a run needs, concurrently, before the run builds them.

Each library is compiled by gcc in a subprocess, so a thread pool compiles them in parallel; the
run's constructors then load them from the process cache (app.sim.cache). Each controller declares
its own pieces (``pieces(cfg)``, beside its class in the registry). The loop's own graphs, linked
against the others (the native batches of app.control.fused, or the stages of app.control.staged),
are built last. Once per shape while the cache
keeps it: a worker prepares each kind of job once.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from functools import partial

from app.config.schema import NavigationConfig, RunConfig, SolverConfig
from app.control.registry import CONTROLLERS
from app.sim.actuators import ACTUATIONS, actuator_step
from app.sim.cache import CACHE
from app.sim.clock import native_clock
from app.sim.compiled import casadi_graphs
from app.sim.navigation import graph_config
from app.sim.params import VEHICLES, VehicleParams
from app.sim.plant import plant_step
from app.sim.trajectory import run_reference
from app.simulate import build_loop


@dataclass(frozen=True)
class Shape:
    """What decides which libraries a run loads (hashable): the key of a prepared shape."""

    controller: str
    params: VehicleParams
    T: float
    substeps: int
    Np: int
    Nc: int
    prediction: str  # the kinematic MPC's reading of J (pmpc.prediction)
    solver: SolverConfig
    neurons: int | None  # None: no observer
    fused: bool  # the closed loop runs as native batches (RunConfig.fused)
    navigation: NavigationConfig | None  # None: perfect navigation (the estimator's library is shaped by it)
    actuation: tuple[str, tuple[float, ...]] | None  # vehicle.actuation and its weights; None: generalized forces

    @classmethod
    def of(cls, cfg: RunConfig) -> Shape:
        neurons = cfg.observer.neurons if cfg.observer.kind != "none" else None
        params = VEHICLES[cfg.vehicle.params]
        p = cfg.pmpc
        shaping = (cfg.controller, params, cfg.T, cfg.vehicle.substeps, p.Np, p.Nc, p.prediction, cfg.solver)
        navigation = graph_config(cfg.navigation) if cfg.navigation.kind == "acoustic" else None
        v = cfg.vehicle
        actuation = (v.actuation, v.allocation_weights) if v.actuation in ACTUATIONS else None
        return cls(*shaping, neurons, cfg.fused, navigation, actuation)  # the current is an input: one shape


def native_tasks(cfg: RunConfig) -> list[Callable[[], object]]:
    """One zero-argument builder per native library a run of ``cfg`` loads: the plant's, those its
    controller declares (``pieces``), its actuators' (vehicle.actuation), and the clock of the native
    batches."""
    tasks: list[Callable[[], object]] = [
        partial(plant_step, VEHICLES[cfg.vehicle.params], cfg.T, cfg.vehicle.substeps),
        *CONTROLLERS[cfg.controller].pieces(cfg),
    ]
    if (actuation := ACTUATIONS.get(cfg.vehicle.actuation)) is not None:
        tasks.append(partial(actuator_step, actuation, cfg.T, cfg.vehicle.allocation_weights))
    if cfg.fused:
        tasks.append(native_clock)
    return tasks


Report = Callable[[int, int], None]  # (libraries ready, libraries needed), as the build goes


def prepare(cfg: RunConfig, report: Report | None = None) -> None:
    """Build every native library a run of ``cfg`` needs, in parallel, then the loop's graphs;
    once per shape while the process's cache (app.sim.cache) keeps it. ``report(ready, total)`` hears
    when the build starts and as each library is ready (nothing when the shape was prepared before)."""
    shape = Shape.of(cfg)
    tasks = native_tasks(cfg)
    total = len(tasks) + 1
    tell = report or (lambda ready, total: None)
    CACHE.get_or_build(("prepared", shape), partial(_build_all, tasks, lambda ready: tell(ready, total)))
    # the loop's graphs are kept in the cache too (app.control.fused, app.control.staged)
    CACHE.get_or_build(("prepared loop", shape), partial(_build_loop, cfg, lambda: tell(total, total)))


def _build_all(tasks: list[Callable[[], object]], report: Callable[[int], None]) -> bool:
    report(0)
    with ThreadPoolExecutor(max_workers=len(tasks)) as pool:
        futures = [pool.submit(_holding_casadi, task) for task in tasks]
        for ready, future in enumerate(as_completed(futures), 1):
            future.result()
            report(ready)
    return True


def _build_loop(cfg: RunConfig, built: Callable[[], None]) -> object:
    loop = build_loop(cfg, run_reference(cfg))
    built()
    return loop


def _holding_casadi(task: Callable[[], object]) -> None:
    """``task`` with the CasADi lock, which the compiler's wait lets go (app.sim.compiled)."""
    with casadi_graphs():
        task()
