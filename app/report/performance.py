"""docs/performance.md from one ``uuv bench`` run: the machine it ran on, then every figure of that run
as tables, so that each ratio compares figures measured minutes apart on the same machine."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.3g}" if abs(value) < 1e3 else f"{value:.0f}"
    return str(value)


def _table(header: list[str], rows: list[list[Any]]) -> list[str]:
    return [
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *("| " + " | ".join(_fmt(cell) for cell in row) + " |" for row in rows),
        "",
    ]


def _solves(steps: Mapping[str, Any]) -> list[str]:
    rows = [
        [solver, *(f"{_fmt(p['median_us'])} / {_fmt(p['p99_us'])}" for p in (by["hmpc"], by["smpc"]))]
        + [_fmt(by["hmpc"]["mean_iterations"]), _fmt(by["smpc"]["mean_iterations"])]
        for solver, by in steps.items()
    ]
    return [
        "## One solve of each PMPC sub-problem (case2 states)",
        "",
        *_table(
            ["solver", "HMPC median / p99 (us)", "SMPC median / p99 (us)", "HMPC iterations", "SMPC iterations"], rows
        ),
    ]


def _controllers(steps: Mapping[str, Any]) -> list[str]:
    rows = [
        [name, v["status"], v["us_per_step"], v["mean_iterations"]] for name, v in steps.items() if isinstance(v, dict)
    ]
    ratios = [f"- {name}: {_fmt(v)}" for name, v in steps.items() if not isinstance(v, dict)]
    return [
        "## Every controller per step (case1)",
        "",
        *_table(["controller / solver", "status", "us per step", "mean iterations"], rows),
        *ratios,
        "",
    ]


def _runs(runs: Mapping[str, Any]) -> list[str]:
    rows = [
        [name, v["status"], v["steps"], v["wall_time_s"], v["real_time_factor"], v["build_time_s"], v["us_per_step"]]
        for name, v in runs.items()
        if isinstance(v, dict)
    ]
    notes = [f"- {name}: {_fmt(v)}" for name, v in runs.items() if not isinstance(v, dict)]
    header = ["run / solver", "status", "samples", "wall (s)", "real-time factor", "build (s)", "us per step"]
    return ["## Whole runs", "", *_table(header, rows), *notes, ""]


def _nested(title: str, data: Mapping[str, Any]) -> list[str]:
    """Any further section as a two-column table of its leaves by dotted name."""
    flat: dict[str, Any] = {}

    def walk(node: Any, path: str) -> None:
        if isinstance(node, Mapping):
            for key, value in node.items():
                walk(value, f"{path}.{key}" if path else str(key))
        elif isinstance(node, list):
            flat[path] = ", ".join(_fmt(v) for v in node)
        else:
            flat[path] = node

    walk(data, "")
    return [f"## {title}", "", *_table(["figure", "value"], [[k, v] for k, v in flat.items()])]


SECTIONS = {
    "workflow": "Workflow: the fast path, uuv run, the mpc baseline",
    "readings": "The two readings of the prediction",
}


def performance_page(figures: Mapping[str, Any], machine: Mapping[str, str], command: str) -> str:
    """The page: how it was made and on what, then each section of ``figures`` (``uuv bench``'s JSON)."""
    lines = [
        "# Performance",
        "",
        f"Every figure below comes from one run of `{command}`, written by it; run it again to refresh",
        "this page. Wall times swing from run to run on a shared machine: compare figures within this",
        "page, as ratios, not against another machine's.",
        "",
        *_table(["machine", ""], [[k, v] for k, v in machine.items()]),
    ]
    if "pmpc_step" in figures:
        lines += _solves(figures["pmpc_step"])
    if "per_step_speed_ratio" in figures:
        lines += _nested("ipopt over each QP solver, per solve (same states)", figures["per_step_speed_ratio"])
    if "controllers_case1" in figures:
        lines += _controllers(figures["controllers_case1"])
    if "runs" in figures:
        lines += _runs(figures["runs"])
    for key, title in SECTIONS.items():
        if key in figures:
            lines += _nested(title, figures[key])
    return "\n".join(lines).rstrip() + "\n"
