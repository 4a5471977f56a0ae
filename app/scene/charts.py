"""Live charts in a session's panel (uPlot through viser): overall error, roll and pitch against
their bounds, w_H, and solver iterations, fed frame by frame and redrawn a few times a second."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from viser import GuiApi

REDRAW_S = 0.25  # at most four redraws a second per chart
# uPlot in viser 1.1.1 never draws a chart created with empty series, so an empty chart holds two
# points at t = 0, 1 (NaN values for every series but t).
PLACEHOLDER_T = np.array([0.0, 1.0])
X_SECONDS = {"x": {"time": False, "auto": True}}  # t in seconds, not UNIX timestamps

Frame = dict[str, Any]


def _series(label: str, color: str, dash: bool = False) -> dict[str, Any]:
    series: dict[str, Any] = {"label": label, "stroke": color, "width": 1.5}
    if dash:
        series["dash"] = [6, 4]
    return series


class LiveCharts:
    """The charts of one session; ``bounds`` gives (roll_min, roll_max, pitch_min, pitch_max) for a phase."""

    def __init__(self, gui: GuiApi) -> None:
        self.gui = gui
        self.bounds: dict[int, tuple[float, float, float, float]] = {}
        self.rows: list[tuple[float, ...]] = []
        self.drawn_at = 0.0
        empty = PLACEHOLDER_T
        x = {"label": "t (s)"}
        self.error = gui.add_uplot(
            (empty, np.full(2, np.nan)),
            (x, _series("‖p − p_d‖ (m)", "#1f5fbf")),
            title="Overall error (m)",
            aspect=2.0,
            scales=X_SECONDS,
        )
        self.attitude = gui.add_uplot(
            (empty, *(np.full(2, np.nan),) * 6),
            (
                x,
                _series("roll", "#1f5fbf"),
                _series("pitch", "#d1495b"),
                _series("roll min", "#1f5fbf", True),
                _series("roll max", "#1f5fbf", True),
                _series("pitch min", "#d1495b", True),
                _series("pitch max", "#d1495b", True),
            ),
            title="Roll and pitch vs bounds (deg)",
            aspect=1.6,
            scales=X_SECONDS,
        )
        self.weight = gui.add_uplot(
            (empty, np.full(2, np.nan)),
            (x, _series("w_H", "#e8a317")),
            title="HMPC weight w_H",
            scales={**X_SECONDS, "y": {"auto": False, "range": (-0.05, 1.05)}},
            aspect=2.4,
        )
        self.iterations = gui.add_uplot(
            (empty, *(np.full(2, np.nan),) * 2),
            (x, _series("HMPC", "#8d5ac9"), _series("SMPC", "#2e9e5b")),
            title="Solver iterations",
            aspect=2.0,
            scales=X_SECONDS,
        )

    def set_bounds(self, search: dict[str, float], docking: dict[str, float]) -> None:
        """Attitude bounds (rad) of the search phase (0) and of the transition and docking (1, 2)."""

        def four(b: dict[str, float]) -> tuple[float, float, float, float]:
            return tuple(math.degrees(b[k]) for k in ("roll_min", "roll_max", "pitch_min", "pitch_max"))  # type: ignore[return-value]

        self.bounds = {0: four(search), 1: four(docking), 2: four(docking)}

    def clear(self) -> None:
        self.rows = []
        self.draw()

    def push(self, frame: Frame) -> None:
        """Add one frame; redraw if the last redraw is old enough."""
        if self.rows and frame["t"] <= self.rows[-1][0]:
            return
        eta = frame["eta"]
        it = frame["iterations"]
        b = self.bounds.get(frame["phase"], (math.nan,) * 4)
        self.rows.append(
            (
                frame["t"],
                _f(frame["error"]),
                math.degrees(_f(eta[3])),
                math.degrees(_f(eta[4])),
                *b,
                _f(frame["w_H"]),
                _f(it["H"]),
                _f(it["S"]),
            )
        )
        if time.monotonic() - self.drawn_at >= REDRAW_S:
            self.draw()

    def draw(self) -> None:
        self.drawn_at = time.monotonic()
        data = np.asarray(self.rows, dtype=np.float64).reshape(-1, 11)
        if len(data) < 2:
            data = np.full((2, 11), np.nan)
            data[:, 0] = PLACEHOLDER_T
        c = [np.ascontiguousarray(data[:, i]) for i in range(11)]
        self.error.data = (c[0], c[1])
        self.attitude.data = (c[0], c[2], c[3], c[4], c[5], c[6], c[7])
        self.weight.data = (c[0], c[8])
        self.iterations.data = (c[0], c[9], c[10])


def _f(value: float | None) -> float:
    return math.nan if value is None else float(value)
