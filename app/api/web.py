"""The browser dashboard: the static files of ``web/`` at ``/``, plotly.js from the plotly wheel, and
where the 3D scene listens (so the dashboard can link a job to it)."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, FastAPI, Request
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

from app.api.errors import not_found
from app.api.schemas import ScenePublic
from app.report.compare import PAPER_CASE1

WEB_DIR = Path(__file__).resolve().parents[2] / "web"
router = APIRouter(tags=["web"])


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


@router.get("/api/scene", response_model=ScenePublic, tags=["scene"])
async def read_scene(request: Request) -> ScenePublic:
    """Whether the 3D scene runs, and on which port (open ``http://<host>:<port>/?job=<id>``)."""
    settings = request.app.state.settings
    return ScenePublic(enabled=request.app.state.scene is not None, port=settings.scene_port)


@router.get("/api/paper", response_model=dict[str, dict[str, float]], tags=["web"])
async def read_paper() -> dict[str, dict[str, float]]:
    """The paper's Case 1 headline numbers, for tables beside ours."""
    return PAPER_CASE1


def mount_web(app: FastAPI) -> None:
    """Serve the dashboard at ``/`` (after the API routes, which keep precedence)."""
    app.include_router(router)
    if WEB_DIR.is_dir():
        app.mount("/", StaticFiles(directory=WEB_DIR, html=True), name="web")
