"""``GET /scene?token=<token>``: the link that opens the 3D scene on a server with an API token.

The 3D scene (viser, its own port) checks the token in the ``uuv_token`` cookie when a browser's
websocket opens (app/scene/server.py); a browser cannot put a page's ``?token=`` into viser's
websocket URL, so this route, behind the API's own guard (app/api/security.py, which takes the token
as a query parameter on this path), keeps it in that cookie and redirects to the scene. Cookies
belong to a host, not to a port, so the scene's port receives it. ``?job=`` and ``?comparison=``
are passed on.
"""

from __future__ import annotations

from urllib.parse import quote, urlencode

from fastapi import APIRouter, Request
from fastapi.responses import RedirectResponse

from app.api.errors import not_found
from app.api.security import SCENE_DOOR
from app.scene.token import TOKEN_COOKIE, token_matches

router = APIRouter(tags=["scene"])


@router.get(SCENE_DOOR, include_in_schema=False)
async def open_scene(
    request: Request, token: str | None = None, job: str | None = None, comparison: str | None = None
) -> RedirectResponse:
    """Redirect to the 3D scene on this host, a right ``token`` kept in the cookie (the guard let in no wrong one alone)."""
    scene = request.app.state.scene
    if scene is None:
        raise not_found("the 3D scene is not running (the server was started with --no-scene)")
    host = request.url.hostname or "127.0.0.1"
    if ":" in host:
        host = f"[{host}]"  # an IPv6 literal
    query = urlencode({k: v for k, v in (("job", job), ("comparison", comparison)) if v})
    target = f"{request.url.scheme}://{host}:{scene.bound_port}/" + (f"?{query}" if query else "")
    response = RedirectResponse(target, status_code=303)
    expected = request.app.state.settings.api_token
    if token is not None and expected is not None and token_matches([token], expected.encode()):
        # readable by the dashboard's script too (web/js/api.js keeps the same cookie); SameSite=Strict:
        # no other site's page sends it, to the API or to the scene
        response.set_cookie(TOKEN_COOKIE, quote(token, safe=""), path="/", samesite="strict")
    return response
