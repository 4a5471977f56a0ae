"""Runs as records: a rerun is a new job and keeps the original whole, a live-edited run's config
carries its edit schedule and a rerun repeats it to the bit, comparisons and sweeps are listed, and
short ids name what the dashboard shows."""

from __future__ import annotations

import hashlib
import io
import uuid

import numpy as np
import pytest

from app.api.db import SweepRow, utcnow
from app.report.figures import FIGURES
from app.report.writer import read_timeseries
from tests.support import SHORT, make_client, submit, wait_ended, wait_progress, wait_until

pytestmark = pytest.mark.timeout(240)
ON_BOTH_DATABASES = True  # what is stored: on SQLite and on PostgreSQL (tests/conftest.py)
TIMINGS = ("solve_ms_H", "solve_ms_S", "step_ms")  # wall-clock measures: the only columns a repeat may change


def files(data_dir, job_id: str) -> dict[str, str]:
    """Every result file of a job, by path, as its digest."""
    folder = data_dir / "jobs" / job_id
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.rglob("*") if p.is_file()
    }


def wait_figures(client, job_id: str) -> None:
    def done() -> bool:
        return len(client.get(f"/api/jobs/{job_id}/figures").json()["data"]) == len(FIGURES)

    wait_until(done, 120, f"the figures of {job_id}")


def record(client, job_id: str) -> dict:
    return {part: client.get(f"/api/jobs/{job_id}{part}").json() for part in ("", "/config", "/metrics", "/events")}


def physics(client, job_id: str) -> dict[str, np.ndarray]:
    """The job's time series but its wall-clock columns."""
    body = client.get(f"/api/jobs/{job_id}/timeseries", params={"format": "parquet"}).content
    table = read_timeseries(io.BytesIO(body)).drop_columns(list(TIMINGS))  # phase as codes
    return {name: table.column(name).to_numpy() for name in table.column_names}


def assert_same_series(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert a.keys() == b.keys()
    for name, values in a.items():
        assert np.array_equal(values, b[name], equal_nan=True), f"{name} differs"


def test_a_rerun_is_a_new_job_and_the_original_stays_as_it_was(tmp_path, database_url):
    with make_client(tmp_path, workers=1, database_url=database_url) as client:
        original = wait_ended(client, submit(client, {**SHORT, "figures": True})["id"])
        assert original["status"] == "succeeded", original
        wait_figures(client, original["id"])
        before, stored = record(client, original["id"]), files(tmp_path, original["id"])

        answer = client.post(f"/api/jobs/{original['id'][:8]}/rerun")  # by its short id, as the dashboard shows it
        assert answer.status_code == 202, answer.text
        again = answer.json()
        assert again["id"] != original["id"] and again["rerun_of"] == original["id"], again
        assert wait_ended(client, again["id"])["status"] == "succeeded"
        wait_figures(client, again["id"])

        after = record(client, original["id"])
        assert after[""].pop("reruns") == [again["id"]] and before[""].pop("reruns") == []
        assert after == before, "the original's state, config, metrics and events are unchanged"
        assert files(tmp_path, original["id"]) == stored, "the original's files are byte-identical"
        assert client.get(f"/api/jobs/{again['id']}/config").json() == before["/config"]
        assert_same_series(physics(client, again["id"]), physics(client, original["id"]))  # same config, same run

        assert client.delete(f"/api/jobs/{original['id']}").status_code == 204, "only an explicit delete removes it"
        assert client.get(f"/api/jobs/{again['id']}").json()["rerun_of"] is None, "the link goes with the original"


@pytest.mark.parametrize("fused", ["on", "off"])
def test_a_live_edited_run_is_repeated_to_the_bit_by_its_rerun(tmp_path, fused, database_url):
    edit = {"allocator.k_T1": 1100, "fttsmc.k1": 0.9}
    with make_client(tmp_path, workers=1, database_url=database_url) as client:
        overrides = {"duration": 16.0, "solver.fused": fused}
        job = submit(client, {"preset": "case2", "overrides": overrides, "figures": False, "pace": 2.0})
        wait_progress(client, job["id"])
        reply = client.post(f"/api/jobs/{job['id']}/updates", json={"overrides": edit}).json()
        assert reply["sent"], f"at pace 2 the edit has 5 s to arrive before k_T1 = 1100 passes: {reply}"
        edited = wait_ended(client, job["id"], timeout=120)
        assert edited["status"] == "succeeded", edited
        (applied,) = edited["edits"]
        assert applied["overrides"] == edit and 0 < applied["k"] <= reply["k_next"], applied
        assert applied["t"] == pytest.approx(applied["k"] * 0.01)
        config = client.get(f"/api/jobs/{job['id']}/config").json()
        assert config["edits"] == [{"k": applied["k"], "overrides": edit}], "the record carries its edit schedule"
        assert config["allocator"]["k_T1"] == 1400, "and the config as it was submitted"
        assert edited["prescribed_transition_s"] == pytest.approx(5.0), "T (k_T2 - k_T1) of the values in force"

        again = wait_ended(client, client.post(f"/api/jobs/{job['id']}/rerun").json()["id"], timeout=120)
        assert again["status"] == "succeeded" and again["edits"] == edited["edits"], again
        assert_same_series(physics(client, again["id"]), physics(client, job["id"]))  # repeated to the bit
        events = [(e["k"], e["kind"], e["detail"]) for e in client.get(f"/api/jobs/{job['id']}/events").json()["data"]]
        assert [
            (e["k"], e["kind"], e["detail"]) for e in client.get(f"/api/jobs/{again['id']}/events").json()["data"]
        ] == events


def test_comparisons_and_sweeps_are_listed_and_found_by_their_short_ids(tmp_path, database_url):
    with make_client(tmp_path, workers=2, database_url=database_url) as client:
        short = {"preset": "case1", "overrides": {"duration": 0.3}, "figures": False}
        comparison = client.post("/api/comparisons", json={**short, "controllers": ["pmpc-fttsmc", "mpc-smc"]}).json()
        sweep = client.post(
            "/api/sweeps", json={**short, "mode": "grid", "parameters": [{"field": "fttsmc.k1", "values": [0.5, 1.0]}]}
        ).json()
        for job in comparison["jobs"]:
            wait_ended(client, job["id"])
        wait_until(lambda: client.get(f"/api/sweeps/{sweep['id']}").json()["status"] == "done", 60, "the sweep")

        (listed,) = client.get("/api/comparisons").json()["data"]
        assert listed == {
            "id": comparison["id"],
            "created_at": comparison["created_at"],
            "status": "done",
            "scenario": "case1",
            "controllers": ["pmpc-fttsmc", "mpc-smc"],
            "count": 2,
            "done": 2,
        }
        sweeps = client.get("/api/sweeps", params={"status": "done", "scenario": "case1"}).json()
        assert sweeps["count"] == 1 and sweeps["data"][0]["fields"] == ["fttsmc.k1"], sweeps
        assert sweeps["data"][0]["mode"] == "grid" and sweeps["data"][0]["done"] == 2, sweeps
        for path, params in (("/api/comparisons", {"scenario": "case2"}), ("/api/sweeps", {"status": "running"})):
            assert client.get(path, params=params).json() == {"data": [], "count": 0}, f"{path} {params}"
        assert client.get("/api/sweeps", params={"offset": 1}).json() == {"data": [], "count": 1}
        assert client.get("/api/comparisons", params={"status": "nope"}).status_code == 422

        assert client.get(f"/api/comparisons/{comparison['id'][:8]}").json()["id"] == comparison["id"]
        assert client.get(f"/api/sweeps/{sweep['id'][:10]}").json()["id"] == sweep["id"]
        job = comparison["jobs"][0]
        assert client.get(f"/api/jobs/{job['id'][:8]}").json()["comparison_id"] == comparison["id"]
        assert client.get(f"/api/jobs/{job['id'][:8]}/metrics").status_code == 200


def test_a_short_id_that_names_none_or_several_is_a_404_saying_so(tmp_path, database_url):
    with make_client(tmp_path, workers=1, database_url=database_url) as client:
        with client.app.state.db.session() as session, session.begin():
            for _ in range(2):  # two sweeps whose ids share their first 8 characters
                session.add(
                    SweepRow(
                        id="abcdef01" + uuid.uuid4().hex[8:],
                        created_at=utcnow(),
                        request={"mode": "grid"},
                        fields=[],
                        metrics=[],
                    )
                )
        several = client.get("/api/sweeps/abcdef01")
        assert several.status_code == 404 and "give more characters" in several.json()["detail"], several.text
        assert client.get("/api/jobs/abcdef01").json()["detail"] == "no job 'abcdef01'"
        assert client.get("/api/jobs/abc").status_code == 404, "fewer than 8 characters name nothing"
        assert "8 or more" in client.get("/api/comparisons/XYZ").json()["detail"]
