"""The 3D scene and the API token: the scene's own calls carry it, and with a token set the scene's
websocket admits a handshake only with the token in its cookie (closed with 4401 otherwise)."""

import httpx
import pytest
import viser
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect
from websockets.typing import Subprotocol

from app.scene.client import HttpJobService
from app.scene.server import SceneServer
from app.scene.token import TOKEN_COOKIE, WS_UNAUTHORIZED
from tests.probe import free_port, wait_until

pytestmark = pytest.mark.timeout(60)
TOKEN = "t0k3n-for-the-scene"


def test_http_job_service_sends_the_token():
    seen = []

    def handler(request: httpx.Request) -> httpx.Response:
        seen.append(request.headers.get("authorization"))
        return httpx.Response(200, json={"data": [{"name": "case2"}]})

    service = HttpJobService("http://127.0.0.1:1", token="t0k3n-for-the-scene", transport=httpx.MockTransport(handler))
    assert service.presets() == ["case2"]
    anonymous = HttpJobService("http://127.0.0.1:1", transport=httpx.MockTransport(handler))
    assert anonymous.presets() == ["case2"]
    assert seen == ["Bearer t0k3n-for-the-scene", None]


@pytest.fixture()
def scene():
    """A scene server with a token; its job service points nowhere (no session is built here)."""
    server = SceneServer("http://127.0.0.1:1", port=free_port(), api_token=TOKEN)
    server.start()
    yield server
    server.stop()


def handshake(scene: SceneServer, cookie: str | None):
    headers = {"Cookie": cookie} if cookie is not None else None
    return connect(
        f"ws://127.0.0.1:{scene.bound_port}",
        subprotocols=[Subprotocol(f"viser-v{viser.__version__}")],
        additional_headers=headers,
        open_timeout=10,
    )


@pytest.mark.parametrize(
    "cookie",
    [None, f"{TOKEN_COOKIE}=wrong-token-12345", f"{TOKEN_COOKIE}={TOKEN}x", f"other={TOKEN}", ""],
)
def test_a_handshake_without_the_token_is_closed_before_any_message(scene, cookie):
    with handshake(scene, cookie) as ws, pytest.raises(ConnectionClosed) as closed:
        ws.recv(timeout=10)
    assert closed.value.rcvd is not None and closed.value.rcvd.code == WS_UNAUTHORIZED, closed.value
    assert "API token" in closed.value.rcvd.reason
    assert scene.admitted == set() and scene.sessions == {}


def test_a_handshake_with_the_token_in_its_cookie_is_served(scene):
    with handshake(scene, f"theme=dark; {TOKEN_COOKIE}={TOKEN}") as ws:
        assert ws.recv(timeout=10), "the scene sends its state to an admitted client"
        assert len(scene.admitted) == 1
    wait_until(lambda: not scene.admitted, 10, "the server to forget the closed client")
