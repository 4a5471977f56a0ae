"""A full data disk: the data dir on a tiny tmpfs mounted by the test (as root; skipped with the
reason where mounting is refused). A job whose results cannot be written ends ``failed`` saying "the
data disk is full" and where the data dir is; the server keeps answering; earlier results stay
intact; after a DELETE frees space, jobs run again.

The first test keeps the database off the tiny disk (``--database-url``), so that what fills is the
result files; the second leaves it in the data dir, filled to the last byte: a submission is then
refused with 507 in the same words. The server's log is kept off the tiny disk too (it grows).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.probe import SHORT, ServiceProcess, fill, sha256_tree, tiny_disk

pytestmark = pytest.mark.timeout(240)
DISK = "8m"
MEDIUM = {**SHORT, "overrides": {"duration": 10.0}}  # about 520 kB of result files
ROOM = 300 * 1024  # left free once the disk is filled: less than MEDIUM writes


@pytest.fixture()
def disk(tmp_path: Path) -> Iterator[Path]:
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    mount_point = tmp_path / "disk"
    mount_point.mkdir()
    with tiny_disk(mount_point, DISK) as refused:
        if refused:
            pytest.skip(f"mounting a tmpfs was refused: {refused}")
        yield mount_point


def test_a_full_data_disk_fails_the_job_in_words_and_keeps_the_rest(disk, tmp_path):
    data = disk / "data"
    database = f"sqlite:///{tmp_path / 'jobs.db'}"
    with ServiceProcess(data, workers=1, extra=["--database-url", database], log_path=tmp_path / "serve.log") as server:
        earlier = server.submit(SHORT)
        medium = server.submit(MEDIUM)
        for job in (earlier, medium):
            assert server.wait_ended(job["id"], 120)["status"] == "succeeded"
        kept = sha256_tree(data / "jobs" / earlier["id"])
        record = server.job(earlier["id"])

        fill(disk, ROOM)
        victim = server.submit(MEDIUM)
        failed = server.wait_ended(victim["id"], 120)
        assert failed["status"] == "failed", failed
        assert failed["reason"].startswith("the data disk is full"), failed["reason"]
        assert str(data.resolve()) in failed["reason"] and "Errno 28" in failed["reason"], failed["reason"]

        assert server.http.get("/api/health").json()["status"] == "ok"
        assert server.http.get("/api/jobs").status_code == 200, "the server keeps answering"
        assert sha256_tree(data / "jobs" / earlier["id"]) == kept, "earlier results changed"
        assert server.job(earlier["id"])["metrics"] == record["metrics"]
        assert server.http.get(f"/api/jobs/{earlier['id']}/timeseries").status_code == 200
        assert server.http.get(f"/api/jobs/{victim['id']}/timeseries").status_code == 404
        assert not list((data / "jobs").glob("*.partial")), "a half-written result was left"

        assert server.http.delete(f"/api/jobs/{medium['id']}").status_code == 204, "DELETE frees space"
        again = server.http.post(f"/api/jobs/{victim['id']}/rerun")
        assert again.status_code == 202, again.text
        rerun = server.wait_ended(again.json()["id"], 120)
        assert rerun["status"] == "succeeded", f"jobs run again once space is freed: {rerun}"
        assert sha256_tree(data / "jobs" / earlier["id"]) == kept


def test_a_database_on_the_full_disk_refuses_in_words_and_recovers(disk, tmp_path):
    """The default layout, the database in the data dir: when it cannot be written, a submission is
    answered 507 in the same words (not a bare 500); reads still answer; freeing space ends it."""
    data = disk / "data"
    with ServiceProcess(data, workers=1, log_path=tmp_path / "serve.log") as server:
        earlier = server.submit(SHORT)
        assert server.wait_ended(earlier["id"], 120)["status"] == "succeeded"
        filler = fill(disk, 0)
        refused = server.http.post("/api/jobs", json=SHORT)
        assert refused.status_code == 507, refused.text
        assert refused.json()["detail"].startswith("the data disk is full: the database could not be written")
        assert str(data.resolve()) in refused.json()["detail"]
        assert server.http.get("/api/health").json()["status"] == "ok"
        assert server.job(earlier["id"])["status"] == "succeeded", "reads still answer"

        filler.unlink()
        assert server.wait_ended(server.submit(SHORT)["id"], 120)["status"] == "succeeded"
