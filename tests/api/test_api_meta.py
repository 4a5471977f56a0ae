"""What the service says about itself: the job statuses and the events' words (so clients keep no
copy) and where the 3D scene really listens."""

from __future__ import annotations

import socket

import httpx
import pytest

from app.control.subproblems import PMPC_CHAIN
from app.messages import ENDED, JOB_STATUSES
from tests.probe import free_port
from tests.support import make_client

pytestmark = pytest.mark.timeout(120)


def test_health_lists_the_statuses(client):
    statuses = client.get("/api/health").json()["statuses"]
    assert statuses == {"all": list(JOB_STATUSES), "ended": list(ENDED)}, statuses


def test_health_says_what_each_event_means_as_the_sub_problem_table_does(client):
    """The job page shows these words and keeps none of its own: every sub-problem's failure is there."""
    events = client.get("/api/health").json()["events"]
    for row in PMPC_CHAIN:
        assert events[row.event] == row.meaning, (row.event, events)
    assert {"nmpc_failed", "signal_range_entered", "config_updated"} <= set(events), events


def test_scene_reports_the_port_it_bound_not_the_one_asked(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", free_port()))
        taken.listen()
        asked = taken.getsockname()[1]
        with make_client(tmp_path, workers=1, scene=True, scene_port=asked) as client:
            scene = client.get("/api/scene").json()
            assert scene["enabled"] and scene["port"] != asked, f"asked {asked} (taken), reported {scene}"
            assert httpx.get(f"http://127.0.0.1:{scene['port']}", timeout=10).status_code == 200
