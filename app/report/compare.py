"""Side-by-side comparison of controllers on one scenario, beside the paper's numbers (Figs. 4-9)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from app.config.schema import RunConfig
from app.report.figures import save_figure, shade_phases
from app.report.paper import PAPER_CASE1, PROPOSED, mean_sample_iterations, reduction_pct
from app.report.writer import atomic_write, write_json, write_run
from app.sim.metrics import position_error
from app.simulate import RunResult, simulate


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
    lines += [
        "",
        "## Against the paper (Case 1)",
        "",
        "| baseline | paper: fewer iterations | ours | paper: faster settling | ours |",
        "|---|---|---|---|---|",
    ]
    for name, r in ours.items():
        lines.append(
            f"| {name} | {fmt(PAPER_CASE1['iteration_reduction_pct'].get(name), ' %')} | "
            f"{fmt(r['iteration_reduction_pct'], ' %')} | {fmt(PAPER_CASE1['settling_reduction_pct'].get(name), ' %')} | "
            f"{fmt(r['settling_reduction_pct'], ' %')} |"
        )
    lines += [
        "",
        "Paper settling times (Case 1): "
        + ", ".join(f"{k} {v} s" for k, v in PAPER_CASE1["settling_time_s"].items())
        + ".",
        "Iteration counts compare only within one solver; with `--solver ipopt` they compare with the paper's.",
    ]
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


def run_comparison(
    cfg: RunConfig,
    controllers: Sequence[str],
    out_dir: Path,
    workers: int = 2,
    on_done: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run ``controllers`` on ``cfg`` (same plant, start, disturbance and reference), in parallel
    processes, and write comparison.json, comparison.md, overlay figures and one run folder each."""
    configs = {name: replace(cfg, controller=name) for name in controllers}
    results: dict[str, RunResult] = {}
    with ProcessPoolExecutor(max_workers=max(1, min(workers, len(configs)))) as pool:
        futures = {name: pool.submit(simulate, c) for name, c in configs.items()}
        for name, future in futures.items():
            results[name] = future.result()
            if on_done:
                on_done(name)
    for name, r in results.items():
        write_run(r, out_dir / name)
    rows = {name: summary_row(r) for name, r in results.items()}
    ours = ratios(rows)
    report = {
        "scenario": cfg.name,
        "solver": cfg.solver.name,
        "controllers": rows,
        "ratios": ours,
        "paper_case1": PAPER_CASE1,
    }
    write_json(out_dir / "comparison.json", report)
    markdown = comparison_markdown(cfg, rows, ours)
    atomic_write(out_dir / "comparison.md", lambda tmp: tmp.write_text(markdown))
    overlay_figures(results, out_dir)
    return report
