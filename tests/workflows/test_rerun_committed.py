"""Every committed study (docs/docking-study/*/) is a record that repeats: a row of each, picked
with a fixed seed, reruns with the config the study published (its digest) and, unless the study
marked its verdict sensitive to a 1e-9 m move of the start, to the bit (status, verdict, measures;
the computer's timings aside). For a sensitive row only the config is asserted: its outcome is
decided by rounding, which another CPU or library may do otherwise. Cost: one run per study (on
2 cores about 1 s for case2, 4 s for case2-ltv, 7 s for remus-dock, compiling its libraries
included when the cache is warm)."""

from __future__ import annotations

import csv
import random
from pathlib import Path

import pytest

from app.cli import recorded_study
from app.workflows.rerun import rerun_row

STUDIES = sorted(p.parent for p in (Path(__file__).resolve().parents[2] / "docs" / "docking-study").glob("*/study.md"))
SEED = 25  # which rows are rerun: chosen by rule, the same at every run of the suite


def test_the_committed_studies_are_found():
    assert {"remus-dock", "case2", "case2-ltv"} <= {folder.name for folder in STUDIES}


@pytest.mark.parametrize("folder", STUDIES, ids=lambda folder: folder.name)
def test_a_committed_row_reruns(folder):
    with (folder / "study.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    row = int(random.Random(f"{SEED}:{folder.name}").choice(rows)["run"])
    check = rerun_row(recorded_study(folder), folder, row)
    assert check.same_config, f"run {row}: config {check.digest}, published {check.published.get('config_digest')}"
    if not check.sensitive:
        assert check.differing == [], f"run {row}: {[(k, check.published[k], check.cells[k]) for k in check.differing]}"
