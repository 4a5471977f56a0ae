"""Where the scene's camera goes, from numpy only: the part of the path that matters now (the
vehicles and the reference just ahead of them), the whole path, and the pinhole view the browser
draws (to place a camera that frames a set of points, and to project points to pixels).

Metres, radians, pixels with y down; z is up. The panel floats over the right of the canvas, so a
framed point set is centred in the part of the canvas left of it."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FOV = math.radians(50.0)  # vertical field of view the scene sets (viser's default is 75 deg: a wide lens)
PANEL_PX = 400.0  # width of the panel over the right of the canvas (viser's "large" control width)
DEFAULT_SIZE = (1440, 900)  # image size (px) assumed until the browser reports its own
AHEAD_M = 8.0  # the path's current part: this far along the reference ahead of the vehicle...
BEHIND_M = 1.0  # ...and this far behind it
LEAST_RADIUS = 5.0  # m: a framed part is at least this wide around its centre (the drawn vehicle is 4.8 m)
SURFACE_CLEARANCE = 0.5  # m: the camera stays this far below the sea surface (z = 0)
DIRECTION = np.array([0.75, -0.6, 0.28])  # from what is framed towards the camera: the side and above


@dataclass(frozen=True)
class View:
    """A pinhole camera as the browser draws it: ``position`` and ``look_at`` (3,), world ``up`` (3,),
    vertical ``fov`` (rad), image ``width`` and ``height`` (px)."""

    position: NDArray[np.float64]
    look_at: NDArray[np.float64]
    up: NDArray[np.float64]
    fov: float
    width: float
    height: float

    def axes(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Unit forward, right and up vectors of the image (3,) each."""
        forward = self.look_at - self.position
        forward = forward / np.linalg.norm(forward)
        right = np.cross(forward, self.up)
        right = right / np.linalg.norm(right)
        return forward, right, np.cross(right, forward)

    @property
    def focal(self) -> float:
        """Pixels per unit of (lateral offset / depth)."""
        return self.height / 2 / math.tan(self.fov / 2)

    def project(self, points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Pixel coordinates (N, 2) (x right, y down) and depths (N,) (m, negative behind the camera)."""
        forward, right, up = self.axes()
        v = np.atleast_2d(points) - self.position
        depth = v @ forward
        safe = np.where(np.abs(depth) > 1e-9, depth, 1e-9)
        x = self.width / 2 + self.focal * (v @ right) / safe
        y = self.height / 2 - self.focal * (v @ up) / safe
        return np.column_stack([x, y]), depth

    def metres_per_px(self, depth: float) -> float:
        """The world length (m) that one pixel spans at ``depth`` (m), across the image plane."""
        return depth / self.focal


@dataclass(frozen=True)
class Framing:
    """A ball (``centre`` (3,), ``radius`` m) that holds what the camera must show."""

    centre: NDArray[np.float64]
    radius: float


def current_part(reference: NDArray[np.float64], k: int) -> NDArray[np.float64]:
    """The reference (M, 3) from :data:`BEHIND_M` behind sample ``k`` to :data:`AHEAD_M` ahead of it,
    measured along the path (so a fast path shows as much road as a slow one)."""
    n = len(reference)
    k = int(np.clip(k, 0, n - 1))
    along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(reference, axis=0), axis=1))])
    start = int(np.searchsorted(along, along[k] - BEHIND_M, side="left"))
    end = int(np.searchsorted(along, along[k] + AHEAD_M, side="right"))
    return reference[start : max(end, k + 1)]


def framing(points: NDArray[np.float64], margin: float, least: float = LEAST_RADIUS) -> Framing:
    """The ball around the box of ``points`` (N, 3), ``margin`` (m) wider than the farthest point
    (the drawn vehicle's reach, so a vehicle at the edge shows whole), at least ``least`` (m)."""
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    centre = (points.min(axis=0) + points.max(axis=0)) / 2
    radius = float(np.linalg.norm(points - centre, axis=1).max()) + margin
    return Framing(centre, max(radius, least))


def visible_width(width: float) -> float:
    """The canvas width (px) left of the panel (all of it on a canvas too narrow to share)."""
    return width - PANEL_PX if width > 2 * PANEL_PX else width


def distance_to_fit(radius: float, fov: float, width: float, height: float) -> float:
    """How far (m) a camera stands from a ball of ``radius`` (m) to have all of it in view, in the
    canvas left of the panel."""
    half_vertical = fov / 2
    half_horizontal = math.atan(math.tan(half_vertical) * visible_width(width) / height)
    return radius / math.sin(min(half_vertical, half_horizontal))


def panel_shift(
    view_right: NDArray[np.float64], depth: float, fov: float, width: float, height: float
) -> NDArray[np.float64]:
    """The offset (3,) of the look-at point from what is framed, so that it shows centred in the
    canvas left of the panel rather than under it."""
    px = (width - visible_width(width)) / 2
    return view_right * px * depth / (height / 2 / math.tan(fov / 2))


def aim(
    centre: NDArray[np.float64],
    direction: NDArray[np.float64],
    distance: float,
    fov: float,
    width: float,
    height: float,
) -> View:
    """A view of ``centre`` (3,) from ``distance`` (m) along ``direction`` (from ``centre`` towards
    the camera), from under the sea surface (lowered to it, as far away), with ``centre`` shown in
    the middle of the canvas left of the panel."""
    centre = np.asarray(centre, dtype=np.float64)
    direction = np.asarray(direction, dtype=np.float64)
    position = centre + distance * direction / np.linalg.norm(direction)
    if position[2] > -SURFACE_CLEARANCE:  # look at the dive from under the sea surface, as far away
        rise = -SURFACE_CLEARANCE - centre[2]  # the camera's height above the centre at the surface
        across = np.array([direction[0], direction[1], 0.0])
        across = across / np.linalg.norm(across) if np.linalg.norm(across) > 1e-9 else np.array([1.0, 0.0, 0.0])
        position = centre + across * math.sqrt(max(distance**2 - rise**2, 0.0)) + [0.0, 0.0, rise]
    up = np.array([0.0, 0.0, 1.0])
    _, right, _ = View(position, centre, up, fov, width, height).axes()
    shift = panel_shift(right, float(np.linalg.norm(centre - position)), fov, width, height)
    return View(position + shift, centre + shift, up, fov, width, height)


def place(frame: Framing, direction: NDArray[np.float64], fov: float, width: float, height: float) -> View:
    """A view from ``direction`` that holds all of ``frame`` in the canvas left of the panel."""
    return aim(frame.centre, direction, distance_to_fit(frame.radius, fov, width, height), fov, width, height)


def framed(view: View) -> tuple[NDArray[np.float64], float]:
    """The direction (3,) from what ``view`` frames towards the camera (unit), and the distance (m):
    :func:`aim` shifts the camera and its look-at point alike, so both are those of the look-at point."""
    offset = view.position - view.look_at
    distance = float(np.linalg.norm(offset))
    return offset / distance, distance


def slide(view: View, centre: NDArray[np.float64], direction: NDArray[np.float64]) -> View:
    """``view`` moved on to show ``centre`` (3,) from ``direction`` at the distance it has (the viewer's
    zoom): as the framed part moves on, the camera keeps the viewer's angle, which the sea surface
    had flattened near it."""
    return aim(centre, direction, framed(view)[1], view.fov, view.width, view.height)
