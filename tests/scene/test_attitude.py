"""The drawn vehicle's nose is its body x axis, turned by the attitude of eta: for the attitude of a
path's tangent, the nose points along the path."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from app.config.presets import PRESETS
from app.scene.geometry import REMUS_LENGTH, euler_to_wxyz, torpedo
from app.scene.nodes import reference_path
from tests.scene.test_geometry import quaternion_matrix, tangent_attitude

unit = st.tuples(*(st.floats(-1, 1, allow_nan=False),) * 3).filter(
    lambda v: 0.1 < np.linalg.norm(v) and abs(v[2]) < 0.99 * np.linalg.norm(v)
)


@settings(max_examples=200, deadline=None)
@given(unit, st.floats(-math.pi, math.pi))
def test_the_attitude_of_a_tangent_puts_the_nose_along_it(tangent, phi):
    t = np.asarray(tangent) / np.linalg.norm(tangent)
    theta, psi = tangent_attitude(t)
    nose = quaternion_matrix(euler_to_wxyz(phi, theta, psi)) @ np.array([1.0, 0.0, 0.0])
    assert np.allclose(nose, t, atol=1e-9), f"nose {nose} is not along the tangent {t} (roll {phi:.2f})"


def test_the_mesh_nose_leads_along_the_spiral():
    """Posed with case1's tangent attitude, the hull's nose tip is its most forward point along the path
    and lies on the path's side ahead of the centre; the fins trail."""
    (hull, _), (fins, _) = torpedo()
    reference = reference_path(PRESETS["case1"])
    for k in (200, 900, 1600):
        tangent = reference[k + 1] - reference[k - 1]
        tangent /= np.linalg.norm(tangent)
        R = quaternion_matrix(euler_to_wxyz(0.0, *tangent_attitude(tangent)))
        ahead = (hull @ R.T) @ tangent
        assert math.isclose(ahead.max(), REMUS_LENGTH / 2, rel_tol=1e-6), ahead.max()
        assert ((fins @ R.T) @ tangent).max() < 0, "the fins are behind the centre"
        # psi follows the heading of the path (the yaw the nose shows in the overview)
        assert math.isclose(tangent_attitude(tangent)[1], math.atan2(tangent[1], tangent[0]), abs_tol=1e-12)
