"""Security: loopback by default, the API token (HTTP and websockets), --insecure, CORS and origins."""

from __future__ import annotations

import argparse
import json
from collections.abc import Iterator

import psutil
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from app.api import cli
from app.api.settings import Settings
from tests.probe import SHORT, ServiceProcess

pytestmark = pytest.mark.timeout(120)
TOKEN = "s3cret-token-for-tests-0123456789"
ALLOWED = "http://localhost:5173"
EVIL = "http://evil.example"


@pytest.fixture(scope="module")
def guarded(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServiceProcess]:
    """A server with an API token (from UUV_API_TOKEN) and one extra allowed origin."""
    server = ServiceProcess(
        tmp_path_factory.mktemp("guarded") / "data", workers=1, token=TOKEN, extra=["--cors-origin", ALLOWED]
    )
    with server:
        yield server


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    cli.add_serve_arguments(parser)
    return parser.parse_args(argv)


def test_binds_loopback_by_default(guarded):
    assert cli.settings_from_args(parse()).host == "127.0.0.1"
    listening = [
        c.laddr for c in psutil.Process(guarded.process.pid).net_connections("inet") if c.status == psutil.CONN_LISTEN
    ]
    assert listening and all(addr.ip == "127.0.0.1" for addr in listening), listening


def test_other_interfaces_need_a_token_or_insecure(monkeypatch, capsys):
    monkeypatch.delenv("UUV_API_TOKEN", raising=False)
    calls = []
    monkeypatch.setattr("uvicorn.run", lambda app, **kw: calls.append(kw))  # never actually bind 0.0.0.0
    assert cli.serve_command(parse("--host", "0.0.0.0", "--no-scene")) == 2
    assert "--api-token" in capsys.readouterr().err and not calls
    with pytest.raises(ValueError, match="--insecure"):
        Settings(host="127.0.0.1", scene=True, scene_host="0.0.0.0")

    assert cli.serve_command(parse("--host", "0.0.0.0", "--no-scene", "--insecure")) == 0
    assert "WARNING" in capsys.readouterr().err and calls[-1]["host"] == "0.0.0.0"
    assert cli.serve_command(parse("--host", "0.0.0.0", "--no-scene", "--api-token", TOKEN)) == 0
    monkeypatch.setenv("UUV_API_TOKEN", TOKEN)
    assert cli.settings_from_args(parse("--host", "10.1.2.3")).api_token == TOKEN
    with pytest.raises(ValueError, match="at least 12"):
        Settings(api_token="short")


def test_token_on_http(guarded):
    bare = guarded.http.get("/api/jobs", headers={"Authorization": ""})
    assert bare.status_code == 401 and "API token" in bare.json()["detail"]
    assert bare.headers["www-authenticate"] == "Bearer"
    for header in (f"Bearer {TOKEN}x", "Bearer", f"Basic {TOKEN}", TOKEN, f"Bearer {TOKEN[:-1]}"):
        assert guarded.http.get("/api/jobs", headers={"Authorization": header}).status_code == 401, header
    assert guarded.http.get("/api/jobs", params={"token": TOKEN}, headers={"Authorization": ""}).status_code == 401, (
        "query tokens are for websockets"
    )
    for path in ("/api/presets", "/api/jobs/0123456789abcdef0123456789abcdef", "/api/scene"):
        assert guarded.http.get(path, headers={"Authorization": ""}).status_code == 401, path
    post = guarded.http.post("/api/jobs", json=SHORT, headers={"Authorization": ""})
    assert post.status_code == 401
    assert guarded.http.get("/api/health", headers={"Authorization": ""}).status_code == 200, "health stays open"
    assert guarded.http.get("/api/jobs").status_code == 200


def ws_outcome(url: str, headers: dict[str, str] | None = None) -> tuple[int | None, str, list[dict]]:
    messages = []
    with connect(url, open_timeout=10, additional_headers=headers or {}) as ws:
        try:
            while True:
                messages.append(json.loads(ws.recv(timeout=30)))
        except ConnectionClosed as closed:
            code = closed.rcvd.code if closed.rcvd else None
            return code, closed.rcvd.reason if closed.rcvd else "", messages


def test_token_on_websockets(guarded):
    job = guarded.submit(SHORT)
    assert guarded.wait_ended(job["id"])["status"] == "succeeded"
    url = f"{guarded.ws_base}/ws/jobs/{job['id']}?replay=5"
    code, reason, messages = ws_outcome(url)
    assert code == 4401 and "API token" in reason and not messages, (code, reason)
    assert ws_outcome(f"{url}&token=wrong-{TOKEN}")[0] == 4401
    for outcome in (ws_outcome(f"{url}&token={TOKEN}"), ws_outcome(url, {"Authorization": f"Bearer {TOKEN}"})):
        code, _, messages = outcome
        assert code == 1000 and messages[-1]["type"] == "final", outcome


def test_cors_and_origins(guarded):
    own = f"http://127.0.0.1:{guarded.port}"
    evil = guarded.http.get("/api/presets", headers={"Origin": EVIL})
    assert evil.status_code == 200 and "access-control-allow-origin" not in evil.headers
    preflight = guarded.http.options("/api/jobs", headers={"Origin": EVIL, "Access-Control-Request-Method": "POST"})
    assert preflight.status_code == 400 and "access-control-allow-origin" not in preflight.headers
    forged = guarded.http.post("/api/jobs", json=SHORT, headers={"Origin": EVIL})
    assert forged.status_code == 403 and "not allowed" in forged.json()["detail"]
    allowed = guarded.http.options(
        "/api/jobs",
        headers={
            "Origin": ALLOWED,
            "Access-Control-Request-Method": "POST",
            "Access-Control-Request-Headers": "authorization",
        },
    )
    assert allowed.status_code == 200 and allowed.headers["access-control-allow-origin"] == ALLOWED
    assert guarded.http.get("/api/jobs", headers={"Origin": ALLOWED}).headers["access-control-allow-origin"] == ALLOWED
    same = guarded.http.post("/api/jobs", json=SHORT, headers={"Origin": own})
    assert same.status_code == 202, same.text
    guarded.http.post(f"/api/jobs/{same.json()['id']}/cancel")
    code, reason, _ = ws_outcome(f"{guarded.ws_base}/ws/jobs/{same.json()['id']}?token={TOKEN}", {"Origin": EVIL})
    assert code == 4403 and "not allowed" in reason, (code, reason)


def test_dashboard_token_cookie(guarded):
    """The dashboard's same-site cookie carries the token to HTTP routes and websockets alike."""
    assert (
        guarded.http.get("/api/jobs", headers={"Authorization": "", "Cookie": f"uuv_token={TOKEN}"}).status_code == 200
    )
    for cookie in (f"uuv_token={TOKEN}x", "uuv_token=", "other=1", 'uuv_token="broken'):
        assert guarded.http.get("/api/jobs", headers={"Authorization": "", "Cookie": cookie}).status_code == 401, cookie
    job = guarded.submit(SHORT)
    assert guarded.wait_ended(job["id"])["status"] == "succeeded"
    code, _, messages = ws_outcome(f"{guarded.ws_base}/ws/jobs/{job['id']}?replay=5", {"Cookie": f"uuv_token={TOKEN}"})
    assert code == 1000 and messages[-1]["type"] == "final"
