"""A small docking study through the service and through ``uuv study``: the same request and seed
give the same points, hence the same verdicts, success count and interval; the study's measures are
consistent with the jobs' own (each crossing's offset is the job's lateral miss)."""

from __future__ import annotations

import csv
import json
import math
import subprocess

import pytest

from app.command import uuv_command
from app.report.study import wilson_interval
from tests.probe import free_port
from tests.support import make_client, wait_until

pytestmark = pytest.mark.timeout(600)
SAMPLES, SEED = 6, 3
VARY = {"navigation.seed": (0, 1000), "dock.max_heading_error": (0.3, 1.6)}  # an integer field and a tolerance
OVERRIDES = {"navigation.kind": "acoustic"}


def test_study_through_the_service_and_the_cli_agree(tmp_path):
    body = {
        "preset": "case2",
        "mode": "monte_carlo",
        "parameters": [{"field": f, "low": lo, "high": hi} for f, (lo, hi) in VARY.items()],
        "samples": SAMPLES,
        "seed": SEED,
        "overrides": OVERRIDES,
    }
    with make_client(tmp_path / "data") as client:
        answer = client.post("/api/sweeps", json=body)
        assert answer.status_code == 202, answer.text
        sweep_id = answer.json()["id"]
        assert answer.json()["study"] is None, "no run has ended yet"
        path = f"/api/sweeps/{sweep_id}"
        sweep = wait_until(
            lambda: (s := client.get(path).json())["status"] == "done" and s, 400, "the study to end", poll=0.5
        )
        study = client.get(f"{path}/study").json()
        jobs = {row["job_id"]: client.get(f"/api/jobs/{row['job_id']}").json() for row in sweep["table"]["rows"]}

    assert all(job["status"] == "succeeded" for job in jobs.values()), [job["reason"] for job in jobs.values()]
    seeds = [row["values"]["navigation.seed"] for row in sweep["table"]["rows"]]
    assert all(isinstance(s, int) for s in seeds), f"an integer field is drawn as integers: {seeds}"
    verdicts = {i: job["metrics"]["docked"] for i, job in jobs.items()}
    docked = sum(verdicts.values())
    summary = sweep["study"]
    assert (summary["runs"], summary["docked"], summary["without_verdict"]) == (SAMPLES, docked, 0), summary
    assert (summary["wilson_low"], summary["wilson_high"]) == pytest.approx(wilson_interval(docked, SAMPLES))
    assert study["summary"] == summary and study["funnel_radius"] == 0.4 and study["untraced"] == 0

    crossed = {c["job_id"]: c for c in study["crossings"]}
    assert len(crossed) + study["never_crossed"] == SAMPLES
    for job_id, c in crossed.items():
        metrics = jobs[job_id]["metrics"]
        assert c["docked"] == metrics["docked"]
        miss = math.hypot(c["right_m"], c["down_m"])
        assert miss == pytest.approx(metrics["dock_miss_m"], rel=1e-9, abs=1e-12), "the offset is the lateral miss"

    band = study["envelope"]
    assert band["runs"][0] == SAMPLES and band["t"][-1] == pytest.approx(21.0, abs=0.02)
    assert all(lo <= mid <= hi for lo, mid, hi in zip(band["p5"], band["p50"], band["p95"]))
    finals = sorted(job["metrics"]["final_error_m"] for job in jobs.values())
    assert finals[0] * 0.999 <= band["p50"][-1] <= finals[-1] * 1.001, "the median at the end lies among the runs' ends"

    out = tmp_path / "cli"
    command = [*uuv_command(), "study", "case2", "--samples", str(SAMPLES), "--seed", str(SEED), "--out", str(out)]
    command += [arg for f, (lo, hi) in VARY.items() for arg in ("--vary", f"{f}={lo}:{hi}")]
    command += [arg for f, v in OVERRIDES.items() for arg in ("--set", f"{f}={v}")]
    done = subprocess.run(command, capture_output=True, text=True, timeout=500, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    with (out / "study.csv").open() as f:
        rows = list(csv.DictReader(f))
    by_seed = {int(r["navigation.seed"]): float(r["docked"]) == 1.0 for r in rows}
    service = {row["values"]["navigation.seed"]: verdicts[row["job_id"]] for row in sweep["table"]["rows"]}
    assert by_seed == service, "the same points and verdicts through the CLI as through the service"
    record = json.loads((out / "study.json").read_text())
    assert (record["success"]["runs"], record["success"]["docked"]) == (SAMPLES, docked)
    markdown = (out / "study.md").read_text()
    assert f"Docked: {docked} of {SAMPLES} runs" in markdown and "Wilson" in markdown
    assert f"Made by `uuv study case2 --samples {SAMPLES} --seed {SEED} --vary navigation.seed=0:1000" in markdown
    assert "![" in markdown and (out / "envelope.png").stat().st_size > 10_000
    assert (out / "crossings.png").exists() == bool(crossed)


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--vary", "navigation.sead=0:10"], "navigation.sead"),
        (["--vary", "navigation.seed=0.2:0.7"], "navigation.seed"),
        (["--vary", "navigation.seed"], "--vary navigation.seed"),
        (["--vary", "controller=0:1"], "controller"),
        (["--vary", "fttsmc.k1=1:2", "--samples", "0"], "--samples"),
        (["--vary", "fttsmc.k1=1:2", "--scheduler", f"tcp://127.0.0.1:{free_port()}"], "--scheduler"),
    ],
)
def test_bad_study_input_names_the_field(tmp_path, args, named):
    command = [*uuv_command(), "study", "case2", "--out", str(tmp_path / "out"), *(["--samples", "2"] + args)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 2, done.stderr
    assert f"error: {named}" in done.stderr, done.stderr
    assert not (tmp_path / "out").exists(), "nothing written"
