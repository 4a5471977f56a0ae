"""Bad input against a real server: each a clear 4xx with a readable detail (or a websocket close code
with a reason), and the server healthy afterwards."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from tests.probe import SHORT, ServiceProcess

pytestmark = pytest.mark.timeout(120)
UNKNOWN = "0123456789abcdef0123456789abcdef"


def post_raw(service: ServiceProcess, path: str, text: str):
    return service.http.post(path, content=text.encode(), headers={"content-type": "application/json"})


def message(response) -> str:
    """The readable part of an error body; fails unless it is JSON with a non-empty detail."""
    body = response.json()
    detail = body["detail"]
    text = detail if isinstance(detail, str) else "; ".join(f"{e['loc']}: {e['msg']}" for e in detail)
    assert text.strip(), f"empty detail in {body}"
    return text


@pytest.fixture(scope="module")
def ended_job(service: ServiceProcess) -> str:
    job = service.submit(SHORT)
    assert service.wait_ended(job["id"])["status"] == "succeeded"
    return job["id"]


@pytest.mark.parametrize(
    ("body", "status", "words"),
    [
        ('{"preset": "case2", "overrides": {"pmpc.P1": NaN}}', 422, "finite"),
        ('{"preset": "case2", "overrides": {"duration": Infinity}}', 422, "finite"),
        ('{"preset": "case2", "overrides": {"T": -Infinity}}', 422, "finite"),
        ('{"config": {"duration": NaN}}', 422, "finite"),
        ('{"preset": "case2", "overrides": {"duration": 1e400}}', 422, "finite"),
        ('{"preset": "case2", "overrides": {"duration": 1e308}}', 422, "less than or equal to 600"),
        (
            '{"preset": "case2", "overrides": {"pmpc.Np": 1000000000000000000000000000000000000}}',
            422,
            "less than or equal to 200",
        ),
        ('{"preset": "case2", "overrides": {"T": -0.01}}', 422, "greater than or equal"),
        ('{"preset": "case2", "overrides": {"duration": -5}}', 422, "greater than 0"),
        ('{"preset": "case2", "overrides": {"pmpc.Np": 5, "pmpc.Nc": 10}}', 422, "Nc (10) must not exceed Np (5)"),
        ('{"preset": "case2", "colour": "red"}', 422, "Extra inputs"),
        ('{"preset": "case2", "overrides": {"pmpc.Nq": 3}}', 422, "unknown field"),
        ('{"preset": "case2", "overrides": {"pmpc.Np": "many"}}', 422, "integer"),
        ('{"preset": "case2", "figures": "yes please"}', 422, "boolean"),
        ('{"preset": 5}', 422, "string"),
        ("[1, 2]", 422, "dictionary"),
        ("{preset: case2", 422, "JSON"),
        ('{"preset": "case9"}', 422, "unknown preset"),
    ],
)
def test_bad_job_bodies(service, body, status, words):
    answer = post_raw(service, "/api/jobs", body)
    assert answer.status_code == status, f"{body}: {answer.status_code} {answer.text}"
    assert words in message(answer), f"{body}: {answer.text}"


def test_sweep_and_comparison_limits(service):
    grid = {
        "preset": "case2",
        "mode": "grid",
        "parameters": [
            {"field": "pmpc.Np", "values": list(range(10, 30))},
            {"field": "fttsmc.k1", "values": [0.01 * i for i in range(1, 52)]},
        ],
    }
    too_big = service.http.post("/api/sweeps", json=grid)
    assert too_big.status_code == 422 and "the limit is 1000" in message(too_big), too_big.text
    monte_carlo = {
        "preset": "case2",
        "mode": "monte_carlo",
        "samples": 10_000,
        "parameters": [{"field": "fttsmc.k1", "low": 0.1, "high": 1.0}],
    }
    assert service.http.post("/api/sweeps", json=monte_carlo).status_code == 422
    controllers = {"preset": "case2", "controllers": [f"c{i}" for i in range(9)]}
    assert service.http.post("/api/comparisons", json=controllers).status_code == 422


def test_enormous_bodies_are_413(service):
    huge = '{"preset": "case2", "solver": "' + "x" * (2 << 20) + '"}'
    declared = post_raw(service, "/api/jobs", huge)
    assert declared.status_code == 413 and "too large" in message(declared)

    def chunks():
        yield b'{"preset": "case2", "solver": "'
        for _ in range(40):
            yield b"x" * 65536
        yield b'"}'

    streamed = service.http.post("/api/jobs", content=chunks(), headers={"content-type": "application/json"})
    assert streamed.status_code == 413 and "too large" in message(streamed)


def test_unknown_ids_are_404(service):
    for path in (
        f"/api/jobs/{UNKNOWN}",
        f"/api/jobs/{UNKNOWN}/metrics",
        f"/api/jobs/{UNKNOWN}/timeseries",
        f"/api/jobs/{UNKNOWN}/figures/path_3d.png",
        "/api/jobs/not-an-id",
        "/api/jobs/%00",
        f"/api/comparisons/{UNKNOWN}",
        f"/api/sweeps/{UNKNOWN}",
        "/api/presets/case9",
    ):
        answer = service.http.get(path)
        assert answer.status_code == 404, (path, answer.status_code)
        message(answer)
    for method in ("cancel", "rerun", "updates"):
        answer = service.http.post(f"/api/jobs/{UNKNOWN}/{method}", json={"overrides": {"fttsmc.k1": 1}})
        assert answer.status_code == 404, (method, answer.text)
    assert service.http.delete(f"/api/jobs/{UNKNOWN}").status_code == 404


def raw_get(service: ServiceProcess, target: str) -> tuple[int, bytes]:
    """GET ``target`` exactly as written (no client-side normalisation of ``..``); status and body."""
    with socket.create_connection(("127.0.0.1", service.port), timeout=10) as s:
        s.sendall(f"GET {target} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n".encode())
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    return int(head.split()[1]), body


def test_path_traversal_in_file_routes(service, ended_job):
    job_dir = service.data_dir / "jobs" / ended_job
    secret = service.data_dir.parent / "secret.png"
    secret.write_bytes(b"\x89PNG outside the data dir")
    (job_dir / "figures").mkdir(exist_ok=True)
    (job_dir / "figures" / "leak.png").symlink_to(secret)  # a link planted inside the job folder
    (job_dir / "figures" / "passwd.png").symlink_to(Path("/etc/passwd"))
    base = f"/api/jobs/{ended_job}/figures"
    targets = [
        f"{base}/..%2F..%2F..%2F..%2Fetc%2Fpasswd.png",
        f"{base}/..%2F..%2Fsecret.png",
        f"{base}/../../../../etc/passwd.png",
        f"{base}/%2e%2e%2f%2e%2e%2fsecret.png",
        f"{base}/..%5C..%5Csecret.png",
        f"{base}/path_3d%00.png",
        f"{base}/leak.png",
        f"{base}/passwd.png",
        f"/api/jobs/..%2F{ended_job}/figures/x.png",
        "/../../../etc/passwd",
        "/%2e%2e/%2e%2e/etc/passwd",
    ]
    for target in targets:
        status, body = raw_get(service, target)
        assert status in (400, 404), (target, status)
        assert b"PNG outside" not in body and b"root:" not in body, f"{target} leaked a file outside the data dir"
    listed = service.http.get(base).json()
    assert set(listed["data"]) <= {"leak", "passwd"}, listed  # named, but never served


def ws_close(url: str, send: str | bytes | None = None) -> tuple[int, str, list[dict]]:
    """Connect, optionally send one message, read until closed: the close code, reason and messages."""
    messages = []
    with connect(url, open_timeout=10, close_timeout=5) as ws:
        if send is not None:
            ws.send(send)
        try:
            while True:
                messages.append(json.loads(ws.recv(timeout=30)))
        except ConnectionClosed as closed:
            received = closed.rcvd
    assert received is not None, "the server dropped the connection without a close frame"
    return received.code, received.reason, messages


@pytest.mark.parametrize(
    ("payload", "code", "words"),
    [
        ("not json at all", 1008, "not JSON"),
        ('{"type": "subscribe"}', 1008, "only message accepted"),
        ("[1, 2, 3]", 1008, "only message accepted"),
        (b"\x00\x01binary", 1003, "binary"),
    ],
)
def test_malformed_websocket_messages(service, payload, code, words):
    long_job = service.submit({**SHORT, "overrides": {"duration": 20.0}})
    got_code, reason, _ = ws_close(f"{service.ws_base}/ws/jobs/{long_job['id']}?rate=5&replay=0", payload)
    assert got_code == code and words in reason, (got_code, reason)
    service.http.post(f"/api/jobs/{long_job['id']}/cancel")


def test_websocket_ping_unknown_job_and_bad_parameters(service, ended_job):
    code, _, messages = ws_close(f"{service.ws_base}/ws/jobs/{ended_job}?replay=3", '{"type": "ping"}')
    assert code == 1000 and messages[-1]["type"] == "final", (code, messages[-1:])
    code, reason, _ = ws_close(f"{service.ws_base}/ws/jobs/{UNKNOWN}")
    assert code == 4404 and UNKNOWN in reason, (code, reason)
    code, reason, _ = ws_close(f"{service.ws_base}/ws/jobs/{ended_job}?rate=-1")
    assert code == 1008 and reason, (code, reason)
    code, reason, _ = ws_close(f"{service.ws_base}/ws/jobs/{ended_job}?replay=lots")
    assert code == 1008 and reason, (code, reason)


def test_healthy_after_all_of_it(service):
    health = service.http.get("/api/health")
    assert health.status_code == 200 and health.json()["status"] == "ok"
    job = service.submit(SHORT)
    assert service.wait_ended(job["id"])["status"] == "succeeded", "a job still runs after the bad input"
