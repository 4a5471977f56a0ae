"""Live charts in a session's panel (uPlot through viser): overall error, roll and pitch against
their bounds, w_H, solve time per step and, for a solver that counts them (ipopt; daqp and the
other QP solvers report none), solver iterations, fed frame by frame and redrawn a few times a
second; during a replay a vertical line marks the replay time. :class:`OverlayCharts` draws the error and
the attitude of several controllers of a comparison on one time base."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from viser import GuiApi, GuiUplotHandle, uplot

from app.messages import Frame
from app.scene.replay import Track, aligned, time_base

REDRAW_S = 0.25  # at most four redraws a second per chart
MOST_ROWS = 1000  # rows sent to a chart (a long run is thinned evenly)
# uPlot in viser 1.1.1 never draws a chart created with empty series, so an empty chart holds two
# points at t = 0, 1 (NaN values for every series but t).
PLACEHOLDER_T = np.array([0.0, 1.0])
# t in seconds, not UNIX timestamps; the cursor series lives on its own 0..1 scale (no axis)
SCALES: dict[str, uplot.Scale] = {"x": {"time": False, "auto": True}, "cursor": {"auto": False, "range": (0.0, 1.0)}}
CURSOR_SERIES: uplot.Series = {"label": "replay time", "stroke": "#30343c", "width": 1.5, "scale": "cursor"}
X_SERIES: uplot.Series = {"label": "t (s)"}
BOUND_COLOR = "#7a8294"

Columns = list[NDArray[np.float64]]
ROW = 13  # t, error, roll, pitch, 4 bounds, w_H, solve ms H and S, iterations H and S
COUNTS = 11  # where the iteration counts start in a row
SOLVE_TITLE = "Solve time per step (ms)"
ROBUST = 99.0  # the solve-time axis ends a little above this percentile: a single spike hides no typical solve


def _series(label: str, color: str, dash: bool = False) -> uplot.Series:
    series: uplot.Series = {"label": label, "stroke": color, "width": 1.5}
    if dash:
        series["dash"] = (6.0, 4.0)
    return series


def with_cursor(columns: Columns, at: float | None) -> tuple[NDArray[np.float64], ...]:
    """``columns`` (time first) and a cursor column; with a time ``at``, two rows at ``at`` are
    inserted (each series holding its last value there) whose cursor values 0 and 1 draw a
    vertical line across the chart. Without one, the cursor column is NaN (nothing drawn)."""
    t = columns[0]
    if at is None or not len(t):
        return (*columns, np.full(len(t), np.nan))
    k = int(np.searchsorted(t, at, side="right"))
    held = max(k - 1, 0)
    out = [np.concatenate([t[:k], [at, at], t[k:]])]
    out += [np.concatenate([c[:k], c[[held, held]], c[k:]]) for c in columns[1:]]
    cursor = np.full(len(t) + 2, np.nan)
    cursor[k : k + 2] = (0.0, 1.0)
    return (*out, cursor)


def _thin_rows(data: NDArray[np.float64], most: int = MOST_ROWS) -> NDArray[np.float64]:
    if len(data) <= most:
        return data
    return data[np.unique(np.linspace(0, len(data) - 1, most).round().astype(int))]


def _empty(series: int) -> tuple[NDArray[np.float64], ...]:
    return (PLACEHOLDER_T, *(np.full(2, np.nan),) * (series + 1))


def bounds_by_phase(search: dict[str, float], docking: dict[str, float]) -> dict[int, tuple[float, ...]]:
    """(roll_min, roll_max, pitch_min, pitch_max) in degrees for the search phase (0) and for the
    transition and docking phases (1, 2), from bounds in radians."""

    def four(b: dict[str, float]) -> tuple[float, ...]:
        return tuple(math.degrees(b[k]) for k in ("roll_min", "roll_max", "pitch_min", "pitch_max"))

    return {0: four(search), 1: four(docking), 2: four(docking)}


class LiveCharts:
    """The charts of one session, for the run it follows or replays."""

    def __init__(self, gui: GuiApi) -> None:
        self.gui = gui
        self.bounds: dict[int, tuple[float, ...]] = {}
        self.rows: list[tuple[float, ...]] = []
        self.cursor: float | None = None
        self.drawn_at = 0.0
        x = X_SERIES
        self.error = gui.add_uplot(
            _empty(1),
            (x, _series("‖p − p_d‖ (m)", "#1f5fbf"), CURSOR_SERIES),
            title="Overall error (m)",
            aspect=2.0,
            scales=SCALES,
        )
        self.attitude = gui.add_uplot(
            _empty(6),
            (
                x,
                _series("roll", "#1f5fbf"),
                _series("pitch", "#d1495b"),
                _series("roll min", "#1f5fbf", True),
                _series("roll max", "#1f5fbf", True),
                _series("pitch min", "#d1495b", True),
                _series("pitch max", "#d1495b", True),
                CURSOR_SERIES,
            ),
            title="Roll and pitch vs bounds (deg)",
            aspect=1.6,
            scales=SCALES,
        )
        self.weight = gui.add_uplot(
            _empty(1),
            (x, _series("w_H", "#e8a317"), CURSOR_SERIES),
            title="HMPC weight w_H",
            scales={**SCALES, "y": {"auto": False, "range": (-0.05, 1.05)}},
            aspect=2.4,
        )
        self.solve = gui.add_uplot(
            _empty(2),
            (x, _series("HMPC (with its fallbacks)", "#8d5ac9"), _series("SMPC", "#2e9e5b"), CURSOR_SERIES),
            title=SOLVE_TITLE,
            aspect=2.0,
            scales=SCALES,
        )
        self.iterations = gui.add_uplot(
            _empty(2),
            (x, _series("HMPC", "#8d5ac9"), _series("SMPC", "#2e9e5b"), CURSOR_SERIES),
            title="Solver iterations per step",
            aspect=2.0,
            scales=SCALES,
            visible=False,
        )
        self.handles: tuple[GuiUplotHandle, ...] = (self.error, self.attitude, self.weight, self.solve, self.iterations)
        self.shown = True

    def set_bounds(self, search: dict[str, float], docking: dict[str, float]) -> None:
        """Attitude bounds (rad) of the search phase and of the transition and docking phases."""
        self.bounds = bounds_by_phase(search, docking)

    def set_visible(self, on: bool) -> None:
        self.shown = on
        for handle in self.handles:
            handle.visible = on and (handle is not self.iterations or self.counted())

    def counted(self) -> bool:
        """Whether the run reported any iteration count (its solver counts them)."""
        return any(not math.isnan(row[COUNTS]) or not math.isnan(row[COUNTS + 1]) for row in self.rows)

    def clear(self) -> None:
        self.rows = []
        self.cursor = None
        self.draw()

    def push(self, frame: Frame) -> None:
        """Add one frame; redraw if the last redraw is old enough."""
        if self.rows and frame["t"] <= self.rows[-1][0]:
            return
        eta = frame["eta"]
        it, ms = frame["iterations"], frame.get("solve_ms") or {"H": None, "S": None}
        b = self.bounds.get(frame["phase"], (math.nan,) * 4)
        self.rows.append(
            (
                frame["t"],
                _f(frame["error"]),
                math.degrees(_f(eta[3])),
                math.degrees(_f(eta[4])),
                *b,
                _f(frame["w_H"]),
                _f(ms["H"]),
                _f(ms["S"]),
                _f(it["H"]),
                _f(it["S"]),
            )
        )
        if time.monotonic() - self.drawn_at >= REDRAW_S:
            self.draw()

    def move_cursor(self, t: float, force: bool = False) -> None:
        """Put the replay-time line at ``t`` (redrawn at most every REDRAW_S unless ``force``)."""
        self.cursor = t
        if force or time.monotonic() - self.drawn_at >= REDRAW_S:
            self.draw()

    def draw(self) -> None:
        self.drawn_at = time.monotonic()
        data = _thin_rows(np.asarray(self.rows, dtype=np.float64).reshape(-1, ROW))
        self.iterations.visible = self.shown and self.counted()
        if len(data) < 2:
            for handle, n in zip(self.handles, (1, 6, 1, 2, 2), strict=True):
                handle.data = _empty(n)
            self.solve.title = SOLVE_TITLE
            return
        c = [np.ascontiguousarray(data[:, i]) for i in range(ROW)]
        self.error.data = with_cursor([c[0], c[1]], self.cursor)
        self.attitude.data = with_cursor([c[0], c[2], c[3], c[4], c[5], c[6], c[7]], self.cursor)
        self.weight.data = with_cursor([c[0], c[8]], self.cursor)
        solve = np.asarray(self.rows, dtype=np.float64).reshape(-1, ROW)[:, 9:11]  # every sample: spikes too
        top, largest = solve_range(solve)
        scales: dict[str, uplot.Scale] = {**SCALES, "y": {"auto": False, "range": (0.0, top)}}
        title = solve_title(top, largest)
        if self.solve.title != title:
            self.solve.title = title
        if self.solve.scales != scales:
            self.solve.scales = scales
        self.solve.data = with_cursor([c[0], np.minimum(c[9], top), np.minimum(c[10], top)], self.cursor)
        self.iterations.data = with_cursor([c[0], c[11], c[12]], self.cursor)


class OverlayCharts:
    """Error, roll and pitch of every track of a comparison, one line per controller in its colour,
    the attitude bounds of the first track's phases, and the replay-time line."""

    def __init__(
        self, gui: GuiApi, tracks: Sequence[Track], colors: Sequence[str], bounds: dict[int, tuple[float, ...]]
    ) -> None:
        self.times = time_base(tracks, MOST_ROWS)
        self.cursor: float | None = None
        self.drawn_at = 0.0
        phase = aligned(tracks[0], self.times, tracks[0].phase)
        limits = np.array([bounds.get(int(p), (math.nan,) * 4) if np.isfinite(p) else (math.nan,) * 4 for p in phase])
        limits = limits.reshape(-1, 4)
        x = X_SERIES
        lines = [_series(track.label, color) for track, color in zip(tracks, colors, strict=True)]
        self.columns: dict[str, Columns] = {
            "error": [aligned(track, self.times, track.error) for track in tracks],
            "roll": [np.degrees(aligned(track, self.times, track.eta[:, 3])) for track in tracks]
            + [limits[:, 0], limits[:, 1]],
            "pitch": [np.degrees(aligned(track, self.times, track.eta[:, 4])) for track in tracks]
            + [limits[:, 2], limits[:, 3]],
        }
        bound_series = (_series("min (bound)", BOUND_COLOR, True), _series("max (bound)", BOUND_COLOR, True))
        charts = {
            "error": ("Overall error (m)", ()),
            "roll": ("Roll vs bounds (deg)", bound_series),
            "pitch": ("Pitch vs bounds (deg)", bound_series),
        }
        self.charts = {
            name: gui.add_uplot(
                self._data(name), (x, *lines, *bounds, CURSOR_SERIES), title=title, aspect=2.0, scales=SCALES
            )
            for name, (title, bounds) in charts.items()
        }

    def _data(self, name: str) -> tuple[NDArray[np.float64], ...]:
        return with_cursor([self.times, *self.columns[name]], self.cursor)

    def move_cursor(self, t: float, force: bool = False) -> None:
        self.cursor = t
        if force or time.monotonic() - self.drawn_at >= REDRAW_S:
            self.drawn_at = time.monotonic()
            for name, chart in self.charts.items():
                chart.data = self._data(name)

    def remove(self) -> None:
        for chart in self.charts.values():
            chart.remove()


def solve_range(solve_ms: NDArray[np.float64]) -> tuple[float, float]:
    """The top of the solve-time axis (ms) for the solve times (N, 2) of a run, and the largest one.

    The axis ends 1.5 times above the :data:`ROBUST` percentile (at the largest time if that is
    lower), rounded up to two significant digits, so the typical solves fill the chart; the few
    spikes above it are drawn at the top."""
    finite = solve_ms[np.isfinite(solve_ms)]
    if not len(finite):
        return 1.0, math.nan
    largest = float(finite.max())
    top = min(largest, 1.5 * float(np.percentile(finite, ROBUST)))
    if top <= 0:
        return 1.0, largest
    step = 10.0 ** (math.floor(math.log10(top)) - 1)  # up to two significant digits: the axis moves seldom
    return math.ceil(top / step - 1e-9) * step, largest


def solve_title(top: float, largest: float) -> str:
    """The solve-time chart's title; it names the largest solve when that is off the axis."""
    if math.isnan(largest) or largest <= top:
        return SOLVE_TITLE
    return f"{SOLVE_TITLE}: spikes to {largest:.3g} ms drawn at the top"


def _f(value: float | None) -> float:
    return math.nan if value is None else float(value)
