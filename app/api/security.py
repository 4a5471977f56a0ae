"""Who may use the service: an API token on /api and /ws, and browsers only from allowed origins.

:class:`AccessGuard` is ASGI middleware, so it covers HTTP routes and websockets alike, before any
route runs:

- with a token configured, every ``/api`` and ``/ws`` path but the health route needs it: on HTTP as
  ``Authorization: Bearer <token>`` (401 otherwise), on a websocket as that header or as a ``token``
  query parameter (browsers cannot set headers on websockets; closed with 4401 otherwise); the
  dashboard keeps the token in a ``SameSite=Strict`` cookie (:data:`TOKEN_COOKIE`), so its images,
  downloads and websockets carry it too, and no other site's page can send it;
- a browser request from a foreign origin (an ``Origin`` header that is neither this server's own,
  as the ``Host`` header names it, nor one given with ``--cors-origin``) may read nothing (CORS) and
  change nothing: unsafe methods get 403 and websockets are closed with 4403. Without this, any web
  page open on this machine could submit jobs to a loopback server;
- the 3D scene's door, :data:`SCENE_DOOR` (``/scene?token=<token>``, app/api/scene_door.py), takes the
  token as a query parameter too: it is the link a person is given, and it puts the token into the
  cookie, which the 3D scene checks when its websocket opens (:func:`app.scene.token.cookie_token_matches`).
"""

from __future__ import annotations

import json
from urllib.parse import parse_qs

from starlette.types import ASGIApp, Receive, Scope, Send

from app.scene.token import WS_UNAUTHORIZED, cookie_token, token_matches

OPEN_PATHS = frozenset({"/api/health"})
SCENE_DOOR = "/scene"  # sets the token cookie from ?token= and sends the browser on to the 3D scene
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
WS_FORBIDDEN_ORIGIN = 4403  # websocket close code: a page of another origin
MAX_CLOSE_REASON = 123  # bytes a websocket close reason may hold (RFC 6455)


def protected(path: str) -> bool:
    """Whether ``path`` needs the API token when one is configured."""
    return path not in OPEN_PATHS and (path in ("/api", "/ws", SCENE_DOOR) or path.startswith(("/api/", "/ws/")))


class AccessGuard:
    """ASGI middleware enforcing the API token and the allowed browser origins."""

    def __init__(self, app: ASGIApp, token: str | None, origins: tuple[str, ...]) -> None:
        self.app = app
        self.token = token.encode() if token is not None else None
        self.origins = frozenset(origins)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        kind = scope["type"]
        if kind not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = {name.decode("latin-1").lower(): value.decode("latin-1") for name, value in scope["headers"]}
        if not self._origin_allowed(headers) and (kind == "websocket" or scope["method"] not in SAFE_METHODS):
            await self._refuse(
                kind,
                receive,
                send,
                403,
                WS_FORBIDDEN_ORIGIN,
                f"requests from origin {headers['origin']!r} are not allowed "
                "(start the server with --cors-origin to allow it)",
            )
            return
        if self.token is not None and protected(scope["path"]) and not self._authorized(scope, headers):
            await self._refuse(
                kind,
                receive,
                send,
                401,
                WS_UNAUTHORIZED,
                "missing or invalid API token: send 'Authorization: Bearer <token>'"
                + (" or ?token=<token>" if kind == "websocket" or scope["path"] == SCENE_DOOR else ""),
            )
            return
        await self.app(scope, receive, send)

    def _origin_allowed(self, headers: dict[str, str]) -> bool:
        origin = headers.get("origin")
        if origin is None:
            return True  # not a browser's cross-site request (curl, httpx, the 3D scene)
        host = headers.get("host", "")
        return origin in self.origins or origin in (f"http://{host}", f"https://{host}")

    def _authorized(self, scope: Scope, headers: dict[str, str]) -> bool:
        assert self.token is not None
        scheme, _, presented = headers.get("authorization", "").partition(" ")
        candidates = [presented.strip()] if scheme.lower() == "bearer" else []
        if scope["type"] == "websocket" or scope["path"] == SCENE_DOOR:
            candidates += parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token", [])
        from_cookie = cookie_token(headers.get("cookie", ""))
        if from_cookie is not None:
            candidates.append(from_cookie)
        return token_matches(candidates, self.token)

    @staticmethod
    async def _refuse(kind: str, receive: Receive, send: Send, status: int, ws_code: int, reason: str) -> None:
        if kind == "websocket":
            message = await receive()
            if message["type"] != "websocket.connect":
                return
            await send({"type": "websocket.accept"})  # accepted only to say why it is closed
            short = reason.encode()[:MAX_CLOSE_REASON].decode(errors="ignore")
            await send({"type": "websocket.close", "code": ws_code, "reason": short})
            return
        body = json.dumps({"detail": reason}).encode()
        headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
        if status == 401:
            headers.append((b"www-authenticate", b"Bearer"))
        await send({"type": "http.response.start", "status": status, "headers": headers})
        await send({"type": "http.response.body", "body": body})
