"""The scene's live charts: a solver that counts no iterations (daqp) still shows its cost, as
solve time per step on an axis that single spikes do not stretch; the iterations chart shows when
there are counts to draw."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from app.scene.charts import SOLVE_TITLE, LiveCharts, solve_range, solve_title
from tests.scene.fakes import Gui


def frame(t: float, solve_ms: float, iterations: float | None = None) -> Any:
    return {
        "t": t,
        "eta": [0.0] * 6,
        "error": 0.5,
        "w_H": 1.0,
        "phase": 0,
        "iterations": {"H": iterations, "S": iterations},
        "solve_ms": {"H": solve_ms, "S": solve_ms / 2},
    }


def test_under_daqp_the_solve_time_is_drawn_and_the_empty_iterations_chart_hidden():
    gui = Gui()
    charts = LiveCharts(gui)
    for k in range(200):
        charts.push(frame(k * 0.01, 0.1 + 0.001 * (k % 7)))
    charts.draw()
    t, hmpc, smpc, _ = charts.solve.data
    assert np.all(np.isfinite(hmpc)) and np.all(np.isfinite(smpc)) and len(t) == 200
    assert charts.solve.visible and not charts.iterations.visible, "no counts: no empty iterations chart"
    assert charts.solve.title == SOLVE_TITLE
    charts.push(frame(2.0, 0.1, iterations=7.0))
    charts.draw()
    assert charts.iterations.visible, "counts (ipopt): the iterations chart too"


def test_a_single_spike_does_not_stretch_the_solve_time_axis_and_is_named():
    solve = np.column_stack([np.full(1000, 0.1), np.full(1000, 0.05)])
    solve[500, 0] = 60.0  # one 60 ms solve among 0.1 ms ones
    top, largest = solve_range(solve)
    assert 0.1 <= top <= 0.2, f"the axis ends at {top} ms: the typical 0.1 ms solves fill it"
    assert largest == 60.0 and "60 ms" in solve_title(top, largest)
    gui = Gui()
    charts = LiveCharts(gui)
    for k, ms in enumerate(solve[:, 0]):
        charts.push(frame(k * 0.01, float(ms)))
    charts.draw()
    assert charts.solve.scales["y"]["range"] == (0.0, top)
    assert np.nanmax(charts.solve.data[1]) <= top, "the spike is drawn at the top of the axis"
    assert "spikes to 60 ms" in charts.solve.title


def test_without_spikes_the_axis_ends_at_the_largest_solve():
    solve = np.column_stack([np.linspace(0.1, 0.3, 100), np.full(100, math.nan)])
    top, largest = solve_range(solve)
    assert math.isclose(largest, 0.3) and largest <= top <= 0.31, (top, largest)
    assert solve_title(top, largest) == SOLVE_TITLE
