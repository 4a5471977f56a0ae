"""The docking station and the drawn vehicle: where the path ends the vehicle stops just in front of
the dock's mouth, touching neither its rings nor its rails in any attitude (a frozen-J vehicle ends
crabbing), and on its way in along the path it never reaches them; the rings take its fins."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.config.presets import PRESETS
from app.scene.geometry import DOCK_CLEARANCE, DOCK_THICKNESS, Dock, euler_to_wxyz, torpedo
from app.scene.nodes import VEHICLE_SCALE, reference_path, station_dock, vehicle_radius, vehicle_reach
from tests.scene.test_geometry import quaternion_matrix, tangent_attitude

VERTICES = np.concatenate([v for v, _ in torpedo()]).astype(np.float64) * VEHICLE_SCALE  # body frame (V, 3)
CASE2_DOCK = station_dock(reference_path(PRESETS["case2"]))
angles = st.floats(-math.pi, math.pi, allow_nan=False)


def placed(position: np.ndarray, phi: float, theta: float, psi: float) -> np.ndarray:
    """The drawn vehicle's vertices in the world at the pose (position, phi, theta, psi)."""
    return position + VERTICES @ quaternion_matrix(euler_to_wxyz(phi, theta, psi)).T


def along(position: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    return placed(position, 0.0, *tangent_attitude(tangent))


def ring_distance(points: np.ndarray, centre: np.ndarray, axis: np.ndarray, radius: float) -> np.ndarray:
    """Distance of each point (N, 3) from the centre circle of a ring."""
    d = points - centre
    h = d @ axis
    r = np.linalg.norm(d - h[:, None] * axis, axis=1)
    return np.hypot(h, r - radius)


def rail_distance(points: np.ndarray, dock: Dock) -> np.ndarray:
    """Distance of each point from the cylinder the rails lie on, between the rings (inf elsewhere)."""
    d = points - dock.mouth
    h = d @ dock.axis
    r = np.linalg.norm(d - h[:, None] * dock.axis, axis=1)
    inside = (h >= 0) & (h <= np.linalg.norm(dock.back - dock.mouth))
    return np.where(inside, np.abs(r - dock.radius), np.inf)


def clearance(points: np.ndarray, dock: Dock) -> float:
    """The smallest gap (m) between the vehicle's vertices and the tubes of the dock."""
    rings = min(ring_distance(points, c, dock.axis, dock.radius).min() for c in (dock.mouth, dock.back))
    return float(min(rings, rail_distance(points, dock).min()) - DOCK_THICKNESS)


@settings(max_examples=100, deadline=None)
@given(angles, angles, angles)
def test_the_stopped_vehicle_touches_the_dock_in_no_attitude(phi, theta, psi):
    gap = clearance(placed(CASE2_DOCK.station, phi, theta, psi), CASE2_DOCK)
    assert gap >= DOCK_CLEARANCE - 1e-6, f"attitude ({phi:.2f}, {theta:.2f}, {psi:.2f}): {gap:.3f} m from the dock"


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_along_the_path_the_vehicle_stops_in_front_of_the_mouth_and_never_reaches_the_dock(preset):
    reference = reference_path(PRESETS[preset])
    dock = station_dock(reference)
    nose = (along(reference[-1], dock.axis) - dock.mouth) @ dock.axis
    assert -0.5 < nose.max() < 0, f"{preset}: the nose stops {-nose.max():.2f} m before the mouth (0..0.5 m)"
    tangents = np.gradient(reference, axis=0)
    moving = np.nonzero(np.linalg.norm(tangents, axis=1) > 1e-9)[0]
    near = moving[np.linalg.norm(reference[moving] - dock.station, axis=1) < 3 * vehicle_reach()]
    gaps = [clearance(along(reference[k], tangents[k]), dock) for k in near[::10]]
    assert min(gaps) > 0.1, f"{preset}: on the way in the vehicle comes within {min(gaps):.3f} m of the dock"


def test_the_rings_take_the_fins_and_the_old_ring_did_not():
    """A vehicle along the axis passes the rings when its widest radius (the fins) is inside their inner
    radius; the 0.45 m ring (0.06 m tube) the station had before was narrower than the fins."""
    assert vehicle_radius() < CASE2_DOCK.radius - DOCK_THICKNESS - 0.15, (vehicle_radius(), CASE2_DOCK.radius)
    assert vehicle_radius() > 0.45 - 0.06, "the old ring would have let the fins through"
