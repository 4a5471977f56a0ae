"""A job from submission to deletion, with every result endpoint, and several jobs at once."""

from __future__ import annotations

import io
import math
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from app.api.worker import JobSpec, simulate_job
from app.config.loader import config_to_dict, load_config
from tests.probe import wait_until
from tests.support import SHORT, submit, wait_ended

pytestmark = pytest.mark.timeout(120)
ON_BOTH_DATABASES = True  # what is stored: on SQLite and on PostgreSQL (tests/conftest.py)


def test_health_and_presets(client):
    health = client.get("/api/health").json()
    assert health["status"] == "ok" and health["executor"] == "local" and health["workers"] == 2

    presets = client.get("/api/presets").json()
    assert presets["count"] == len(presets["data"]) >= 4
    assert {"case1", "case2", "case2-literal", "case2-large-disturbance"} <= {p["name"] for p in presets["data"]}

    case2 = client.get("/api/presets/case2").json()
    fields = {f["field"]: f for f in case2["fields"]}
    np_field = fields["pmpc.Np"]
    assert (np_field["value"], np_field["unit"], np_field["minimum"], np_field["maximum"]) == (35, "samples", 1, 200)
    assert fields["T"]["unit"] == "s" and fields["T"]["minimum"] > 0
    assert fields["disturbance.amplitude"]["length"] == 6 and fields["disturbance.amplitude"]["minimum"] == 0
    assert fields["constraints.docking.roll_max"]["description"]
    assert set(fields["controller"]["choices"]) >= {"pmpc-fttsmc"}
    assert all(f["unit"] is not None for f in case2["fields"]), "every config field should carry a unit"
    assert case2["config"]["trajectory"]["kind"] == "search-dock"


def test_job_lifecycle(client):
    body = {
        **SHORT,
        "controller": "pmpc-fttsmc",
        "solver": "qpoases",
        "overrides": {"duration": 0.5, "pmpc.Np": 20},
        "figures": True,
    }
    created = client.post("/api/jobs", json=body)
    assert created.status_code == 202, created.text
    job = created.json()
    assert created.headers["location"] == f"/api/jobs/{job['id']}"
    assert job["status"] in ("queued", "running") and job["controller"] == "pmpc-fttsmc"

    done = wait_ended(client, job["id"], timeout=90)
    assert done["status"] == "succeeded", done["reason"]
    assert done["progress"] == 1.0
    assert done["run_s"] > 0 and done["queued_s"] >= 0
    assert done["metrics"]["status"] == "succeeded" and done["metrics"]["samples"] == 50

    config = client.get(f"/api/jobs/{job['id']}/config").json()
    assert config["pmpc"]["Np"] == 20 and config["duration"] == 0.5 and config["solver"]["name"] == "qpoases"
    assert done["solver"] == "qpoases" and done["controller"] == "pmpc-fttsmc"
    metrics = client.get(f"/api/jobs/{job['id']}/metrics").json()
    assert math.isfinite(metrics["final_error_m"])

    series = client.get(f"/api/jobs/{job['id']}/timeseries", params={"every": 10}).json()
    assert series["count"] == 5 and series["columns"][:2] == ["t", "x"]
    assert series["data"]["t"] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    csv = client.get(f"/api/jobs/{job['id']}/timeseries", params={"format": "csv"})
    assert csv.headers["content-type"].startswith("text/csv") and len(csv.text.strip().splitlines()) == 51
    parquet = client.get(f"/api/jobs/{job['id']}/timeseries", params={"format": "parquet", "every": 2})
    assert pq.read_table(io.BytesIO(parquet.content)).num_rows == 25

    figures = wait_until(  # rendered after the job succeeded (app.report.render)
        lambda: (f := client.get(f"/api/jobs/{job['id']}/figures").json())["count"] > 0 and f, 60, "figures"
    )
    png = client.get(f"/api/jobs/{job['id']}/figures/{figures['data'][0]}.png")
    assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"

    listed = client.get("/api/jobs", params={"status": "succeeded"}).json()
    assert job["id"] in [j["id"] for j in listed["data"]] and listed["count"] >= 1

    job_dir = client.app.state.store.job_dir(job["id"])
    assert (job_dir / "timeseries.parquet").is_file()
    assert client.delete(f"/api/jobs/{job['id']}").status_code == 204
    assert not job_dir.exists(), "deleting a job must remove its files"
    assert client.get(f"/api/jobs/{job['id']}").status_code == 404


def test_several_jobs_at_once(client):
    """Four jobs on two workers; the first held to a tenth of real time (at least 3 s of wall time,
    however fast the machine), so the second worker's job runs within its span."""
    held = submit(client, {**SHORT, "overrides": {"duration": 0.3}, "pace": 0.1})
    jobs = [held, *(submit(client, {**SHORT, "overrides": {"duration": 0.3 + 0.1 * i}}) for i in range(1, 4))]
    done = [wait_ended(client, job["id"], timeout=90) for job in jobs]
    assert [d["status"] for d in done] == ["succeeded"] * 4, [d["reason"] for d in done]
    assert [d["metrics"]["samples"] for d in done] == [30, 40, 50, 60]
    (held_from, held_to), (other_from, other_to) = ((d["started_at"], d["finished_at"]) for d in done[:2])
    assert held_from < other_to and other_from < held_to, f"two workers should overlap jobs: {done[:2]}"


def test_pagination(client):
    first = client.get("/api/jobs", params={"limit": 2, "offset": 0}).json()
    second = client.get("/api/jobs", params={"limit": 2, "offset": 2}).json()
    assert first["count"] == second["count"] >= 4
    assert len(first["data"]) == 2 and not {j["id"] for j in first["data"]} & {j["id"] for j in second["data"]}


def test_paced_job_runs_no_faster_than_asked(client):
    """pace = 4 holds a 1 s scenario to at least 0.25 s of wall time (real-time demos use pace = 1)."""
    body = {"preset": "case2", "overrides": {"duration": 1.0}, "figures": False, "pace": 4.0}
    job = client.post("/api/jobs", json=body).json()
    done = wait_ended(client, job["id"])
    assert done["status"] == "succeeded", done
    assert done["run_s"] >= 0.25, f"ran in {done['run_s']:.3f} s, faster than 4x real time"
    bad = client.post("/api/jobs", json={**body, "pace": 0})
    assert bad.status_code == 422 and "pace" in str(bad.json()["detail"])


def test_pace_holds_from_the_first_sample_after_a_slow_build(monkeypatch):
    """A paced run that compiled for a while first must not sprint to catch up with its submission
    time: live edits rely on its pace (the second of simulation below lasts at least 0.25 s)."""
    monkeypatch.setattr("app.api.worker.prepare", lambda cfg, report=None: time.sleep(1.0))
    frames: list[tuple[float, float]] = []

    def send(message):
        if message["kind"] == "progress":
            frames.append((time.perf_counter(), message["frame"]["t"]))

    config = config_to_dict(load_config("case2", {"duration": 1.0}))
    spec = JobSpec("paced", config, out_dir="unused", figures=False, frame_hz=1000.0, pace=4.0)
    result = simulate_job(spec, send, cancelled=lambda: False)
    assert not isinstance(result, dict) and result.status == "succeeded", result
    (first_at, first_t), (last_at, last_t) = frames[0], frames[-1]
    assert last_at - first_at >= (last_t - first_t) / 4.0 * 0.95, (
        f"{last_t - first_t:.2f} s in {last_at - first_at:.3f} s"
    )


def test_a_fast_run_still_streams_a_frame_at_every_percent():
    """frame_hz bounds the frames a second; a run that computes in milliseconds still sends one at
    every 1/PROGRESS_FRAMES of it, so that its stream's history (a late joiner's replay) covers it."""
    progress: list[float] = []

    def send(message):
        if message["kind"] == "progress":
            progress.append(message["progress"])

    config = config_to_dict(load_config("case1", {"duration": 20.0}))  # 2000 samples, a callback every 10
    spec = JobSpec("fast", config, out_dir="unused", figures=False, frame_hz=1e-3)  # one a 1000 s: none by time
    result = simulate_job(spec, send, cancelled=lambda: False)
    assert not isinstance(result, dict) and result.status == "succeeded", result
    steps = np.diff(progress)
    assert 100 <= len(progress) <= 102 and progress[-1] == 1.0, progress
    assert steps.max() <= 0.01 + 1e-12, "no gap wider than a percent"
