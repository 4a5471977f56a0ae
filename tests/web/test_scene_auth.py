"""The 3D scene of a server with an API token, in Debian's chromium: a browser that never gave the
token gets no panel and can start no job (its websocket is closed at the handshake); the link
``/scene?token=<token>`` keeps the token in a cookie and opens the scene with its panel, whose Run
starts a job as before."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest

from tests.probe import ServiceProcess, wait_until
from tests.support import assert_not_blank

pytestmark = pytest.mark.timeout(240)
TOKEN = "scene-token-for-the-browser-test"
NO_PANEL_S = 8.0  # how long a refused browser is watched for a panel (the open scene shows it in 1-3 s)


@pytest.fixture(scope="module")
def guarded(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServiceProcess]:
    data = tmp_path_factory.mktemp("scene-auth") / "data"
    with ServiceProcess(data, workers=1, token=TOKEN, scene=True) as server:
        yield server


def job_ids(server: ServiceProcess) -> set[str]:
    return {j["id"] for j in server.http.get("/api/jobs", params={"limit": 500}).json()["data"]}


def test_without_the_token_no_panel_and_no_job(guarded, page, shots):
    before = job_ids(guarded)
    page.goto(guarded.scene_base + "/")
    page.wait_for_timeout(NO_PANEL_S * 1000)
    page.screenshot(path=shots / "scene-no-token.png", timeout=90_000)
    assert page.get_by_role("button", name="Run", exact=True).count() == 0, "a panel without the token"
    assert page.get_by_label("Duration (s)").count() == 0
    assert job_ids(guarded) == before, "a job started without the token"

    wrong = httpx.get(f"{guarded.base}/scene", params={"token": TOKEN + "x"}, follow_redirects=False)
    assert wrong.status_code == 401 and "API token" in wrong.json()["detail"]
    page.goto(f"{guarded.base}/scene?token=wrong-{TOKEN}")
    page.goto(guarded.scene_base + "/")
    page.wait_for_timeout(NO_PANEL_S * 1000)
    assert page.get_by_role("button", name="Run", exact=True).count() == 0, "a wrong token opened the panel"
    assert job_ids(guarded) == before


def test_with_the_token_link_the_panel_runs_a_job(guarded, page, shots):
    before = job_ids(guarded)
    page.goto(f"{guarded.base}/scene?token={TOKEN}")
    assert page.url.startswith(guarded.scene_base + "/"), f"not sent on to the scene: {page.url}"
    run = page.get_by_role("button", name="Run", exact=True)
    run.wait_for(timeout=30_000)
    page.wait_for_timeout(1500)
    page.screenshot(path=shots / "scene-with-token.png", timeout=90_000)  # software GL on a loaded machine
    assert_not_blank(shots / "scene-with-token.png")

    duration = page.get_by_label("Duration (s)")
    duration.fill("1")
    duration.press("Enter")
    page.wait_for_timeout(300)
    run.click()
    new = wait_until(lambda: job_ids(guarded) - before, 30, "the panel's job to show up")
    (job_id,) = new
    assert guarded.wait_ended(job_id, 120)["status"] == "succeeded"
    assert page.errors == [], page.errors
