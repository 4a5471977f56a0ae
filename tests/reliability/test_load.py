"""Load on loopback, bounded: a burst of 200 submissions (accepted or 429, none lost) and 50 websocket
clients on running jobs."""

from __future__ import annotations

import asyncio
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

from tests.probe import SHORT, ServiceProcess, follow

pytestmark = [pytest.mark.timeout(150), pytest.mark.slow]
ON_BOTH_DATABASES = True  # what is stored: on SQLite and on PostgreSQL (tests/conftest.py)
TINY = {**SHORT, "overrides": {"duration": 0.2}}


def burst(server: ServiceProcess, n: int) -> list[httpx.Response]:
    with httpx.Client(base_url=server.base, timeout=60) as http, ThreadPoolExecutor(16) as pool:
        return list(pool.map(lambda _: http.post("/api/jobs", json=TINY), range(n)))


def test_burst_of_200_submissions(tmp_path, database_url):
    extra = ["--max-queue", "40", *(["--database-url", database_url] if database_url else [])]
    with ServiceProcess(tmp_path / "data", workers=2, extra=extra) as server:
        answers = burst(server, 200)
        codes = [a.status_code for a in answers]
        accepted = [a.json()["id"] for a in answers if a.status_code == 202]
        refused = [a for a in answers if a.status_code == 429]
        assert len(accepted) + len(refused) == 200, f"answers other than 202/429: {sorted(set(codes))}"
        assert 40 <= len(accepted) < 200 and refused, (len(accepted), len(refused))
        for answer in refused:
            assert "queue is full" in answer.json()["detail"] and int(answer.headers["retry-after"]) > 0
        assert len(set(accepted)) == len(accepted)
        for job_id in accepted:
            assert server.http.get(f"/api/jobs/{job_id}").status_code == 200, f"accepted job {job_id} lost"
        listed = server.http.get("/api/jobs", params={"limit": 500}).json()
        assert listed["count"] == len(accepted) and {j["id"] for j in listed["data"]} == set(accepted)
        for job_id in accepted:  # bound the test: what has not run yet is cancelled
            server.http.post(f"/api/jobs/{job_id}/cancel")
        assert server.http.get("/api/health").json()["status"] == "ok"


def test_per_client_limit(tmp_path):
    with ServiceProcess(tmp_path / "data", workers=1, extra=["--max-jobs-per-client", "3"]) as server:
        first = [server.submit({**SHORT, "overrides": {"duration": 20.0}, "pace": 5.0}) for _ in range(3)]
        fourth = server.http.post("/api/jobs", json=SHORT)
        assert fourth.status_code == 429 and "client 127.0.0.1 has 3 jobs" in fourth.json()["detail"], fourth.text
        assert fourth.headers["retry-after"].isdigit()
        sweep = server.http.post(
            "/api/sweeps",
            json={"preset": "case2", "mode": "grid", "parameters": [{"field": "pmpc.Np", "values": [10, 20]}]},
        )
        assert sweep.status_code == 429
        server.http.post(f"/api/jobs/{first[-1]['id']}/cancel")
        assert server.http.post("/api/jobs", json=SHORT).status_code == 202, "room again once one ended"
        for job in first:
            server.http.post(f"/api/jobs/{job['id']}/cancel")


def test_50_websocket_clients(service: ServiceProcess):
    jobs = [service.submit({**SHORT, "overrides": {"duration": 15.0}, "pace": 5.0}) for _ in range(2)]  # >= 3 s each
    for job in jobs:
        service.wait_progress(job["id"])
    urls = [f"{service.ws_base}/ws/jobs/{jobs[i % 2]['id']}?rate=10&replay=50" for i in range(50)]

    async def all_clients() -> list[tuple[int, dict]]:
        return await asyncio.gather(*(follow(url) for url in urls))

    results = asyncio.run(all_clients())
    assert len(results) == 50
    for frames, final in results:
        assert final["status"] == "succeeded" and frames > 0, (frames, final)
    assert service.http.get("/api/health").json()["status"] == "ok"
