"""Fresh solver memory per run (app.sim.fresh): a run equals, to the bit, the same run made first in
a fresh process, whatever ran before it in its own (a test process, a study's pool process)."""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from pathlib import Path
from unittest.mock import patch

import casadi as ca
import numpy as np
import pytest
from numpy.typing import NDArray

from app.config.loader import load_config
from app.config.schema import RunConfig
from app.control.mpc import KinematicMPC
from app.control.pmpc import PMPC
from app.sim.buffered import BufferedFunction
from app.sim.fresh import renewable, run_memory
from app.simulate import simulate
from app.workflows.pool import quiet_worker

# Short case2 runs on each solver path: qpOASES hot starts from its last working set, OSQP keeps its
# workspace; the default daqp run is fused, and with HMPC and its fallback infeasible from
# k_T1 = 110 on, every sample from 111 needs the qpOASES backup (the soft problem's solver, the same
# function as qpOASES' SMPC): each batch holding one is run again in the virtual machine, 89
# solves hot started in turn; ipopt carries nothing between solves.
RUNS: dict[str, dict[str, object]] = {
    "qpoases": {"solver.name": "qpoases", "duration": 2.0},
    "osqp": {"solver.name": "osqp", "duration": 0.5},
    "daqp-backups": {"duration": 2.0, "allocator.k_T1": 110, "allocator.k_T2": 160},
    "ipopt": {"solver.name": "ipopt", "duration": 0.3},
}
BACKUPS = {"daqp-backups": list(range(111, 200))}  # the samples that need the backup
ORDER = ["qpoases", "daqp-backups", "osqp", "qpoases", "ipopt", "daqp-backups", "osqp", "qpoases"]

Logs = tuple[NDArray[np.float64], NDArray[np.float64]]


def infeasible(mpc: KinematicMPC) -> None:
    """Every variable pinned to 0 and every constraint row asked to reach 5 (rad, or m of depth): no
    point satisfies the rows, whatever the solver returns (tests/control/test_fused.py)."""
    arrays = mpc.arrays
    arrays["lbx"][:] = arrays["ubx"][:] = 0.0
    arrays["lbg"][:], arrays["ubg"][:] = 5.0, np.inf


def configure_failing(pmpc: PMPC, cfg: RunConfig) -> None:
    CONFIGURE(pmpc, cfg)
    for name in ("hmpc", "rescue"):  # the backup keeps the true problem
        infeasible(pmpc.mpcs[name])


CONFIGURE = PMPC.configure


def logs(name: str) -> Logs:
    """The x and tau logs of run ``name`` of :data:`RUNS`."""
    with patch.object(PMPC, "configure", configure_failing) if name == "daqp-backups" else nullcontext():
        result = simulate(load_config("case2", RUNS[name]))
    assert result.status == "succeeded", result.reason
    if name in BACKUPS:
        retried = [e.k for e in result.events if e.kind == "fallback_retried"]
        assert retried == BACKUPS[name], f"{name}: the backup ran on {retried}"
    return result.log.x, result.log.tau


def in_turn(names: list[str]) -> list[Logs]:
    return [logs(name) for name in names]


@pytest.fixture(scope="module")
def first_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Logs]:
    """Each run of :data:`RUNS` as the first run of a fresh (spawned) process."""
    spawn = multiprocessing.get_context("spawn")
    log = tmp_path_factory.mktemp("fresh") / "native.log"
    with ProcessPoolExecutor(2, spawn, initializer=quiet_worker, initargs=(str(log),), max_tasks_per_child=1) as pool:
        return dict(zip(RUNS, pool.map(logs, RUNS), strict=True))


def assert_as_first(runs: list[Logs], first_runs: dict[str, Logs], where: str) -> None:
    for i, (name, (x, tau)) in enumerate(zip(ORDER, runs, strict=True)):
        x0, tau0 = first_runs[name]
        assert np.array_equal(x, x0) and np.array_equal(tau, tau0), (
            f"{where}: run {i} ({name}, after {ORDER[:i]}) differs from its first run in a fresh process "
            f"by up to {np.abs(x[:, :3] - x0[:, :3]).max():.3g} m in position"
        )


@pytest.mark.slow
def test_runs_in_one_process_equal_their_first_runs_in_fresh_ones(first_runs):
    assert_as_first(in_turn(ORDER), first_runs, "this process")


@pytest.mark.slow
def test_runs_in_turn_in_a_study_pool_process_equal_their_first_runs(first_runs, tmp_path: Path):
    """A study's worker pool (app.workflows.study: forked, quiet) of one process running them in turn."""
    with ProcessPoolExecutor(1, initializer=quiet_worker, initargs=(str(tmp_path / "native.log"),)) as pool:
        runs = pool.submit(in_turn, ORDER).result()
    assert_as_first(runs, first_runs, "a pool process")


@pytest.mark.slow
def test_the_mpc_baseline_repeats_in_one_process():
    """ipopt's NLP of the ``mpc`` baseline, copied for each run (two runs, not a fresh process: its
    NLP takes seconds to build)."""
    cfg = load_config("case2", {"controller": "mpc", "duration": 0.1})
    first, second = simulate(cfg), simulate(cfg)
    assert first.status == second.status == "succeeded", first.reason
    assert np.array_equal(first.log.x, second.log.x) and np.array_equal(first.log.tau, second.log.tau)


def qp_solver(name: str) -> ca.Function:
    """``argmin (x - g)^2`` by a QP solver, as a graph around it."""
    conic = ca.conic(f"{name}_qp", "qpoases", {"h": ca.Sparsity.dense(1, 1)}, {"printLevel": "none"})
    g = ca.MX.sym("g")
    return ca.Function(name, [g], [conic(h=2, g=-2 * g)["x"]], ["g"], ["x"])


def test_a_run_shares_one_instance_of_a_solver_and_the_next_run_has_its_own():
    solver = renewable(qp_solver("renewed"), lambda: qp_solver("renewed"))
    outside = BufferedFunction(solver)
    with run_memory():
        first = [BufferedFunction(solver) for _ in range(2)]
    with run_memory():
        second = BufferedFunction(solver)
    assert outside.evaluates is solver, "outside a run's setup the function itself"
    assert first[0].evaluates is first[1].evaluates, "the run's buffers share its instance (and its memory)"
    assert first[0].evaluates is not solver and hash(second.evaluates) != hash(first[0].evaluates)
    assert second(g=0.5)["x"][0] == pytest.approx(0.5) and first[0](g=3.0)["x"][0] == pytest.approx(3.0)


def test_a_solver_whose_memory_would_outlive_the_run_is_refused():
    solver = qp_solver("not_renewable")
    with run_memory(), pytest.raises(RuntimeError, match="not_renewable embeds a solver but is not renewable"):
        BufferedFunction(solver)
