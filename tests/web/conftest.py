"""The real app (uvicorn, lifespan, workers, 3D scene) on free 127.0.0.1 ports, and Debian's chromium
driven by Playwright (never a downloaded browser)."""

from __future__ import annotations

import os
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from app.api.probe import free_port, uuv_command

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def _missing(what: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"{what} is missing; `make test` installs it")
    pytest.skip(f"{what} is missing (make test installs it)")


@dataclass(frozen=True)
class App:
    base: str
    scene: str

    def get(self, path: str, **kwargs: Any) -> Any:
        response = httpx.get(self.base + path, timeout=10, **kwargs)
        response.raise_for_status()
        return response.json()


@pytest.fixture(scope="session")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[App]:
    """``uuv serve`` in a subprocess: the API and the scene, each on a free loopback port."""
    port, scene_port = free_port(), free_port()
    log_dir = Path(os.environ.get("UUV_SCREENSHOTS") or tmp_path_factory.mktemp("server"))
    log_dir.mkdir(parents=True, exist_ok=True)
    log = (log_dir / "server.log").open("w")
    server = subprocess.Popen(
        [
            *uuv_command(),
            "serve",
            "--port",
            str(port),
            "--scene-port",
            str(scene_port),
            "--data-dir",
            str(tmp_path_factory.mktemp("data")),
            "--workers",
            "2",
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    app = App(f"http://127.0.0.1:{port}", f"http://127.0.0.1:{scene_port}")
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                if (
                    httpx.get(app.base + "/api/health", timeout=1).status_code == 200
                    and httpx.get(app.scene, timeout=1).status_code == 200
                ):
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline or server.poll() is not None:
                raise AssertionError(f"the server did not come up (see {log.name})")
            time.sleep(0.2)
        yield app
    finally:
        server.terminate()
        try:
            server.wait(20)
        except subprocess.TimeoutExpired:
            server.kill()
        log.close()


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("playwright (pip)")
    if not CHROMIUM.exists():
        _missing("chromium (Debian package)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture()
def page(browser: Any) -> Iterator[Any]:
    context = browser.new_context(viewport={"width": 1440, "height": 900})
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.errors = errors
    yield page
    context.close()


@pytest.fixture(scope="session")
def shots(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Where screenshots go: $UUV_SCREENSHOTS if set (to look at them), else a temporary dir."""
    target = os.environ.get("UUV_SCREENSHOTS")
    path = Path(target) if target else tmp_path_factory.mktemp("screenshots")
    path.mkdir(parents=True, exist_ok=True)
    return path


def assert_not_blank(path: Path, min_std: float = 12.0) -> None:
    """The screenshot has content: its pixel values vary (a blank page has std close to 0)."""
    from PIL import Image

    pixels = np.asarray(Image.open(path).convert("L"), dtype=np.float64)
    assert pixels.std() > min_std, f"{path.name} looks blank: pixel std {pixels.std():.1f} <= {min_std}"
    assert len(np.unique(pixels)) > 32, f"{path.name} has only {len(np.unique(pixels))} grey levels"
