"""Name labels of a comparison's vehicles that never cover each other, from numpy only.

viser draws a label at a constant size on screen (12 px per em at ``font_screen_scale`` 1), so the
layout is done in pixels: each label sits up and to the right of its vehicle, and one that would
cover a label already placed moves up above it. Each pixel position is then put back into the
world in the plane of its vehicle facing the camera, where it projects to exactly that pixel; a
leader line joins the vehicle to its label."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.scene.camera import View

FONT_SCALE = 1.15  # viser's font_screen_scale for the vehicles' names
EM_PX = 12.0 * FONT_SCALE  # viser: a screen-sized label's em is 12 CSS px at font_screen_scale 1
CHAR_EM = 0.62  # a generous average width of a character of the system sans-serif (em)
HEIGHT_EM = 1.5  # a label's height with its background (em): the line and viser's padding
GAP_PX = 8.0  # between two labels
CLEAR_PX = 1e-6  # what a moved label keeps clear beyond the gap, against rounding (px)
LIFT_PX = (30.0, 56.0)  # where a label's lower left corner sits, right of and above its vehicle (px)


@dataclass(frozen=True)
class Box:
    """A label on screen: lower left corner ``x``, ``y`` (px, y down), ``w`` wide, ``h`` high."""

    x: float
    y: float
    w: float
    h: float

    def overlaps(self, other: Box, gap: float = 0.0) -> bool:
        return (
            self.x < other.x + other.w + gap
            and other.x < self.x + self.w + gap
            and self.y - self.h < other.y + gap
            and other.y - other.h < self.y + gap
        )


def label_size(text: str) -> tuple[float, float]:
    """The width and height (px) a label of ``text`` takes on screen, with its background."""
    return (len(text) * CHAR_EM + 0.5) * EM_PX, HEIGHT_EM * EM_PX


def layout(anchors: NDArray[np.float64], texts: list[str], fixed: Sequence[Box] = ()) -> list[Box]:
    """One box per label for vehicles at pixel ``anchors`` (N, 2): each at :data:`LIFT_PX` from its
    vehicle, moved up above any label placed before it that it would cover (the lowest first), and
    above the ``fixed`` labels (which do not move)."""
    placed: list[tuple[int, Box]] = [(-1, box) for box in fixed]
    for i in sorted(range(len(texts)), key=lambda i: -anchors[i][1]):
        w, h = label_size(texts[i])
        box = Box(anchors[i][0] + LIFT_PX[0], anchors[i][1] - LIFT_PX[1], w, h)
        while blocking := [b for _, b in placed if box.overlaps(b, GAP_PX)]:  # each move ends above a box
            # a hair more than the gap: the sum back in overlaps() must not round onto the edge, or
            # the same box would be found blocking again and again
            box = Box(box.x, min(b.y - b.h for b in blocking) - GAP_PX - CLEAR_PX, w, h)
        placed.append((i, box))
    return [box for i, box in sorted(placed, key=lambda item: item[0]) if i >= 0]


def label_positions(
    view: View,
    vehicles: NDArray[np.float64],
    texts: list[str],
    fixed: Sequence[tuple[NDArray[np.float64], str]] = (),
) -> NDArray[np.float64]:
    """World positions (N, 3) for the lower left corners of the labels of ``vehicles`` (N, 3) seen
    in ``view``: each in the plane of its vehicle facing the camera, at its box of :func:`layout`,
    clear of the ``fixed`` labels (lower left corner (3,) and text) in front of the camera."""
    pixels, depth = view.project(vehicles)
    obstacles = []
    for corner, text in fixed:
        (at,), (ahead,) = view.project(np.asarray(corner, dtype=np.float64))
        if ahead > 0:
            obstacles.append(Box(at[0], at[1], *label_size(text)))
    boxes = layout(pixels, texts, obstacles)
    _, right, up = view.axes()
    out = np.empty((len(boxes), 3))
    for i, box in enumerate(boxes):
        if depth[i] <= 0.0:  # behind the camera: not on screen, the label just above its vehicle
            out[i] = vehicles[i] + [0.0, 0.0, 1.0]
            continue
        scale = view.metres_per_px(float(depth[i]))
        out[i] = vehicles[i] + scale * ((box.x - pixels[i][0]) * right - (box.y - pixels[i][1]) * up)
    return out
