"""PNG figures of one run, mirroring the paper's Figs. 4-20."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.layout_engine import TightLayoutEngine
from numpy.typing import NDArray
from PIL import Image

from app.report.files import atomic_write
from app.sim.metrics import position_error
from app.sim.phases import Phase
from app.simulate import RunResult

PHASE_COLOURS = {Phase.SEARCH: "#2ca02c", Phase.TRANSITION: "#ff9f1c", Phase.DOCKING: "#1f77b4"}
# one phase palette with the dashboard (web/js/charts.js): shades are tints of PHASE_COLOURS
PHASE_SHADES = {Phase.SEARCH: "#e5f5e0", Phase.TRANSITION: "#fff1d6", Phase.DOCKING: "#deebf7"}
AXES = ("surge", "sway", "heave", "roll", "pitch", "yaw")
FORCE_UNITS = ("N", "N", "N", "N m", "N m", "N m")
DPI = 110


def shade_phases(ax: plt.Axes, t: NDArray[np.float64], phase: NDArray[np.int8]) -> None:
    """Background colour per mission phase, as in the paper's Figs. 11-18."""
    if t.size == 0:
        return
    edges = np.flatnonzero(np.diff(phase)) + 1
    starts, ends = np.r_[0, edges], np.r_[edges, t.size - 1]
    for s, e in zip(starts, ends):
        ax.axvspan(t[s], t[e], color=PHASE_SHADES[Phase(int(phase[s]))], zorder=0, lw=0)


SERIES_BINS = 600  # at least the pixel columns of any time axes here (at most about 510)


def envelope(t: NDArray[np.float64], y: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``t, y`` kept at both ends and at the least and the greatest sample of each run of
    ``ceil(len(y) / SERIES_BINS)`` samples, a run narrower than a pixel: drawn, the line reaches the
    same extremes, spikes and chattering included, through half the points or fewer once a run holds
    three samples or more. A series with a gap (NaN) is kept whole, gaps and all."""
    per_bin = -(-y.size // SERIES_BINS)
    if per_bin < 3 or not np.isfinite(y).all():
        return t, y
    whole = y.size - y.size % per_bin
    starts = np.arange(0, whole, per_bin)
    runs = y[:whole].reshape(-1, per_bin)
    keep = np.unique(
        np.concatenate([[0, y.size - 1], starts + runs.argmin(1), starts + runs.argmax(1), np.arange(whole, y.size)])
    )
    return t[keep], y[keep]


def _time_axes(nrows: int, ncols: int, result: RunResult, title: str, height: float = 2.0) -> tuple[Figure, np.ndarray]:
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.5 * ncols, height * nrows + 0.8), sharex=True, squeeze=False)
    log = result.log
    for ax in axes.flat:
        shade_phases(ax, log.t[: log.n], log.phase[: log.n])
        ax.grid(alpha=0.3)
        # out of the tight layout's measuring, which works out an axis's ticks anew for each part it
        # measures, what cannot move a margin: the ticks of the left spine lie within the tick
        # labels, the right and top spines have none, and the shared x axes above the bottom row
        # show no labels (the bottom spines stay: below an upper row, their ticks set the gap)
        for side in ("left", "right", "top"):
            ax.spines[side].set_in_layout(False)
    for ax in axes[:-1].flat:
        ax.xaxis.set_in_layout(False)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(f"{title} - {result.config.name}, {result.config.controller}", wrap=True)  # narrow figures: two lines
    return fig, axes


def fig_path_3d(result: RunResult) -> Figure:
    log = result.log
    n = log.n
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*log.p_d[:n].T, "k--", lw=1, label="desired")
    for ph, colour in PHASE_COLOURS.items():
        mask = log.phase[:n] == ph
        if mask.any():
            pts = np.where(mask[:, None], log.x[:n, :3], np.nan)
            ax.plot(*pts.T, color=colour, lw=2, label=f"actual, {ph.name.lower()}")
    ax.scatter(*log.x[0, :3], color="k", s=20, label="start")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"3D path - {result.config.name}, {result.config.controller}")
    return fig


def fig_profiles(result: RunResult) -> Figure:
    log = result.log
    n = log.n
    fig, (ax_xy, ax_xz) = plt.subplots(1, 2, figsize=(11, 4.8))
    for ax, (i, j), labels in ((ax_xy, (0, 1), ("x (m)", "y (m)")), (ax_xz, (0, 2), ("x (m)", "z (m)"))):
        ax.plot(log.p_d[:n, i], log.p_d[:n, j], "k--", lw=1, label="desired")
        ax.plot(log.x[:n, i], log.x[:n, j], color="#d62728", lw=1.5, label="actual")
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_aspect("equal", adjustable="datalim")
    ax_xy.set_title("XY profile")
    ax_xz.set_title("XZ profile")
    fig.suptitle(f"{result.config.name}, {result.config.controller}")
    return fig


def fig_errors(result: RunResult) -> Figure:
    log = result.log
    n, t = log.n, log.t[: log.n]
    fig, axes = _time_axes(2, 1, result, "Tracking error", height=2.6)
    err = log.x[:n, :3] - log.p_d[:n]
    for i, name in enumerate(("x", "y", "z")):
        axes[0, 0].plot(*envelope(t, err[:, i]), lw=1, label=f"{name} - {name}_d")
    axes[0, 0].set_ylabel("error (m)")
    axes[0, 0].legend(fontsize=8, ncol=3)
    axes[1, 0].semilogy(*envelope(t, np.maximum(position_error(log), 1e-6)), color="k", lw=1.2, label="||p - p_d||")
    settle = result.metrics.get("settling_time_s")
    band = result.metrics.get("settling_band_m")
    if band:
        axes[1, 0].axhline(band, color="#d62728", ls=":", lw=1, label=f"settling band {band:.3g} m")
    if settle is not None:
        axes[1, 0].axvline(settle, color="#d62728", ls="--", lw=1, label=f"settled at {settle:.2f} s")
    axes[1, 0].set_ylabel("overall error (m)")
    axes[1, 0].legend(fontsize=8)
    return fig


def fig_attitude(result: RunResult) -> Figure:
    log, cfg = result.log, result.in_force
    n, t = log.n, log.t[: log.n]
    fig, axes = _time_axes(2, 1, result, "Attitude against its bounds", height=2.6)
    docking = log.phase[:n] != Phase.SEARCH
    for ax, idx, name, lo, hi in (
        (axes[0, 0], 3, "roll", "roll_min", "roll_max"),
        (axes[1, 0], 4, "pitch", "pitch_min", "pitch_max"),
    ):
        ax.plot(*envelope(t, np.degrees(log.x[:n, idx])), color="k", lw=1.2, label=name)
        for bound in (lo, hi):
            line = np.where(docking, getattr(cfg.constraints.docking, bound), getattr(cfg.constraints.search, bound))
            ax.plot(
                *envelope(t, np.degrees(line)), color="#d62728", ls="--", lw=1, label="bound" if bound == lo else None
            )
        ax.set_ylabel(f"{name} (deg)")
        ax.legend(fontsize=8)
    return fig


def fig_increments(result: RunResult) -> Figure:
    """Velocity increments ``O_p(k) = nu_cmd(k) - nu(k-1)`` against ``u_min``/``u_max`` (Figs. 15-16)."""
    log, cfg = result.log, result.in_force
    n, t = log.n, log.t[: log.n]
    nu = log.x[:n, 6:]
    nu_prev = np.vstack([np.asarray(cfg.initial.nu0)[None, :], nu[:-1]])
    increments = log.nu_cmd[:n] - nu_prev
    fig, axes = _time_axes(3, 2, result, "Velocity increments against their bounds")
    units = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
    for i in range(6):
        ax = axes[i % 3, i // 3]
        ax.plot(*envelope(t, increments[:, i]), lw=1, color="k")
        ax.axhline(cfg.pmpc.u_max[i], color="#d62728", ls="--", lw=1)
        ax.axhline(cfg.pmpc.u_min[i], color="#d62728", ls="--", lw=1)
        ax.set_ylabel(f"d{('u', 'v', 'w', 'p', 'q', 'r')[i]} ({units[i]})")
    return fig


def fig_weights(result: RunResult) -> Figure:
    log = result.log
    fig, axes = _time_axes(1, 1, result, "HMPC weight w_H (Fig. 18)", height=2.8)
    axes[0, 0].plot(*envelope(log.t[: log.n], log.scalars["w_H"][: log.n]), color="k", lw=1.5)
    axes[0, 0].set_ylabel("w_H")
    axes[0, 0].set_ylim(-0.05, 1.05)
    return fig


def fig_iterations(result: RunResult) -> Figure:
    log = result.log
    n, t = log.n, log.t[: log.n]
    fig, axes = _time_axes(2, 1, result, f"Solver iterations and solve time ({result.config.solver.name})")
    for key, label, colour in (("H", "HMPC", "#1f77b4"), ("S", "SMPC", "#2ca02c")):
        iters, ms = log.scalars[f"iter_{key}"][:n], log.scalars[f"solve_ms_{key}"][:n]
        if np.isfinite(iters).any():
            axes[0, 0].plot(*envelope(t, iters), lw=1, color=colour, label=label)
        if np.isfinite(ms).any():
            axes[1, 0].plot(*envelope(t, ms), lw=0.8, color=colour, label=label)
    if not np.isfinite(np.r_[log.scalars["iter_H"][:n], log.scalars["iter_S"][:n]]).any():
        axes[0, 0].text(
            0.5,
            0.5,
            f"{result.config.solver.name} reports no iteration count",
            ha="center",
            va="center",
            transform=axes[0, 0].transAxes,
        )
    axes[0, 0].set_ylabel("iterations")
    axes[1, 0].set_ylabel("solve time (ms)")
    for ax in axes[:, 0]:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    return fig


def _six_axes(result: RunResult, title: str, series: list[tuple[NDArray[np.float64], str, dict]]) -> Figure:
    n, t = result.log.n, result.log.t[: result.log.n]
    fig, axes = _time_axes(3, 2, result, title)
    for i in range(6):
        ax = axes[i % 3, i // 3]
        for values, label, style in series:
            ax.plot(*envelope(t, values[:n, i]), label=label, **style)
        ax.set_ylabel(f"{AXES[i]} ({FORCE_UNITS[i]})")
    axes[0, 0].legend(fontsize=8)
    return fig


def fig_tau(result: RunResult) -> Figure:
    """Fig. 12; with ``vehicle.tau_max``, the commanded force beside the applied one and the limits."""
    log, tau_max = result.log, result.config.vehicle.tau_max
    if tau_max is None:
        return _six_axes(
            result, "Control forces and moments tau (Fig. 12)", [(log.tau, "tau", {"lw": 0.8, "color": "k"})]
        )
    fig = _six_axes(
        result,
        "Control forces and moments against the actuator limits",
        [
            (log.tau_cmd, "commanded", {"lw": 0.8, "color": "#999999"}),
            (log.tau, "applied", {"lw": 0.8, "color": "k"}),
        ],
    )
    for i, ax in enumerate(fig.axes):
        for sign in (-1, 1):
            ax.axhline(sign * tau_max[i], color="#d62728", ls="--", lw=1, label="tau_max" if sign > 0 else None)
    fig.axes[0].legend(fontsize=8)
    return fig


def fig_velocities(result: RunResult) -> Figure:
    """Body velocities surge, sway, heave: a torpedo runs forward with little sway and heave; the
    frozen-J reading crabs (SPEC 3b). The LTV soft bounds ``pmpc.sway_max``/``heave_max`` where set."""
    log, p = result.log, result.in_force.pmpc
    n, t = log.n, log.t[: log.n]
    fig, axes = _time_axes(3, 1, result, "Body velocities", height=1.9)
    for ax, idx, name, bound in (
        (axes[0, 0], 6, "surge u", None),
        (axes[1, 0], 7, "sway v", p.sway_max),
        (axes[2, 0], 8, "heave w", p.heave_max),
    ):
        ax.plot(*envelope(t, log.x[:n, idx]), color="k", lw=1, label=name)
        if bound is not None:
            for sign in (-1, 1):
                ax.axhline(sign * bound, color="#d62728", ls="--", lw=1, label="soft bound" if sign > 0 else None)
        ax.set_ylabel(f"{name} (m/s)")
        ax.legend(fontsize=8, loc="upper right")
    return fig


def fig_heading(result: RunResult) -> Figure:
    """Heading and pitch against the path tangent's: whether the nose follows the path."""
    log = result.log
    n, t = log.n, log.t[: log.n]
    fig, axes = _time_axes(3, 1, result, "Heading and pitch against the path tangent", height=2.0)
    for ax, state, column, name in ((axes[0, 0], 5, 1, "heading psi"), (axes[2, 0], 4, 0, "pitch theta")):
        ax.plot(*envelope(t, np.degrees(log.path_attitude[:n, column])), color="#999999", lw=2, label="path tangent")
        ax.plot(*envelope(t, np.degrees(log.x[:n, state])), color="k", lw=1, label=name)
        ax.set_ylabel(f"{name.split()[0]} (deg)")
        ax.legend(fontsize=8, loc="upper right")
    off = np.degrees(np.angle(np.exp(1j * (log.x[:n, 5] - log.path_attitude[:n, 1]))))
    axes[1, 0].plot(*envelope(t, off), color="k", lw=1)
    axes[1, 0].set_ylabel("heading off\ntangent (deg)")
    axes[1, 0].set_ylim(-185, 185)
    return fig


def fig_disturbance(result: RunResult) -> Figure:
    log = result.log
    return _six_axes(
        result,
        f"Disturbance estimate ({result.config.observer.kind} observer) against the truth (Figs. 19-20)",
        [
            (log.tau_d, "tau_d (truth)", {"lw": 1.5, "color": "#999999"}),
            (log.tau_d_hat, "tau_d_hat", {"lw": 1, "color": "#d62728", "ls": "--"}),
        ],
    )


FIGURES: dict[str, Callable[[RunResult], Figure]] = {
    "path_3d": fig_path_3d,
    "profiles": fig_profiles,
    "errors": fig_errors,
    "iterations": fig_iterations,
    "attitude": fig_attitude,
    "increments": fig_increments,
    "weights": fig_weights,
    "velocities": fig_velocities,
    "heading": fig_heading,
    "tau": fig_tau,
    "disturbance": fig_disturbance,
}


def write_png(path: Path, rgb: NDArray[np.uint8], dpi: float) -> None:
    """``rgb`` (height, width, 3) as an 8-bit RGB PNG by Pillow at zlib's fastest level (the
    figures are flat colours: the file is barely larger, and written several times sooner)."""
    Image.fromarray(rgb, "RGB").save(path, format="PNG", compress_level=1, dpi=(dpi, dpi))


def save_figure(fig: Figure, path: Path) -> None:
    """Lay ``fig`` out, draw it once at :data:`DPI` and write it to ``path`` as PNG atomically; close it.

    The layout is matplotlib's tight layout, executed once rather than set on the figure (savefig
    would then lay it out again in a draw of its own), at the resolution drawn, so that the draw
    finds the text it measured in its renderer's cache. The alpha channel is dropped: figures have
    an opaque white face."""
    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    fig.set_dpi(DPI)
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is not None and legend.get_bbox_to_anchor() is ax.bbox:  # within its axes: no margin to make
            legend.set_in_layout(False)  # nor its best place to find twice
    TightLayoutEngine().execute(fig)
    canvas.draw()
    rgb = np.asarray(canvas.buffer_rgba())[..., :3]
    atomic_write(path, lambda tmp: write_png(tmp, rgb, DPI))
    plt.close(fig)


def write_figures(result: RunResult, out_dir: Path) -> list[Path]:
    """Every figure of :data:`FIGURES` as ``out_dir/<name>.png``."""
    paths = []
    for name, make in FIGURES.items():
        path = out_dir / f"{name}.png"
        save_figure(make(result), path)
        paths.append(path)
    return paths
