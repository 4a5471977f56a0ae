"""The figures' drawing shortcuts keep what a figure shows: the PNG writer, the decimated series,
the tight layout's shorter measuring, and the processes of ``uuv run`` sharing the figures."""

from __future__ import annotations

import os
from concurrent.futures.process import BrokenProcessPool
from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.layout_engine import TightLayoutEngine
from PIL import Image

from app.config.loader import load_config
from app.report import figures
from app.report.render import FigurePool
from app.simulate import simulate


@pytest.fixture(scope="module")
def result():
    return simulate(load_config("case2", {"duration": 3.0}))


def test_png_holds_the_pixels_and_the_resolution(tmp_path):
    rgb = np.random.default_rng(0).integers(0, 256, size=(37, 53, 3), dtype=np.uint8)
    path = tmp_path / "f.png"
    figures.write_png(path, rgb, figures.DPI)
    with Image.open(path) as png:
        assert png.mode == "RGB"
        assert np.array_equal(np.asarray(png), rgb)
        assert png.info["dpi"] == pytest.approx((figures.DPI, figures.DPI), abs=0.01)


def test_a_decimated_series_keeps_every_extreme():
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 52.0, 5200)
    y = np.sin(t) + 0.01 * rng.standard_normal(t.size)
    y[1234] = 40.0  # a one-sample spike
    y[3000:3400:2] += 5.0  # chattering
    td, yd = figures.envelope(t, y)
    assert yd.size <= y.size // 2
    assert np.all(np.diff(td) > 0), "in time order, no sample twice"
    assert 40.0 in yd
    per_run = -(-t.size // figures.SERIES_BINS)
    for start in range(0, t.size, per_run):
        run = slice(start, start + per_run)
        inside = (td >= t[run][0]) & (td <= t[run][-1])
        assert yd[inside].max() == y[run].max() and yd[inside].min() == y[run].min()
    assert (td[0], td[-1]) == (t[0], t[-1])


def test_series_too_short_or_with_a_gap_are_drawn_whole():
    t = np.arange(1000.0)
    assert figures.envelope(t, np.cos(t))[1].size == 1000, "under three samples a bin"
    gap = np.cos(np.arange(5000.0))
    gap[10] = np.nan
    assert figures.envelope(np.arange(5000.0), gap)[1] is gap


def test_what_the_layout_leaves_out_moves_no_margin(result):
    for name, make in figures.FIGURES.items():
        laid_out = []
        for everything in (True, False):
            fig = make(result)
            fig.set_dpi(figures.DPI)
            for ax in fig.axes:
                legend = ax.get_legend()
                if legend is not None:
                    legend.set_in_layout(everything)
                if everything:
                    for part in (ax.xaxis, ax.yaxis, *ax.spines.values()):
                        part.set_in_layout(True)
            TightLayoutEngine().execute(fig)
            p = fig.subplotpars
            laid_out.append((p.left, p.right, p.top, p.bottom, p.wspace, p.hspace))
            plt.close(fig)
        assert laid_out[0] == pytest.approx(laid_out[1], abs=1e-9), name


def test_every_title_fits_its_figure(result, tmp_path, monkeypatch):
    """A long title on a one-column figure wraps instead of running off both edges (the longest
    preset name)."""
    result = replace(result, config=replace(result.config, name="case2-large-disturbance"))
    drawn = []
    monkeypatch.setattr(figures.plt, "close", drawn.append)  # keep each figure after it is saved
    for name, make in figures.FIGURES.items():
        figures.save_figure(make(result), tmp_path / f"{name}.png")
        fig = drawn[-1]
        renderer = fig.canvas.get_renderer()
        width = fig.bbox.width
        titles = [fig._suptitle] if fig._suptitle is not None else []
        titles += [ax.title for ax in fig.axes if ax.get_title()]
        for title in titles:
            box = title.get_window_extent(renderer)
            assert box.x0 >= 0 and box.x1 <= width, (
                f"{name}: {title.get_text()!r} spans {box.x0:.0f}..{box.x1:.0f} of {width:.0f}"
            )
        plt.close(fig)


def test_the_processes_render_each_figure_once(result, tmp_path, monkeypatch):
    def broken(_):
        raise RuntimeError("cannot draw")

    monkeypatch.setitem(figures.FIGURES, "weights", broken)
    with FigurePool(2) as pool:
        (rendered,) = pool.submit(result, tmp_path)
        written = rendered.result(timeout=120)
    assert sorted(p.name for p in written) == sorted(f"{n}.png" for n in figures.FIGURES if n != "weights")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in written)


def test_a_process_that_dies_is_an_error_not_a_wait(result, tmp_path, monkeypatch):
    monkeypatch.setitem(figures.FIGURES, "weights", lambda _: os._exit(3))
    with FigurePool(2) as pool:
        (rendered,) = pool.submit(result, tmp_path)
        with pytest.raises((ChildProcessError, BrokenProcessPool)):
            rendered.result(timeout=120)
