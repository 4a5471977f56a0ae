"""Cold start: build the native libraries a run needs, concurrently, before the run builds them.

Each library is compiled by gcc in a subprocess, so a thread pool compiles them in parallel; the
run's constructors then load them from the process cache (app.sim.compiled). The native batches
(app.control.fused), linked against the others, are built last. Once per shape and process: a
worker prepares each kind of job once.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from functools import partial

from app.config.schema import RunConfig, SolverConfig
from app.control.fttsmc import fttsmc_step
from app.control.mpc import kinematic_solver
from app.control.mpc_smc import smc_step
from app.control.observer import observer_step
from app.sim.clock import native_clock
from app.sim.compiled import casadi_graphs
from app.sim.params import VEHICLES, VehicleParams
from app.sim.plant import plant_step
from app.sim.trajectory import run_reference
from app.simulate import build_loop


@dataclass(frozen=True)
class Shape:
    """What decides which libraries a run loads (hashable)."""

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

    @classmethod
    def of(cls, cfg: RunConfig) -> Shape:
        neurons = cfg.observer.neurons if cfg.observer.kind != "none" else None
        params = VEHICLES[cfg.vehicle.params]
        p = cfg.pmpc
        shaping = (cfg.controller, params, cfg.T, cfg.vehicle.substeps, p.Np, p.Nc, p.prediction, cfg.solver)
        return cls(*shaping, neurons, cfg.fused)


def native_tasks(s: Shape) -> list[Callable[[], object]]:
    """One zero-argument builder per native library a run of shape ``s`` loads, slowest first."""
    tasks: list[Callable[[], object]] = [partial(plant_step, s.params, s.T, s.substeps)]
    if s.controller == "pmpc-fttsmc" and s.neurons is not None:
        tasks.append(partial(observer_step, s.params, s.T, s.neurons, s.substeps))
    if s.controller in ("pmpc-fttsmc", "mpc-smc") and s.solver.name != "ipopt":
        for soft in (True, False):
            tasks.append(partial(kinematic_solver, s.prediction, soft, s.T, s.Np, s.Nc, s.solver))
    if s.controller == "pmpc-fttsmc":
        tasks.append(partial(fttsmc_step, s.params, s.T))
    if s.controller == "mpc-smc":
        tasks.append(partial(smc_step, s.params, s.T))
    if s.fused:
        tasks.append(native_clock)
    return tasks


Report = Callable[[int, int], None]  # (libraries ready, libraries needed), as the build goes


def prepare(cfg: RunConfig, report: Report | None = None) -> None:
    """Build every native library a run of ``cfg`` needs, in parallel, then its native batches;
    once per shape and process. ``report(ready, total)`` hears when the build starts and as each
    library is ready (nothing when the shape was prepared before)."""
    shape = Shape.of(cfg)
    if shape in _BATCHES_BUILT or (not shape.fused and shape in _SHAPES_BUILT):
        return
    total = len(native_tasks(shape)) + shape.fused
    tell = report or (lambda ready, total: None)
    tell(0, total)
    prepare_shape(shape, lambda ready: tell(ready, total))
    if shape.fused:
        build_loop(cfg, run_reference(cfg))  # the batch graph is kept for the process (app.control.fused)
        _BATCHES_BUILT.add(shape)
        tell(total, total)


_BATCHES_BUILT: set[Shape] = set()
_SHAPES_BUILT: set[Shape] = set()


def prepare_shape(shape: Shape, report: Callable[[int], None] | None = None) -> None:
    """The libraries of :func:`prepare` for one shape, once per process; ``report(ready)`` as each
    one is."""
    if shape in _SHAPES_BUILT:
        return
    tasks = native_tasks(shape)
    with ThreadPoolExecutor(max_workers=len(tasks)) as pool:
        futures = [pool.submit(_holding_casadi, task) for task in tasks]
        for ready, future in enumerate(as_completed(futures), 1):
            future.result()
            if report is not None:
                report(ready)
    _SHAPES_BUILT.add(shape)


def _holding_casadi(task: Callable[[], object]) -> None:
    """``task`` with the CasADi lock, which the compiler's wait lets go (app.sim.compiled)."""
    with casadi_graphs():
        task()
