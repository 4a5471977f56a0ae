"""A scene session on stand-ins for viser and the job service: the camera opens on the vehicle and
the path ahead, Whole path shows all of it; a replayed job's own config fills the panel and "Run
this again" re-runs that job as a new one; a comparison's vehicles each have a toggle and a Follow
choice; a job that builds its native code says so until its first frame; scene runs ask for
figures."""

from __future__ import annotations

import json
import math
import time
from typing import Any

import httpx
import numpy as np

from app.config.loader import apply_overrides, config_to_dict
from app.config.presets import PRESETS
from app.messages import final_message
from app.scene.camera import FOV, View, visible_width
from app.scene.client import HttpJobService
from app.scene.geometry import REMUS_LENGTH
from app.scene.nodes import VEHICLE_SCALE
from app.scene.panel import CAMERAS, NOBODY, RERUN_BUTTONS
from app.scene.session import Session
from tests.scene.fakes import Client, Jobs

LEAST_VEHICLE_PX = 120


def session(jobs: Jobs | None = None) -> tuple[Session, Client, Jobs]:
    client, jobs = Client(), jobs or Jobs()
    return Session(client, jobs), client, jobs  # type: ignore[arg-type]


def camera_view(client: Client) -> View:
    c = client.camera
    return View(np.asarray(c.position), np.asarray(c.look_at), np.array([0.0, 0.0, 1.0]), c.fov, 1440, 900)


def on_screen(view: View, points: np.ndarray) -> bool:
    pixels, depth = view.project(points)
    inside = (pixels[:, 0] >= 0) & (pixels[:, 0] <= visible_width(1440)) & (pixels[:, 1] >= 0) & (pixels[:, 1] <= 900)
    return bool(np.all(inside & (depth > 0)))


def wait_until(ready: Any, what: str, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while not ready():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def test_the_camera_opens_on_the_vehicle_and_whole_path_shows_all_of_it():
    s, client, _ = session()
    assert client.camera.fov == FOV
    view = camera_view(client)
    vehicle = s.nodes.vehicle.position
    _, right, _ = view.axes()
    ends = np.array(
        [vehicle - right * VEHICLE_SCALE * REMUS_LENGTH / 2, vehicle + right * VEHICLE_SCALE * REMUS_LENGTH / 2]
    )
    assert on_screen(view, ends), "the vehicle is in view, left of the panel"
    length = float(np.linalg.norm(np.diff(view.project(ends)[0], axis=0)))
    assert length >= LEAST_VEHICLE_PX, f"the vehicle is {length:.0f} px long: too far to see"
    assert not on_screen(view, s.nodes.reference), "the default view shows the path's current part, not all of it"
    s.panel.camera.click(CAMERAS[1])
    assert on_screen(camera_view(client), s.nodes.reference), "Whole path shows every point of the path"
    s.panel.camera.click(CAMERAS[0])
    assert np.allclose(camera_view(client).position, view.position), "Frame vehicle comes back to the vehicle"


def test_the_camera_moves_along_with_the_vehicle_keeping_the_viewers_angle():
    s, client, _ = session()
    client.camera.moved_by_viewer(np.add(client.camera.position, [0.0, 0.0, -3.0]), client.camera.look_at)  # turned
    turned = np.asarray(client.camera.position) - np.asarray(client.camera.look_at)
    frame = {"t": 6.0, "eta": [*s.nodes.reference[600], 0.0, 0.0, 0.0], "iterations": {"H": None, "S": None}}
    s.show_frame({**_frame(), **frame}, PRESETS["case2"])
    moved = np.asarray(client.camera.position) - np.asarray(client.camera.look_at)
    assert np.allclose(moved / np.linalg.norm(moved), turned / np.linalg.norm(turned)), "the viewer's angle"
    assert on_screen(camera_view(client), s.nodes.reference[600:601]), "the vehicle is still in view"


def test_a_frame_turns_the_fins_to_their_angles():
    s, client, _ = session()
    frame = {"t": 1.0, "eta": [*s.nodes.reference[100], 0.0, 0.0, 0.0], "iterations": {"H": None, "S": None}}
    angles = {"prop": 20.0, "rudder_upper": 0.2, "rudder_lower": 0.2, "stern_port": -0.1, "stern_starboard": None}
    s.show_frame({**_frame(), **frame, "act": angles}, PRESETS["case2"])
    vehicle = s.nodes.vehicle.name
    upper = client.scene.nodes[f"{vehicle}/fin_rudder_upper"].wxyz
    assert np.allclose(upper, [math.cos(0.1), 0.0, 0.0, math.sin(0.1)]), "the rudder turned 0.2 rad about body z"
    port = client.scene.nodes[f"{vehicle}/fin_stern_port"].wxyz
    assert np.allclose(port, [math.cos(-0.05), 0.0, math.sin(-0.05), 0.0]), "the stern plane about body y"
    assert not hasattr(client.scene.nodes[f"{vehicle}/fin_stern_starboard"], "wxyz"), "an unknown angle: left as it was"


def _frame() -> dict[str, Any]:
    return {
        "type": "frame",
        "nu": [0.0] * 6,
        "p_d": [0.0] * 3,
        "psi_path": None,
        "tau": [0.0] * 6,
        "tau_cmd": [0.0] * 6,
        "tau_d": [0.0] * 6,
        "tau_d_hat": [0.0] * 6,
        "w_H": 1.0,
        "phase": 0,
        "solve_ms": {"H": 0.1, "S": 0.05},
        "error": 0.1,
        "wall": None,
    }


def ltv_job(jobs: Jobs, job_id: str = "0ebb994bebb14b66be2243f1acb2ede9") -> str:
    config = config_to_dict(apply_overrides(PRESETS["case2-ltv"], {"duration": 12.0}))
    config["edits"] = [{"k": 300, "overrides": {"allocator.k_T1": 1100}}]
    jobs.store(job_id, config)
    return job_id


def test_a_replayed_job_shows_its_own_config_and_run_this_again_reruns_it_as_a_new_job():
    jobs = Jobs()
    original = ltv_job(jobs)
    s, _, _ = session(jobs)
    assert s.panel.inputs["pmpc.prediction"].value == "frozen-J", "the panel opens on case2"
    assert s.load_job(original)
    assert s.panel.inputs["pmpc.prediction"].value == "ltv", "the replayed job's own prediction"
    assert all(h.disabled for h in s.panel.shown.values()), "read-only"
    assert "1100" in s.panel.schedule_text.content, "its edit schedule"
    s.seek(4.0)
    assert s.panel.k_T1.value == 1100, "the value in force at 4 s (the edit at 3 s)"
    jobs.release.clear()  # the new job's stream waits: the session is caught following it
    jobs.streams["rerun" + "1".zfill(27)] = [final_message("succeeded", "", None)]
    s.panel.job_buttons.click(RERUN_BUTTONS[0])
    assert jobs.reruns == [original], "a rerun of the replayed job, through the service (POST .../rerun)"
    new = "rerun" + "1".zfill(27)
    assert s.job_id == new and f"A rerun of `{original[:8]}`" in s.panel.source.content
    assert s.panel.inputs["pmpc.prediction"].value == "ltv" and s.panel.k_T1.value == 1400, "as submitted"
    jobs.release.set()
    wait_until(lambda: new in jobs.followed and s.job_id is None, "the rerun to be followed to its end")
    assert jobs.submitted == [], "no new job from the panel's values: the rerun repeats the original"


def test_a_comparisons_vehicles_each_have_a_toggle_and_a_follow_choice():
    jobs = Jobs()
    config = config_to_dict(apply_overrides(PRESETS["case2"], {"duration": 10.0}))
    for job_id, controller in (("a" * 32, "pmpc-fttsmc"), ("b" * 32, "mpc-smc")):
        jobs.store(job_id, {**config, "controller": controller})
    jobs.comparisons["c" * 32] = {
        "status": "done",
        "jobs": [
            {"id": "a" * 32, "controller": "pmpc-fttsmc", "status": "succeeded"},
            {"id": "b" * 32, "controller": "mpc-smc", "status": "succeeded"},
        ],
    }
    s, client, _ = session(jobs)
    s.load_replay("c" * 32)  # no job of that id: a comparison
    assert len(s.nodes.fleet) == 2
    assert s.panel.follow.options == (NOBODY, "pmpc-fttsmc", "mpc-smc")
    assert [t.value for t in s.panel.vehicle_toggles] == [True, True] and s.panel.vehicles_folder.visible
    s.seek(5.0)
    s.panel.follow.user_sets("mpc-smc")
    second = s.nodes.fleet[1]
    assert np.allclose(client.camera.look_at, second.position), "the camera rides behind the chosen vehicle"
    s.panel.vehicle_toggles[0].user_sets(False)
    first = s.nodes.fleet[0]
    assert not any(n.visible for n in (first.frame, first.trail, first.label, first.leader)), "hidden whole"
    assert second.frame.visible and second.label.visible
    s.panel.camera.click(CAMERAS[0])
    assert s.panel.follow.value == NOBODY and s.followed is None, "a camera button ends following"
    s.reset()
    assert s.nodes.fleet == [] and s.panel.follow.options == (NOBODY, "vehicle") and not s.panel.vehicles_folder.visible


def test_a_job_that_builds_its_native_code_says_so_until_its_first_frame():
    jobs = Jobs()
    s, _, _ = session(jobs)
    job_id = "submitted" + "1".zfill(24)
    jobs.store(job_id, config_to_dict(PRESETS["case2"]), status="running", compiling={"built": 2, "total": 5})
    jobs.streams[job_id] = [{**_frame(), "t": 0.01, "eta": [0.0] * 6, "iterations": {"H": None, "S": None}}]
    jobs.release.clear()
    s.run()
    wait_until(lambda: "compiling native code" in s.panel.status.content, "the compile status")
    assert "compiling native code for this configuration (first run only)" in s.panel.status.content
    assert "2 of 5 libraries" in s.panel.status.content, s.panel.status.content
    jobs.release.set()
    wait_until(lambda: s.panel.status.content.startswith("Running job"), "the status once frames come")
    time.sleep(1.0)  # longer than the status poll: it says nothing more once frames come
    assert s.panel.status.content.startswith("Running job"), s.panel.status.content


def test_runs_started_from_the_scene_ask_for_figures_and_a_rerun_posts_to_the_rerun_route():
    asked: list[tuple[str, str, Any]] = []

    def answer(request: httpx.Request) -> httpx.Response:
        asked.append((request.method, request.url.path, json.loads(request.content) if request.content else None))
        return httpx.Response(202, json={"id": "new-job"})

    service = HttpJobService("http://127.0.0.1:1", transport=httpx.MockTransport(answer))
    assert service.submit("case2", {"duration": 5.0}) == "new-job"
    method, path, body = asked[-1]
    assert (method, path) == ("POST", "/api/jobs") and body["figures"] is True, body
    assert math.isclose(body["pace"], 1.0), "in real time, to be watched and edited"
    assert service.rerun("0ebb994b") == "new-job"
    assert asked[-1][:2] == ("POST", "/api/jobs/0ebb994b/rerun")
