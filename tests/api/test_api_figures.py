"""Figures off the critical path: a job succeeds once its results are stored, its figures follow."""

from __future__ import annotations

from pathlib import Path

from app.api.worker import JobSpec, run_and_write
from app.config.loader import config_to_dict, load_config
from app.report import figures, render
from tests.probe import wait_until
from tests.support import submit, wait_ended


def test_a_succeeded_jobs_figures_appear_later(client):
    job = submit(client, {"preset": "case2", "overrides": {"duration": 0.3}, "figures": True})
    assert wait_ended(client, job["id"], timeout=90)["status"] == "succeeded"
    url = f"/api/jobs/{job['id']}/figures"
    # a hang detector, not a speed limit: the 11 figures took 30 s to come on a loaded 2-core AMD EPYC
    listed = wait_until(lambda: (f := client.get(url).json())["count"] == len(figures.FIGURES) and f, 180, "figures")
    assert sorted(listed["data"]) == sorted(figures.FIGURES)
    png = client.get(f"{url}/{listed['data'][0]}.png")
    assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_figure_that_fails_to_render_changes_nothing_else(tmp_path: Path, monkeypatch):
    def broken(result):
        raise RuntimeError("cannot draw")

    monkeypatch.setitem(figures.FIGURES, "weights", broken)
    out = tmp_path / "job"
    config = config_to_dict(load_config("case2", {"duration": 0.2}))
    spec = JobSpec("j1", config, str(out), figures=True, frame_hz=1.0)
    outcome = run_and_write(spec, send=lambda message: None, cancelled=lambda: False)
    assert outcome["status"] == "succeeded", outcome
    assert (out / "metrics.json").is_file(), "the results are stored before any figure"
    render._BACKGROUND.submit(lambda: None).result(timeout=120)  # the figures queued before it are done
    drawn = {p.stem for p in (out / "figures").glob("*.png")}
    assert drawn == set(figures.FIGURES) - {"weights"}, drawn
