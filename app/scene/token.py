"""The API token as a browser keeps it: the ``uuv_token`` cookie, checked by the API's guard
(app/api/security.py) and by the 3D scene at its websocket handshake (app/scene/server.py).

Here, below both, so that the scene needs nothing of the API; only the standard library.
"""

from __future__ import annotations

import contextlib
import hmac
from http.cookies import CookieError, SimpleCookie
from urllib.parse import unquote

TOKEN_COOKIE = "uuv_token"  # the browser's copy of the API token (web/js/api.js, app/api/scene_door.py)
WS_UNAUTHORIZED = 4401  # websocket close code: missing or wrong API token


def cookie_token(cookie_header: str) -> str | None:
    """The API token kept in the :data:`TOKEN_COOKIE` of a ``Cookie`` header, or None."""
    cookie = SimpleCookie()
    with contextlib.suppress(CookieError):
        cookie.load(cookie_header)
    return unquote(cookie[TOKEN_COOKIE].value) if TOKEN_COOKIE in cookie else None


def token_matches(candidates: list[str], token: bytes) -> bool:
    """Whether any candidate is ``token``; every one is compared in constant time (hmac.compare_digest)."""
    matches = [hmac.compare_digest(c.encode("utf-8", "replace"), token) for c in candidates]
    return any(matches)


def cookie_token_matches(cookie_header: str, token: str) -> bool:
    """Whether the ``Cookie`` header carries ``token`` (the 3D scene's check of its websocket handshake)."""
    presented = cookie_token(cookie_header)
    return presented is not None and token_matches([presented], token.encode())
