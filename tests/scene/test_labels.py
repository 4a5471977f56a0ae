"""The names of a comparison's vehicles never cover each other, however the vehicles crowd (all at
one point, as they start), and each label shows where its layout put it, near its vehicle."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from app.scene.camera import DEFAULT_SIZE, DIRECTION, FOV, aim
from app.scene.labels import GAP_PX, LIFT_PX, Box, label_positions, label_size, layout

NAMES = ["pmpc-fttsmc", "mpc-smc", "mpc", "pmpc-fttsmc (rerun)", "a", "mpc-smc 2"]


def assert_apart(boxes) -> None:
    for (i, a), (j, b) in itertools.combinations(enumerate(boxes), 2):
        assert not a.overlaps(b), f"labels {i} and {j} overlap: {a} {b}"


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(0, 1440), st.floats(0, 900)) | st.just((700.0, 450.0)),  # crowds at one point too
        min_size=1,
        max_size=len(NAMES),
    )
)
def test_no_two_labels_overlap_wherever_the_vehicles_are(anchors):
    boxes = layout(np.array(anchors), NAMES[: len(anchors)])
    assert_apart(boxes)
    for (x, y), box in zip(anchors, boxes, strict=True):
        assert box.x == x + LIFT_PX[0], "a label is moved up only, never sideways"
        assert box.y <= y - LIFT_PX[1] + 1e-9, "never below its place over the vehicle"


def test_vehicles_at_one_point_get_a_stack_of_labels_one_above_the_other():
    anchors = np.tile([700.0, 450.0], (3, 1))
    boxes = layout(anchors, NAMES[:3])
    tops = sorted(box.y for box in boxes)
    height = label_size("x")[1]
    assert np.allclose(np.diff(tops), height + GAP_PX), f"a tight stack, not spread across the screen: {tops}"


def test_labels_far_apart_stay_at_their_vehicles():
    anchors = np.array([[200.0, 300.0], [900.0, 700.0]])
    boxes = layout(anchors, NAMES[:2])
    for (x, y), box in zip(anchors, boxes, strict=True):
        assert (box.x, box.y) == (x + LIFT_PX[0], y - LIFT_PX[1])


def test_each_label_is_placed_in_the_world_where_it_shows_at_its_box():
    view = aim(np.array([2.0, 8.0, -6.0]), DIRECTION, 14.0, FOV, *DEFAULT_SIZE)
    vehicles = np.array([[2.0, 8.0, -6.0], [2.1, 8.0, -6.05], [4.0, 6.0, -7.0]])  # two nearly in one place
    texts = NAMES[:3]
    corners = label_positions(view, vehicles, texts)
    boxes = layout(view.project(vehicles)[0], texts)
    shown, _ = view.project(corners)
    for box, (x, y) in zip(boxes, shown, strict=True):
        assert np.isclose(x, box.x) and np.isclose(y, box.y), f"drawn at {(x, y)}, laid out at {(box.x, box.y)}"
    assert_apart(boxes)


def test_the_vehicles_labels_keep_clear_of_the_docking_stations_label():
    view = aim(np.array([2.0, 8.0, -6.0]), DIRECTION, 14.0, FOV, *DEFAULT_SIZE)
    vehicles = np.array([[2.0, 8.0, -6.0], [2.05, 8.0, -6.0]])  # docking, side by side
    (pixel,), _ = view.project(vehicles[0])
    station = Box(pixel[0] + LIFT_PX[0] - 10.0, pixel[1] - LIFT_PX[1] + 5.0, *label_size("docking station"))
    boxes = layout(view.project(vehicles)[0], NAMES[:2], [station])
    assert_apart([*boxes, station])
    _, right, up = view.axes()  # the same, in the world: the station's label where it shows at `station`
    scale = view.metres_per_px(float(view.project(vehicles[0])[1][0]))
    corner = vehicles[0] + scale * ((station.x - pixel[0]) * right - (station.y - pixel[1]) * up)
    shown, _ = view.project(label_positions(view, vehicles, NAMES[:2], [(corner, "docking station")]))
    drawn = [Box(x, y, *label_size(text)) for (x, y), text in zip(shown, NAMES[:2], strict=True)]
    assert_apart([*drawn, Box(station.x - 1e-6, station.y, station.w, station.h)])
