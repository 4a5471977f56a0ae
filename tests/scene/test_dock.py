"""The docking station holds the drawn vehicle: at the path's end and on the way in, no part of the
hull or fins touches the dock's rings or rails, and the whole vehicle stops between its rings."""

from __future__ import annotations

import numpy as np
import pytest

from app.config.presets import PRESETS
from app.scene.geometry import DOCK_THICKNESS, REMUS_LENGTH, Dock, euler_to_wxyz, tangent_attitude, torpedo
from app.scene.nodes import VEHICLE_SCALE, reference_path, station_dock, vehicle_radius
from tests.scene.test_geometry import quaternion_matrix

VERTICES = np.concatenate([v for v, _ in torpedo()]).astype(np.float64) * VEHICLE_SCALE  # body frame (V, 3)


def placed(position: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """The drawn vehicle's vertices in the world, centre at ``position``, nose along ``tangent``."""
    theta, psi = tangent_attitude(tangent)
    return position + VERTICES @ quaternion_matrix(euler_to_wxyz(0.0, theta, psi)).T


def ring_distance(points: np.ndarray, centre: np.ndarray, axis: np.ndarray, radius: float) -> np.ndarray:
    """Distance of each point (N, 3) from the centre circle of a ring."""
    d = points - centre
    h = d @ axis
    r = np.linalg.norm(d - h[:, None] * axis, axis=1)
    return np.hypot(h, r - radius)


def rail_distance(points: np.ndarray, dock: Dock) -> np.ndarray:
    """Distance of each point from the dock's rails (the cylinder the rails lie on, between the rings)."""
    d = points - dock.mouth
    h = d @ dock.axis
    r = np.linalg.norm(d - h[:, None] * dock.axis, axis=1)
    inside = (h >= 0) & (h <= np.linalg.norm(dock.back - dock.mouth))
    return np.where(inside, np.abs(r - dock.radius), np.inf)


def clearance(points: np.ndarray, dock: Dock) -> float:
    """The smallest gap (m) between the vehicle's vertices and any tube of the dock's cage."""
    gaps = [ring_distance(points, c, dock.axis, dock.radius) for c in (dock.mouth, dock.back)]
    return float(min(min(g.min() for g in gaps), rail_distance(points, dock).min()) - DOCK_THICKNESS)


@pytest.mark.parametrize("preset", sorted(name for name in PRESETS if name.startswith(("case1", "case2"))))
def test_the_vehicle_docks_inside_the_cage_without_touching_it(preset):
    reference = reference_path(PRESETS[preset])
    dock = station_dock(reference)
    end = placed(reference[-1], dock.axis)
    gap = clearance(end, dock)
    assert gap > 0.1, f"{preset}: the docked vehicle is {gap:.3f} m from the cage (must clear it by 0.1 m)"
    along = (end - dock.mouth) @ dock.axis
    length = np.linalg.norm(dock.back - dock.mouth)
    assert along.min() > 0 and along.max() < length, (
        f"{preset}: the docked vehicle spans {along.min():.2f}..{along.max():.2f} m along a {length:.2f} m dock"
    )
    gap, k = approach_clearance(reference, dock)
    assert gap > 0.0, f"{preset}: at sample {k} the vehicle on the path cuts the cage by {-gap:.3f} m"


def approach_clearance(reference: np.ndarray, dock: Dock) -> tuple[float, int]:
    """The smallest gap to the cage, and where, over the last samples whose drawn vehicle reaches
    the dock, the vehicle centred on the path with its nose along it."""
    tangents = np.gradient(reference, axis=0)
    worst = (np.inf, -1)
    for k in range(len(reference) - 1, 0, -5):
        if np.linalg.norm(reference[k] - dock.station) > VEHICLE_SCALE * REMUS_LENGTH + dock.radius:
            break
        if np.linalg.norm(tangents[k]) > 1e-9:
            worst = min(worst, (clearance(placed(reference[k], tangents[k]), dock), k))
    return worst


def test_the_fins_pass_the_rings_only_if_they_are_wide_enough():
    """A vehicle along the dock's axis clears its rings exactly when its widest radius (the fins) is
    inside their inner radius; the 0.45 m ring (0.06 m tube) drawn before was too narrow for them."""
    reference = reference_path(PRESETS["case2"])
    dock = station_dock(reference)
    assert vehicle_radius() < dock.radius - DOCK_THICKNESS - 0.15, (vehicle_radius(), dock.radius)
    assert vehicle_radius() > 0.45 - 0.06, "the old ring would have let the fins through"
