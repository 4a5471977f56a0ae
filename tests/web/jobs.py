"""Opening a finished job's page in the browser tests (tests/web)."""

from __future__ import annotations

import httpx


def opened(app, page, overrides: dict) -> tuple[dict, dict]:
    """A finished job of case2 with ``overrides`` on its page: (its metrics, its stored columns)."""
    body = {"preset": "case2", "overrides": overrides, "figures": False}
    job = httpx.post(app.base + "/api/jobs", json=body, timeout=10).json()
    page.goto(app.base + f"/#/jobs/{job['id']}")
    page.locator("#smoothness").wait_for(timeout=240_000)
    page.wait_for_timeout(1500)  # the charts redraw on the next animation frames
    metrics = app.get(f"/api/jobs/{job['id']}")["metrics"]
    columns = app.get(f"/api/jobs/{job['id']}/timeseries?format=json")["data"]
    return metrics, columns
