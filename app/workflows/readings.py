"""``uuv reproduce``'s section "the literal reading against the LTV reading" (SPEC section 3b).

Case 1 and Case 2 under the paper's frozen-J prediction and under the LTV one, side by side, with
the measures that show whether the vehicle moves like a vehicle; then the spiral at REMUS speed,
unlimited and with REMUS-100-class actuator limits (docs/actuators.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from app.config.loader import load_config
from app.config.presets import REMUS100_TAU_MAX
from app.report.writer import write_run
from app.simulate import RunResult, simulate
from app.workflows.compare import fmt

AXES = ("surge", "sway", "heave", "roll", "pitch", "yaw")
READINGS = {
    "case1, literal": "case1",
    "case1, LTV": "case1-ltv",
    "case2, literal": "case2",
    "case2, LTV": "case2-ltv",
}
# the spiral at REMUS speed: unlimited, with the limits, and with the limits from on the path at
# speed under a disturbance scaled to the vehicle (a tenth of Eq. 54's, a hundredth in roll)
REMUS_RUNS: dict[str, dict[str, Any]] = {
    "remus-spiral, unlimited": {},
    "REMUS-100 limits": {"vehicle.tau_max": REMUS100_TAU_MAX},
    "limits, on the path at speed, REMUS-scale disturbance": {
        "vehicle.tau_max": REMUS100_TAU_MAX,
        "initial.eta0": (0.0,) * 6,
        "initial.nu0": (2.5, 0.0, 0.0, 0.0, 0.0, -0.25),
        "disturbance.amplitude": (1.0, 1.0, 1.0, 0.1, 1.0, 1.0),
    },
}


def _rows(results: Mapping[str, RunResult]) -> list[str]:
    """One table: a column per run, a row per measure."""

    def row(label: str, values: list[Any]) -> str:
        return f"| {label} | " + " | ".join(fmt(v) for v in values) + " |"

    metrics = [r.metrics for r in results.values()]
    lines = ["| measure | " + " | ".join(results) + " |", "|---|" + "---|" * len(results)]
    lines.append(row("status", [r.status for r in results.values()]))
    for key, label in (
        ("settling_time_s", "settling time (s)"),
        ("rms_error_after_m", "RMS error after 2 s (m)"),
        ("final_error_m", "final error (m)"),
        ("max_sway_after_mps", "max abs(v) after 2 s (m/s)"),
        ("max_heave_after_mps", "max abs(w) after 2 s (m/s)"),
        ("median_surge_after_mps", "median surge after 2 s (m/s)"),
        ("yaw_travel_rad", "yaw travel (rad)"),
        ("infeasible_events", "HMPC infeasible samples"),
    ):
        lines.append(row(label, [m[key] for m in metrics]))
    lines.append(
        row("docking-phase bound violation (s)", [m["phases"]["docking"]["time_in_violation_s"] for m in metrics])
    )
    for i, axis in enumerate(AXES):
        lines.append(row(f"peak abs(tau) {axis} ({'N' if i < 3 else 'N m'})", [m["tau_peak"][i] for m in metrics]))
    if any(m["saturation_fraction"] for m in metrics):
        lines.append(
            row(
                "samples saturated, worst axis",
                [max(m["saturation_fraction"]) if m["saturation_fraction"] else None for m in metrics],
            )
        )
    lines.append(row("per-step cost (ms)", [1e3 * m["wall_time_s"] / m["samples"] for m in metrics]))
    return lines


def readings_section(out: Path, common: Mapping[str, Any]) -> tuple[list[str], dict[str, Any]]:
    """Run the readings and the REMUS spiral into ``out``; the report lines and the metrics."""
    readings = {label: simulate(load_config(preset, common)) for label, preset in READINGS.items()}
    remus = {label: simulate(load_config("remus-spiral", {**common, **o})) for label, o in REMUS_RUNS.items()}
    folders = {label: label.replace(", ", "-").replace(" ", "-") for label in (*readings, *remus)}
    for label, result in {**readings, **remus}.items():
        write_run(result, out / folders[label], figures=label in readings)
    figures = [
        f"![{name}, {label}]({out.name}/{folders[label]}/figures/{name}.png)"
        for name in ("heading", "velocities")
        for label in ("case1, literal", "case1, LTV")
    ]
    lines = [
        "## The literal reading against the LTV reading (beyond the paper, SPEC 3b)",
        "",
        (
            "The paper's kinematic MPC freezes J(eta) over the horizon (Eq. 21): the angular increments never "
            "move the predicted positions, so the MPC cannot turn the vehicle. The LTV reading rolls the poses out "
            "with J at each predicted pose and linearises them (pmpc.prediction = ltv), with sway and heave held "
            "below 0.5 and 1.2 m/s and roll weighted (presets case1-ltv, case2-ltv)."
        ),
        "",
        *_rows(readings),
        "",
        "Case 1 under each reading: the heading against the path tangent, and the body velocities.",
        "",
        *figures,
        "",
        "### The spiral at REMUS speed, with and without actuator limits",
        "",
        (
            f"remus-spiral: Eq. 55 at 2.5 m/s and 0.25 rad/s, LTV with heading_weight = 1. REMUS-100-class limits "
            f"vehicle.tau_max = {list(REMUS100_TAU_MAX)} N, N m (docs/actuators.md)."
        ),
        "",
        *_rows(remus),
        "",
    ]
    return lines, {label: r.metrics for label, r in {**readings, **remus}.items()}
