"""The scene's camera without a browser: the default view frames the vehicle and the path ahead of
it big enough to be seen, the whole-path view holds all of the path, both in the canvas left of the
panel and under the sea surface; moving along keeps the viewer's angle and zoom."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.config.presets import PRESETS
from app.scene.camera import (
    DEFAULT_SIZE,
    DIRECTION,
    FOV,
    SURFACE_CLEARANCE,
    View,
    aim,
    current_part,
    framed,
    framing,
    place,
    slide,
    visible_width,
)
from app.scene.geometry import REMUS_LENGTH
from app.scene.nodes import VEHICLE_SCALE, reference_path, vehicle_reach

W, H = DEFAULT_SIZE
DRAWN_LENGTH = VEHICLE_SCALE * REMUS_LENGTH  # m
LEAST_VEHICLE_PX = 120  # the drawn vehicle across the view is at least this long on a 900 px canvas


def in_view(view: View, points: np.ndarray) -> np.ndarray:
    """Which of ``points`` (N, 3) show in front of the camera, in the canvas left of the panel."""
    pixels, depth = view.project(points)
    x, y = pixels[:, 0], pixels[:, 1]
    return (depth > 0) & (x >= 0) & (x <= visible_width(view.width)) & (y >= 0) & (y <= view.height)


def drawn_length_px(view: View, at: np.ndarray) -> float:
    """How long (px) the drawn vehicle at ``at`` shows when it lies across the view."""
    _, right, _ = view.axes()
    pixels, _ = view.project(np.array([at - right * DRAWN_LENGTH / 2, at + right * DRAWN_LENGTH / 2]))
    return float(np.linalg.norm(pixels[1] - pixels[0]))


@pytest.mark.parametrize("name", ["case1", "case2", "remus-spiral"])
def test_the_default_view_frames_the_vehicle_and_the_path_ahead_big_enough_to_see(name):
    cfg = PRESETS[name]
    reference = reference_path(cfg)
    for k in (0, len(reference) // 3, 2 * len(reference) // 3, len(reference) - 1):
        vehicle = reference[k] + np.array([0.4, -0.3, 0.2])  # a little off the path, as a run is
        part = current_part(reference, k)
        view = place(framing(np.vstack([part, vehicle]), vehicle_reach()), DIRECTION, FOV, W, H)
        ends = vehicle + vehicle_reach() * np.array(
            [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
        )
        shown = in_view(view, np.vstack([part, ends]))
        assert shown.all(), f"{name} at k={k}: {np.count_nonzero(~shown)} of the framed points out of view"
        length = drawn_length_px(view, vehicle)
        assert length >= LEAST_VEHICLE_PX, f"{name} at k={k}: the vehicle is {length:.0f} px long"
        assert view.position[2] <= -SURFACE_CLEARANCE + 1e-9, f"{name} at k={k}: camera at z={view.position[2]:.2f}"


def test_the_path_part_is_what_lies_just_behind_and_ahead_along_the_path():
    reference = reference_path(PRESETS["case1"])  # 10 m/s: the part is metres of path, not seconds
    k = 800
    part = current_part(reference, k)
    length = float(np.linalg.norm(np.diff(part, axis=0), axis=1).sum())
    assert 8.5 <= length <= 9.5, f"{length:.2f} m of path framed, want about 1 m behind and 8 m ahead"
    assert any(np.array_equal(p, reference[k]) for p in part)


@pytest.mark.parametrize("name", ["case1", "case2", "remus-spiral"])
def test_the_whole_path_view_holds_every_point_of_the_path(name):
    reference = reference_path(PRESETS[name])
    view = place(framing(reference, vehicle_reach()), DIRECTION, FOV, W, H)
    shown = in_view(view, reference)
    assert shown.all(), f"{name}: {np.count_nonzero(~shown)} of {len(reference)} path points out of view"


def test_a_framed_point_shows_in_the_middle_of_the_canvas_left_of_the_panel():
    centre = np.array([3.0, 4.0, -8.0])
    view = aim(centre, DIRECTION, 15.0, FOV, W, H)
    (pixel,), _ = view.project(centre)
    assert math.isclose(pixel[0], visible_width(W) / 2, abs_tol=1e-6), pixel
    assert math.isclose(pixel[1], H / 2, abs_tol=1e-6), pixel


directions = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(
    lambda d: math.hypot(d[0], d[1]) > 0.2 and d[2] / math.hypot(*d) < 0.4  # never up to the surface from 25 m
)


@settings(max_examples=100, deadline=None)
@given(directions, st.floats(3.0, 60.0), st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-40, -25)))
def test_moving_along_keeps_the_viewers_angle_and_zoom(direction, distance, centre):
    direction = np.array(direction) / np.linalg.norm(direction)
    view = aim(np.array(centre), direction, distance, FOV, W, H)  # deep enough: the surface changes nothing
    assert np.allclose(framed(view)[0], direction) and math.isclose(framed(view)[1], distance)
    moved = slide(view, np.array(centre) + [5.0, -3.0, 2.0], framed(view)[0])
    assert np.allclose(framed(moved)[0], direction), "the viewer's angle"
    assert math.isclose(framed(moved)[1], distance), "the viewer's zoom"
    assert np.allclose(moved.look_at - view.look_at, [5.0, -3.0, 2.0]), "the camera moves with the framed part"


def test_near_the_surface_the_camera_stays_under_it_and_recovers_its_angle_deeper():
    view = aim(np.array([0.0, 0.0, -1.0]), DIRECTION, 15.0, FOV, W, H)
    assert view.position[2] <= -SURFACE_CLEARANCE + 1e-9
    assert math.isclose(framed(view)[1], 15.0), "lowered to the surface, as far away"
    deeper = slide(view, np.array([0.0, 0.0, -20.0]), DIRECTION)
    assert np.allclose(framed(deeper)[0], DIRECTION / np.linalg.norm(DIRECTION)), "the angle the surface had flattened"
