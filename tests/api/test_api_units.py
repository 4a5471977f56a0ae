"""Angles in degrees through REST, read by the config validation as the CLI reads them: "2deg" in
overrides, in a config body and in a live edit's schema; a bad one is a 422 naming the field."""

from __future__ import annotations

import math

import pytest

from tests.support import SHORT, submit

pytestmark = pytest.mark.timeout(90)


def test_degrees_in_overrides_and_in_a_config_body(client):
    by_override = submit(client, {**SHORT, "overrides": {**SHORT["overrides"], "constraints.docking.roll_max": "2deg"}})
    by_config = submit(
        client, {"config": {"duration": 0.1, "constraints": {"search": {"pitch_min": "-10deg"}}}, "figures": False}
    )
    roll = client.get(f"/api/jobs/{by_override['id']}/config").json()["constraints"]["docking"]["roll_max"]
    pitch = client.get(f"/api/jobs/{by_config['id']}/config").json()["constraints"]["search"]["pitch_min"]
    assert math.isclose(roll, math.radians(2), rel_tol=1e-12) and math.isclose(pitch, math.radians(-10), rel_tol=1e-12)


def test_a_bad_angle_is_a_422_naming_the_field(client):
    answer = client.post("/api/jobs", json={**SHORT, "overrides": {"constraints.docking.roll_max": "2 degrees"}})
    assert answer.status_code == 422, answer.text
    (error,) = answer.json()["detail"]
    assert error["loc"] == ["body", "overrides", "constraints.docking.roll_max"], error
    assert "not an angle" in error["msg"] and "3deg" in error["msg"], error
