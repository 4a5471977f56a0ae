"""The paper's section 4 in one command: ``uuv reproduce --out DIR``.

Case 1 comparison (Figs. 4-9), Case 2 with its three phases (Figs. 10-18), the observer comparison
(Figs. 19-20), the doubled disturbance (Figs. 21-23) and, beyond the paper, the literal reading
against the LTV one (app.workflows.readings), written as ``report.md`` and ``report.html`` with every
figure and table.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import markdown

from app.config.loader import load_config
from app.report.figures import save_figure, shade_phases
from app.report.writer import atomic_write, write_run
from app.simulate import RunResult, simulate
from app.workflows.compare import comparison_markdown, fmt, run_comparison
from app.workflows.readings import readings_section

BASELINES = ("pmpc-fttsmc", "mpc-smc", "mpc")
EXPERIMENTS = ("case1 comparison", "case2", "observers", "large disturbance", "literal against LTV")  # in order
CASE2_FIGURES = ("path_3d", "errors", "tau", "attitude", "increments", "iterations", "weights", "disturbance")


def observer_figure(results: dict[str, RunResult], path: Path) -> None:
    """Estimation error per axis, finite-time against asymptotic (Fig. 20)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 2, figsize=(11, 7), sharex=True)
    first = next(iter(results.values())).log
    for i, ax in enumerate(axes.T.flat):
        shade_phases(ax, first.t[: first.n], first.phase[: first.n])
        for kind, r in results.items():
            log = r.log
            ax.plot(log.t[: log.n], log.tau_d_hat[: log.n, i] - log.tau_d[: log.n, i], lw=1, label=kind)
        ax.set_ylabel(f"{('surge', 'sway', 'heave', 'roll', 'pitch', 'yaw')[i]} error")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle("Disturbance estimation error tau_d_hat - tau_d: finite-time vs asymptotic RBF observer (Fig. 20)")
    save_figure(fig, path)


def _run_section(result: RunResult, out: Path, title: str, figures: tuple[str, ...]) -> list[str]:
    write_run(result, out)
    m = result.metrics
    rel = out.name
    lines = [
        f"## {title}",
        "",
        result.config.description,
        "",
        f"- status: {result.status} {result.reason}".rstrip(),
        (
            f"- settling time: {fmt(m['settling_time_s'])} s; RMS / max error after settling: "
            f"{fmt(m['rms_error_after_settling_m'])} / {fmt(m['max_error_after_settling_m'])} m"
        ),
        (
            f"- transition: prescribed {fmt(m['prescribed_transition_s'])} s, achieved {fmt(m['transition_duration_s'])} s; "
            f"HMPC infeasible samples (exact-penalty fallback): {m['infeasible_events']}"
        ),
        "",
        "| phase | max roll excess (rad) | max pitch excess (rad) | time in violation (s) |",
        "|---|---|---|---|",
    ]
    for phase, v in m["phases"].items():
        lines.append(
            f"| {phase} | {fmt(v['max_roll_excess_rad'])} | {fmt(v['max_pitch_excess_rad'])} | "
            f"{fmt(v['time_in_violation_s'])} |"
        )
    rms = m["observer_rms_error"]
    if rms:
        lines += [
            "",
            "Observer RMS error per axis after "
            f"{result.config.metrics.observer_after:g} s: " + ", ".join(fmt(v) for v in rms),
        ]
    lines.append("")
    lines += [f"![{name}]({rel}/figures/{name}.png)" for name in figures]
    return lines + [""]


def reproduce(
    out: Path,
    solver: str = "ipopt",
    workers: int = 2,
    overrides: Mapping[str, Any] | None = None,
    on_step: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run every experiment of the paper's section 4 into ``out`` and write the report.

    ``overrides`` (dotted keys) apply to every scenario, for instance a shorter ``duration``.
    """
    step = on_step or (lambda _name: None)
    common = {**(overrides or {}), "solver.name": solver}
    lines = [
        "# Reproduction of the paper's section 4",
        "",
        f"Solver for every MPC: `{solver}` (iteration counts compare with the paper's only with ipopt).",
        "The discussion of where we agree and where not is in `DISCUSSION.md` beside this report.",
        "",
    ]

    case1 = load_config("case1", common)
    comparison = run_comparison(case1, BASELINES, out / "case1", workers=workers)
    step(EXPERIMENTS[0])
    lines += [
        "## Case 1: spiral, three controllers (Figs. 4-9)",
        "",
        comparison_markdown(case1, comparison["controllers"], comparison["ratios"]).split("\n", 2)[2],
        "",
    ]
    lines += [f"![{name}](case1/{name}.png)" for name in ("paths_3d", "profiles", "iterations", "errors")] + [""]

    case2 = simulate(load_config("case2", common))
    step(EXPERIMENTS[1])
    lines += _run_section(case2, out / "case2", "Case 2: search and docking (Figs. 10-18)", CASE2_FIGURES)

    observers = {
        kind: simulate(replace(case2.config, observer=replace(case2.config.observer, kind=kind)))
        for kind in ("finite-time", "asymptotic")
    }
    step(EXPERIMENTS[2])
    observer_figure(observers, out / "observers" / "observer_errors.png")
    lines += [
        "## Observers: finite-time against asymptotic (Figs. 19-20)",
        "",
        "| observer | " + "surge | sway | heave | roll | pitch | yaw" + " |",
        "|---|" + "---|" * 6,
    ]
    for kind, r in observers.items():
        rms = r.metrics["observer_rms_error"] or [float("nan")] * 6
        lines.append(f"| {kind} | " + " | ".join(fmt(v) for v in rms) + " |")
    lines += [
        "",
        f"RMS estimation error after {case2.config.metrics.observer_after:g} s (N, N m).",
        "",
        "![observer errors](observers/observer_errors.png)",
        "![disturbance](case2/figures/disturbance.png)",
        "",
    ]

    large = simulate(load_config("case2-large-disturbance", common))
    step(EXPERIMENTS[3])
    lines += _run_section(
        large,
        out / "case2-large-disturbance",
        "Case 2 with the disturbance doubled (Figs. 21-23)",
        ("path_3d", "attitude", "disturbance"),
    )

    readings, reading_metrics = readings_section(out / "readings", common)
    step(EXPERIMENTS[4])
    lines += readings

    text = "\n".join(lines)
    atomic_write(out / "report.md", lambda tmp: tmp.write_text(text))
    html = markdown.markdown(text, extensions=["tables"])
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>Reproduction</title><style>"
        "body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}"
        "img{max-width:100%;border:1px solid #ddd;margin:.5em 0}table{border-collapse:collapse;margin:1em 0}"
        "td,th{border:1px solid #ccc;padding:.3em .6em;text-align:right}th{background:#f4f4f4}"
        f"</style></head><body>{html}</body></html>"
    )
    atomic_write(out / "report.html", lambda tmp: tmp.write_text(page))
    return {
        "comparison": comparison,
        "case2": case2.metrics,
        "large_disturbance": large.metrics,
        "readings": reading_metrics,
    }
