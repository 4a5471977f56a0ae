"""The figures of a docking study (app.report.study): the error envelope over time and the
entry-plane crossings against the funnel."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from app.report.figures import plt, save_figure
from app.report.study import Envelope

DOCKED, MISSED = "#2e9d4a", "#d23c3c"  # green and red, as the dashboard draws them


def envelope_figure(band: Envelope, title: str, path: Path) -> None:
    """p5-p95 band and median of the position error over time (log scale: metres to millimetres)."""
    fig, ax = plt.subplots(figsize=(8, 4))
    positive = band.p5[np.isfinite(band.p5) & (band.p5 > 0)]
    floor = 0.3 * float(np.percentile(positive, 10)) if positive.size else 1e-6  # the bottom: a start at 0 is below
    ax.fill_between(
        band.t, np.maximum(band.p5, floor), np.maximum(band.p95, floor), color="#4a7fc1", alpha=0.25, label="p5 - p95"
    )
    ax.plot(band.t, np.maximum(band.p50, floor), color="#24508f", lw=1.6, label="median")
    ax.set_yscale("log")
    ax.set_ylim(bottom=floor)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("position error ||p - p_d|| (m)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title)
    save_figure(fig, path)


def crossings_figure(
    offsets: Sequence[tuple[float, float]], docked: Sequence[bool], funnel_radius: float | None, title: str, path: Path
) -> None:
    """Where each run crossed the entry plane (right, down of the station's axis), green if it
    docked, red if not, against the funnel's mouth; beside it the same zoomed to the crossings when
    they fill less than a fifth of the mouth."""
    points = np.array(offsets, dtype=float).reshape(-1, 2)
    ok = np.array(docked, dtype=bool)
    spread = float(np.abs(points).max()) if points.size else 0.0
    zoom = funnel_radius is not None and 0 < spread < funnel_radius / 5
    fig, axes = plt.subplots(1, 2 if zoom else 1, figsize=(10.5 if zoom else 5.5, 5.2), squeeze=False)
    reaches = [max(spread, funnel_radius or 0.0) * 1.15 or 1.0] + ([spread * 1.3] if zoom else [])
    for ax, reach in zip(axes[0], reaches):
        if funnel_radius is not None:
            ax.add_patch(plt.Circle((0.0, 0.0), funnel_radius, fill=False, color="0.3", ls="--", label="funnel mouth"))
        ax.scatter(points[ok, 0], points[ok, 1], s=18, color=DOCKED, label=f"docked ({ok.sum()})")
        ax.scatter(points[~ok, 0], points[~ok, 1], s=18, color=MISSED, marker="x", label=f"not docked ({(~ok).sum()})")
        ax.set_xlim(-reach, reach)
        ax.set_ylim(reach, -reach)  # down is down
        ax.set_aspect("equal")
        ax.locator_params(nbins=5)  # millimetre ticks of a zoom do not run into each other
        ax.axhline(0.0, color="0.8", lw=0.8)
        ax.axvline(0.0, color="0.8", lw=0.8)
        ax.set_xlabel("right of the station's axis (m)")
        ax.set_ylabel("down (m)")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8, loc="upper right")
    if zoom:
        axes[0][1].set_title("zoomed to the crossings", fontsize=9)
    fig.suptitle(title)
    save_figure(fig, path)
