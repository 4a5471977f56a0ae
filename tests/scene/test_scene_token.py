"""The 3D scene talks to a token-protected service with the service's token."""

import httpx

from app.scene.client import HttpJobService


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
