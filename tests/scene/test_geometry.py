"""Scene geometry and panel conversions, without a browser."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.config.presets import PRESETS
from app.scene.fields import FieldSpec, from_panel, to_panel
from app.scene.geometry import (
    FUNNEL_FLARE,
    FUNNEL_LENGTH,
    REMUS_DIAMETER,
    REMUS_LENGTH,
    euler_to_wxyz,
    funnel_mesh,
    split_path,
    tail_fins,
    torpedo,
    tube,
    turned,
)
from app.scene.nodes import reference_path
from app.sim.trajectory import path_attitude

angles = st.floats(-math.pi, math.pi, allow_nan=False)


def rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    c, s = np.cos, np.sin
    rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    ry = np.array([[c(theta), 0, s(theta)], [0, 1, 0], [-s(theta), 0, c(theta)]])
    rx = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    return rz @ ry @ rx


def quaternion_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def tangent_attitude(tangent: np.ndarray) -> tuple[float, float]:
    """``(theta, psi)`` of a path heading along ``tangent`` (3,), as a run computes the path's attitude
    (app.sim.trajectory.path_attitude)."""
    theta, psi = path_attitude(np.vstack([np.zeros(3), tangent]), 1.0)[0]
    return float(theta), float(psi)


@settings(max_examples=200, deadline=None)
@given(angles, angles, angles)
def test_quaternion_is_the_J1_rotation(phi, theta, psi):
    q = euler_to_wxyz(phi, theta, psi)
    assert abs(np.linalg.norm(q) - 1) < 1e-12
    err = np.abs(quaternion_matrix(q) - rotation(phi, theta, psi)).max()
    assert err < 1e-12, f"quaternion and Rz Ry Rx differ by {err}"


def test_torpedo_hull_is_closed_and_remus_sized():
    (hull_v, hull_f), (fin_v, fin_f) = torpedo()
    assert hull_f.max() < len(hull_v) and fin_f.max() < len(fin_v)
    edges = Counter(tuple(sorted(e)) for f in hull_f for e in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])))
    assert set(edges.values()) == {2}, "every hull edge is shared by exactly two triangles (a closed surface)"
    length = hull_v[:, 0].max() - hull_v[:, 0].min()
    diameter = hull_v[:, 1].max() - hull_v[:, 1].min()
    assert abs(length - REMUS_LENGTH) < 1e-6 and abs(diameter - REMUS_DIAMETER) < 1e-3, (length, diameter)
    assert fin_v[:, 0].max() < 0, "the fins sit on the tail"
    assert np.abs(fin_v[:, 1:]).max() > REMUS_DIAMETER / 2, "the fins stand out of the hull"


def test_tube_follows_its_polyline_at_its_radius():
    points = np.column_stack([np.linspace(0, 5, 30), np.sin(np.linspace(0, 3, 30)), np.zeros(30)])
    verts, faces = tube(points, 0.2, sides=8)
    assert verts.shape == (30 * 8, 3) and faces.shape == (29 * 8 * 2, 3)
    radius = np.linalg.norm(verts.reshape(30, 8, 3) - points[:, None, :], axis=2)
    assert np.allclose(radius, 0.2, atol=1e-5), radius.max()


def test_transition_zone_moves_with_k_T1_and_k_T2():
    cfg = PRESETS["case2"]
    reference = reference_path(cfg)
    a = split_path(reference, 1400, 1600)
    b = split_path(reference, 1000, 1300)
    assert np.allclose(a.transition[0], reference[1400]) and np.allclose(a.transition[-1], reference[1600])
    assert np.allclose(b.transition[0], reference[1000]) and len(b.transition) == 301
    assert np.allclose(a.station, reference[-1]) and np.allclose(a.search[-1], a.transition[0])
    assert a.signal_radius == np.linalg.norm(reference[-1] - reference[1400])
    assert b.signal_radius > a.signal_radius, "an earlier switch is farther from the station"
    step = split_path(reference, 1500, 1500)
    assert len(step.transition) == 1, "k_T1 = k_T2 is a step switch: no transition zone"


def test_panel_conversions():
    bound = FieldSpec("constraints.docking.roll_max", "float", True, "deg", -90.0, 90.0, "")
    assert to_panel(bound, math.pi / 60) == 3.0
    assert math.isclose(from_panel(bound, 3.0), math.pi / 60, rel_tol=1e-15)
    gains = FieldSpec("fttsmc.C1", "vector", False, "1/s", 0.0, None, "")
    assert from_panel(gains, to_panel(gains, (35.0, 26.0, 14.0))) == [35.0, 26.0, 14.0]
    assert from_panel(gains, "0.5") == 0.5, "one value is broadcast by the config"


def test_the_funnel_mouth_lies_in_the_entry_plane_with_the_funnel_radius():
    mouth, axis, radius = np.array([2.0, 20.0, -14.0]), np.array([0.0, 1.0, 0.0]), 0.4
    vertices, faces = funnel_mesh(mouth, axis, radius)
    assert faces.max() < len(vertices)
    along = (vertices - mouth) @ axis
    off_axis = np.linalg.norm((vertices - mouth) - along[:, None] * axis, axis=1)
    assert along.max() == pytest.approx(0.0, abs=0.02), "nothing beyond the entry plane but the tube's thickness"
    assert along.min() == pytest.approx(-FUNNEL_LENGTH, abs=0.02), "the wide end before it"
    in_plane = np.abs(along) < 0.02
    assert off_axis[in_plane].min() == pytest.approx(radius, abs=0.02), "the mouth ring has the funnel radius"
    assert off_axis.max() == pytest.approx(FUNNEL_FLARE * radius, abs=0.03)


def _trailing_edge(fin) -> np.ndarray:
    """The fin's trailing edge at mid-span (body frame, hinge-relative), straight."""
    vertices = fin.mesh[0].astype(np.float64)
    aft = vertices[vertices[:, 0] < vertices[:, 0].min() + 1e-3]
    return aft.mean(axis=0)


def test_a_fin_turns_about_its_hinge_the_way_its_lift_pushes():
    """A positive angle turns a rudder's trailing edge to port (lift to starboard: Y_uu_delta_r > 0) and a
    stern plane's down (lift up: Z_uu_delta_s < 0), as app.sim.actuators signs them."""
    fins = {fin.name: fin for fin in tail_fins()}
    assert set(fins) == {"rudder_upper", "rudder_lower", "stern_port", "stern_starboard"}
    for name, fin in fins.items():
        R = quaternion_matrix(turned(fin.axis, 0.2))
        before, after = _trailing_edge(fin), R @ _trailing_edge(fin)
        moved = after - before
        if name.startswith("rudder"):
            assert moved[1] < -0.01 and abs(moved[2]) < 1e-9, (name, moved)
        else:
            assert moved[2] > 0.01 and abs(moved[1]) < 1e-9, (name, moved)
        radial = fin.mesh[0].astype(np.float64)[:, 1:].mean(axis=0)
        assert np.allclose(R @ np.array([0.0, *radial]), [0.0, *radial]), f"{name} turns about its own radial line"
