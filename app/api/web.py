"""The browser dashboard: the static files of ``web/`` at ``/``, plotly.js from the plotly wheel, the
API docs (Swagger UI 5 from the fastapi-offline wheel: no CDN), and where the 3D scene listens (so
the dashboard can link a job to it)."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, FastAPI, Request
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse
from fastapi.staticfiles import StaticFiles

from app.api.errors import not_found
from app.api.schemas import ScenePublic

WEB_DIR = Path(__file__).resolve().parents[2] / "web"
DOCS_ASSETS = "/vendor/swagger-ui"
router = APIRouter()  # no tag of its own: /api/scene is listed once, under "scene"


def plotly_js() -> Path | None:
    """``plotly.min.js`` as shipped inside the plotly wheel (no CDN), or None if plotly is missing."""
    try:
        import plotly
    except ImportError:
        return None
    path = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    return path if path.exists() else None


@router.get("/vendor/plotly.min.js", response_class=FileResponse, include_in_schema=False)
async def read_plotly() -> FileResponse:
    path = plotly_js()
    if path is None:
        raise not_found("plotly is not installed (pip install plotly)")
    return FileResponse(path, media_type="text/javascript", headers={"Cache-Control": "max-age=86400"})


def swagger_ui_dir() -> Path | None:
    """Swagger UI's files (5.x, which reads our OpenAPI 3.1) as shipped inside the fastapi-offline
    wheel, or None if it is missing."""
    try:
        import fastapi_offline
    except ImportError:
        return None
    path = Path(fastapi_offline.__file__).parent / "static"
    return path if (path / "swagger-ui-bundle.js").exists() else None


@router.get("/docs", response_class=HTMLResponse, include_in_schema=False)
async def read_docs(request: Request) -> HTMLResponse:
    """Swagger UI over ``/openapi.json``, every asset from this server."""
    if swagger_ui_dir() is None:
        raise not_found("fastapi-offline is not installed (pip install fastapi-offline)")
    return get_swagger_ui_html(
        openapi_url=request.app.openapi_url,
        title=f"{request.app.title}: API docs",
        swagger_js_url=f"{DOCS_ASSETS}/swagger-ui-bundle.js",
        swagger_css_url=f"{DOCS_ASSETS}/swagger-ui.css",
        swagger_favicon_url="/favicon.ico",
        swagger_ui_parameters={"validatorUrl": None},  # no badge from validator.swagger.io
    )


@router.get("/api/scene", response_model=ScenePublic, tags=["scene"])
async def read_scene(request: Request) -> ScenePublic:
    """Whether the 3D scene runs, and on which port (open ``http://<host>:<port>/?job=<id>``)."""
    scene = request.app.state.scene
    port = scene.bound_port if scene is not None else request.app.state.settings.scene_port
    return ScenePublic(enabled=scene is not None, port=port)


def mount_web(app: FastAPI) -> None:
    """Serve the dashboard at ``/`` (after the API routes, which keep precedence)."""
    app.include_router(router)
    docs = swagger_ui_dir()
    if docs is not None:
        app.mount(DOCS_ASSETS, StaticFiles(directory=docs), name="swagger-ui")
    if WEB_DIR.is_dir():
        app.mount("/", StaticFiles(directory=WEB_DIR, html=True), name="web")
