"""Side-by-side comparison of controllers on one scenario, beside the paper's numbers (Figs. 4-9)."""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

import numpy as np

from app.config.loader import apply_overrides
from app.config.schema import RunConfig
from app.prepare import prepare
from app.report.figures import save_figure, shade_phases
from app.report.paper import PAPER_CASE1, PROPOSED, mean_sample_iterations, reduction_pct
from app.report.writer import atomic_write, write_json, write_run
from app.sim.metrics import position_error
from app.sim.runner import RunLog
from app.simulate import RunResult, simulate
from app.workflows.pool import NATIVE_LOG, native_output_to, quiet_worker


def mean_iterations(result: RunResult) -> float | None:
    """Mean solver iterations per sample, summing the sub-problems solved in that sample."""
    log = result.log
    return mean_sample_iterations(log.scalars["iter_H"][: log.n], log.scalars["iter_S"][: log.n])


def summary_row(result: RunResult) -> dict[str, Any]:
    m = result.metrics
    solve = [m["solve_time_ms"][k] for k in ("H", "S") if m["solve_time_ms"][k]["count"]]
    iters = [m["iterations"][k]["max"] for k in ("H", "S") if m["iterations"][k]["max"] is not None]
    return {
        "controller": result.config.controller,
        "status": result.status,
        "settling_time_s": m["settling_time_s"],
        "rms_error_after_settling_m": m["rms_error_after_settling_m"],
        "max_error_after_settling_m": m["max_error_after_settling_m"],
        **{f"error_below_{level}m_from_s": t for level, t in m["error_stays_below_s"].items()},
        "mean_iterations": mean_iterations(result),
        "max_iterations": max(iters) if iters else None,
        "solve_ms_p50": max(s["p50"] for s in solve) if solve else None,
        "solve_ms_p99": max(s["p99"] for s in solve) if solve else None,
        "control_effort_Ns": m["control_effort_Ns"],
        "chattering_N": m["chattering_N"],
        "attitude_violation_s": {ph: v["time_in_violation_s"] for ph, v in m["phases"].items()},
        "wall_time_s": m["wall_time_s"],
    }


def ratios(rows: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Our reductions of PMPC-FTTSMC against each baseline, computed as the paper does."""
    ours = rows.get(PROPOSED)
    if ours is None:
        return {}
    return {
        name: {
            "iteration_reduction_pct": reduction_pct(ours["mean_iterations"], row["mean_iterations"]),
            "settling_reduction_pct": reduction_pct(ours["settling_time_s"], row["settling_time_s"]),
        }
        for name, row in rows.items()
        if name != PROPOSED
    }


def fmt(value: Any, unit: str = "") -> str:
    """A table cell: 3 significant digits, '-' for a missing value."""
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.3g}{unit}"
    return f"{value}{unit}"


ITERATIONS_NOTE = (
    "Iteration counts compare only within one solver; with `--solver ipopt` they compare with the paper's."
)
PAPER_RESULTS = {"case1": PAPER_CASE1}  # the paper compares controllers on its Case 1 only (section 4.2)


def paper_case(cfg: RunConfig) -> str:
    """The paper's case a scenario belongs to: ``case1`` for ``case1`` and ``case1-ltv``."""
    return cfg.name.split("-", 1)[0]


def paper_section(cfg: RunConfig, ours: dict[str, Any]) -> list[str]:
    """Our reductions beside the ones the paper reports for this scenario's case, if it reports any."""
    case = paper_case(cfg)
    paper = PAPER_RESULTS.get(case)
    if paper is None:
        return [
            "## Against the paper",
            "",
            f"The paper reports no comparison of controllers for {case} (only for Case 1, section 4.2).",
        ]
    lines = [
        f"## Against the paper ({case})",
        "",
        "| baseline | paper: fewer iterations | ours | paper: faster settling | ours |",
        "|---|---|---|---|---|",
    ]
    for name, r in ours.items():
        lines.append(
            f"| {name} | {fmt(paper['iteration_reduction_pct'].get(name), ' %')} | "
            f"{fmt(r['iteration_reduction_pct'], ' %')} | {fmt(paper['settling_reduction_pct'].get(name), ' %')} | "
            f"{fmt(r['settling_reduction_pct'], ' %')} |"
        )
    settling = ", ".join(f"{k} {v} s" for k, v in paper["settling_time_s"].items())
    return [*lines, "", f"Paper settling times ({case}): {settling}."]


def comparison_markdown(cfg: RunConfig, rows: dict[str, dict[str, Any]], ours: dict[str, Any]) -> str:
    keys = [
        "status",
        "settling_time_s",
        "rms_error_after_settling_m",
        "max_error_after_settling_m",
        *[k for k in next(iter(rows.values())) if k.startswith("error_below_")],
        "mean_iterations",
        "max_iterations",
        "solve_ms_p50",
        "solve_ms_p99",
        "control_effort_Ns",
        "chattering_N",
    ]
    lines = [
        f"# Comparison on {cfg.name} (solver {cfg.solver.name})",
        "",
        cfg.description,
        "",
        "| measure | " + " | ".join(rows) + " |",
        "|---|" + "---|" * len(rows),
    ]
    for key in keys:
        lines.append(f"| {key} | " + " | ".join(fmt(r[key]) for r in rows.values()) + " |")
    for phase in ("search", "transition", "docking"):
        lines.append(
            f"| attitude violation, {phase} (s) | "
            + " | ".join(fmt(r["attitude_violation_s"][phase]) for r in rows.values())
            + " |"
        )
    lines += ["", *paper_section(cfg, ours), "", ITERATIONS_NOTE]
    return "\n".join(lines) + "\n"


def overlay_figures(results: dict[str, RunResult], out_dir: Path) -> list[Path]:
    import matplotlib.pyplot as plt

    first = next(iter(results.values()))
    log0 = first.log
    paths = []
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*log0.p_d[: log0.n].T, "k--", lw=1, label="desired")
    for name, r in results.items():
        ax.plot(*r.log.x[: r.log.n, :3].T, lw=1.5, label=name)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(fontsize=8)
    ax.set_title(f"3D paths - {first.config.name} (Fig. 4)")
    save_figure(fig, out_dir / "paths_3d.png")
    paths.append(out_dir / "paths_3d.png")

    fig, (ax_xy, ax_xz) = plt.subplots(1, 2, figsize=(11, 4.8))
    for ax_, (i, j), label in ((ax_xy, (0, 1), "y (m)"), (ax_xz, (0, 2), "z (m)")):
        ax_.plot(log0.p_d[: log0.n, i], log0.p_d[: log0.n, j], "k--", lw=1, label="desired")
        for name, r in results.items():
            ax_.plot(r.log.x[: r.log.n, i], r.log.x[: r.log.n, j], lw=1.2, label=name)
        ax_.set_xlabel("x (m)")
        ax_.set_ylabel(label)
        ax_.grid(alpha=0.3)
        ax_.legend(fontsize=8)
    fig.suptitle("XY and XZ profiles (Fig. 5)")
    save_figure(fig, out_dir / "profiles.png")
    paths.append(out_dir / "profiles.png")

    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for ax_ in axes:
        shade_phases(ax_, log0.t[: log0.n], log0.phase[: log0.n])
        ax_.grid(alpha=0.3)
    for name, r in results.items():
        n, t = r.log.n, r.log.t[: r.log.n]
        err = r.log.x[:n, :3] - r.log.p_d[:n]
        for i in range(3):
            axes[i].plot(t, err[:, i], lw=1, label=name)
        axes[3].semilogy(t, np.maximum(position_error(r.log), 1e-6), lw=1, label=name)
    for i, label in enumerate(("x error (m)", "y error (m)", "z error (m)", "overall error (m)")):
        axes[i].set_ylabel(label)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Tracking errors (Figs. 8-9)")
    save_figure(fig, out_dir / "errors.png")
    paths.append(out_dir / "errors.png")

    fig, (ax_t, ax_b) = plt.subplots(1, 2, figsize=(12, 4), gridspec_kw={"width_ratios": [3, 1]})
    shade_phases(ax_t, log0.t[: log0.n], log0.phase[: log0.n])
    means, colours = {}, []
    for name, r in results.items():
        n = r.log.n
        total = np.nansum(np.vstack([r.log.scalars["iter_H"][:n], r.log.scalars["iter_S"][:n]]), axis=0)
        (line,) = ax_t.plot(r.log.t[:n], total, lw=0.8, label=name)
        colours.append(line.get_color())
        means[name] = mean_iterations(r) or 0.0
    ax_t.set_xlabel("t (s)")
    ax_t.set_ylabel("iterations per sample")
    ax_t.legend(fontsize=8)
    ax_t.grid(alpha=0.3)
    ax_b.bar(list(means), list(means.values()), color=colours)
    ax_b.set_ylabel("mean iterations")
    ax_b.tick_params(axis="x", labelrotation=20)
    fig.suptitle(f"Solver iterations ({first.config.solver.name}) (Figs. 6-7)")
    save_figure(fig, out_dir / "iterations.png")
    paths.append(out_dir / "iterations.png")
    return paths


# The order in which controllers start: the fast ones first, so that their results are written early
SPEED_ORDER = ("mpc-smc", PROPOSED, "mpc")
PROGRESS_EVERY = 50  # samples between progress reports of a worker


def by_speed(controllers: Sequence[str]) -> list[str]:
    """``controllers`` with the fast ones first (unknown ones in between, in their given order)."""
    rank = {name: i for i, name in enumerate(SPEED_ORDER)}
    return sorted(controllers, key=lambda name: rank.get(name, len(SPEED_ORDER) - 1))


def _run_one(cfg: RunConfig, out_dir: Path, progress: Any) -> RunResult:
    """One controller's run in a worker, written to ``out_dir/<controller>`` as soon as it ends."""
    prepare(cfg)
    name = cfg.controller

    def report(log: RunLog) -> bool:
        progress.put((name, log.n, log.t.size))
        return True

    result = simulate(cfg, callback=report if progress is not None else None, callback_every=PROGRESS_EVERY)
    write_run(result, out_dir / name)
    ctypes.CDLL(None).fflush(None)  # what C code printed reaches the log before the worker exits
    return result


def run_comparison(
    cfg: RunConfig,
    controllers: Sequence[str],
    out_dir: Path,
    workers: int = 2,
    on_done: Callable[[str], None] | None = None,
    on_progress: Callable[[str, int, int], None] | None = None,
) -> dict[str, Any]:
    """Run ``controllers`` on ``cfg`` (same plant, start, disturbance and reference) in worker
    processes, fast ones first, and write one run folder each as soon as it ends, with
    comparison.json and comparison.md over the controllers done so far; the overlay figures at
    the end. ``on_progress(name, samples_done, samples)`` reports each run as it goes; what the
    workers' native libraries print goes to ``out_dir/native.log``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    order = by_speed(controllers)
    configs = {name: apply_overrides(cfg, {"controller": name}) for name in order}  # validated names
    with native_output_to(out_dir / NATIVE_LOG):  # compile each library once, before the workers fork
        for name in order:
            prepare(configs[name])
    results: dict[str, RunResult] = {}
    report: dict[str, Any] = {}
    with contextlib.ExitStack() as stack:
        queue = stack.enter_context(multiprocessing.Manager()).Queue() if on_progress else None
        pool = stack.enter_context(
            ProcessPoolExecutor(
                max_workers=max(1, min(workers, len(order))),
                initializer=quiet_worker,
                initargs=(str(out_dir / NATIVE_LOG),),
            )
        )
        futures = {pool.submit(_run_one, configs[name], out_dir, queue): name for name in order}
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            _drain(queue, on_progress)
            for future in done:
                name = futures[future]
                results[name] = future.result()
                report = write_summary(cfg, {n: results[n] for n in controllers if n in results}, out_dir)
                if on_done:
                    on_done(name)
        _drain(queue, on_progress)
    overlay_figures({n: results[n] for n in controllers}, out_dir)  # tables and figures in the order asked
    return report


def _drain(queue: Any, on_progress: Callable[[str, int, int], None] | None) -> None:
    while queue is not None and on_progress is not None and not queue.empty():
        on_progress(*queue.get())


def write_summary(cfg: RunConfig, results: dict[str, RunResult], out_dir: Path) -> dict[str, Any]:
    """comparison.json and comparison.md over the controllers in ``results``."""
    rows = {name: summary_row(r) for name, r in results.items()}
    ours = ratios(rows)
    report = {
        "scenario": cfg.name,
        "solver": cfg.solver.name,
        "controllers": rows,
        "ratios": ours,
        "paper_case": paper_case(cfg),
        "paper": PAPER_RESULTS.get(paper_case(cfg)),
    }
    write_json(out_dir / "comparison.json", report)
    markdown = comparison_markdown(cfg, rows, ours)
    atomic_write(out_dir / "comparison.md", lambda tmp: tmp.write_text(markdown))
    return report
