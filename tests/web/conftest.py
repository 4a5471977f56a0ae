"""The real app (uvicorn, lifespan, workers, 3D scene) on free 127.0.0.1 ports, and Debian's chromium
driven by Playwright (never a downloaded browser)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.probe import ServiceProcess
from tests.support import CHROMIUM, CHROMIUM_ARGS, missing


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
    log_dir = Path(os.environ.get("UUV_SCREENSHOTS") or tmp_path_factory.mktemp("server"))
    log_dir.mkdir(parents=True, exist_ok=True)
    data = tmp_path_factory.mktemp("data")
    with ServiceProcess(data, workers=2, scene=True, log_path=log_dir / "server.log") as server:
        yield App(server.base, server.scene_base)


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing("playwright (pip)")
    if not CHROMIUM.exists():
        missing("chromium (Debian package)")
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
