"""A study's row is a command: a tiny study (3 case2 runs under acoustic navigation, about 0.3 s
each) reruns row by row to the bit through ``uuv rerun`` and through study.md's ``uuv run`` recipe;
study.csv's digest is the run's config's; the robustness check repeats each run with its start
moved 1e-9 m, and is off, and recorded so, with ``--no-robustness``."""

from __future__ import annotations

import csv
import json
import os
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

from app.cli import build_parser, recorded_study, study_of
from app.command import uuv_command
from app.config.loader import apply_overrides, config_digest, load_file
from app.config.points import field_kinds
from app.config.presets import PRESETS
from app.workflows.rerun import rerun_row
from app.workflows.study import PERTURBATION_M, ROBUSTNESS_OFF, StudyRun, perturbed, point_config, run_study

pytestmark = pytest.mark.timeout(600)
STUDY = [
    "study",
    "case2",
    "--samples",
    "3",
    "--seed",
    "4",
    "--vary",
    "navigation.seed=0:1000",
    "--vary",
    "disturbance.phases[5]=0:6.2832",
    "--set",
    "navigation.kind=acoustic",
]


def uuv(*args: str, perturb: str | None = None) -> subprocess.CompletedProcess[str]:
    """``uuv ARGS`` in a fresh process (with ``UUV_PERTURB=perturb`` if given), its output captured."""
    env = {**os.environ, **({"UUV_PERTURB": perturb} if perturb is not None else {})}
    return subprocess.run([*uuv_command(), *args], capture_output=True, text=True, timeout=300, check=False, env=env)


def rows_of(folder: Path) -> list[dict[str, str]]:
    with (folder / "study.csv").open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> tuple[Path, list[StudyRun]]:
    """The tiny study, made in this process (its robustness check's twins kept), and every run that ended."""
    out = tmp_path_factory.mktemp("study")
    ended: list[StudyRun] = []
    study = study_of(build_parser().parse_args([*STUDY, "--out", str(out)]))
    run_study(study, out, workers_count=2, on_done=ended.append)
    return out, ended


def test_every_row_reruns_to_the_bit(tiny):
    folder, _ = tiny
    study = recorded_study(folder)
    for row in rows_of(folder):
        check = rerun_row(study, folder, int(row["run"]))
        assert check.same_config, (row["run"], check.digest, row["config_digest"])
        assert check.differing == [], f"run {row['run']}: {check.differing}"
        assert check.cells["dock_heading_error_rad"] == row["dock_heading_error_rad"] != ""


def test_uuv_rerun_prints_identical_and_its_digest_is_the_config_json_one(tiny, tmp_path):
    folder, _ = tiny
    row = rows_of(folder)[1]
    done = uuv("rerun", str(folder), "1", "--out", str(tmp_path / "run"))
    assert done.returncode == 0, done.stderr[-2000:]
    assert "config: identical" in done.stdout and "outcome: identical" in done.stdout, done.stdout
    assert row["dock_heading_error_rad"] in done.stdout
    assert config_digest(load_file(tmp_path / "run" / "config.json")) == row["config_digest"], (
        "the run's config.json holds the config the digest names"
    )


def test_study_md_recipe_is_a_uuv_run_that_repeats_run_0(tiny, tmp_path):
    folder, _ = tiny
    recipe = re.search(r"run 0 is `(uuv run [^`]+)`", (folder / "study.md").read_text())
    assert recipe, "study.md gives the uuv run of run 0"
    words = shlex.split(recipe[1])
    assert "disturbance.phases[5]=" in recipe[1], "an indexed --set"
    done = uuv(*words[1:], "--out", str(tmp_path / "run"), "--no-figures", "--quiet")
    assert done.returncode == 0, done.stderr[-2000:]
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    row = rows_of(folder)[0]
    assert repr(metrics["dock_heading_error_rad"]) == row["dock_heading_error_rad"]
    assert repr(metrics["control_effort_Ns"]) == row["control_effort_Ns"]


def test_the_digest_column_is_each_runs_config(tiny):
    folder, _ = tiny
    study = recorded_study(folder)
    fields = [r.field for r in study.ranges]
    integer = field_kinds(study.base, fields)
    for row in rows_of(folder):
        point = {f: int(row[f]) if integer[f] else float(row[f]) for f in fields}
        assert row["config_digest"] == config_digest(point_config(study.base, point, integer))
    assert len({row["config_digest"] for row in rows_of(folder)}) == 3


def test_each_run_is_repeated_with_its_start_moved_1e9(tiny):
    folder, ended = tiny
    mains = {r.index: r for r in ended if not r.twin}
    twins = {r.index: r for r in ended if r.twin}
    assert sorted(mains) == sorted(twins) == [0, 1, 2]
    study = recorded_study(folder)
    integer = field_kinds(study.base, [r.field for r in study.ranges])
    for i, run in mains.items():
        cfg = point_config(study.base, run.point, integer)
        assert run.digest == config_digest(cfg)
        assert twins[i].digest == config_digest(perturbed(cfg)) != run.digest
    rows, record = rows_of(folder), json.loads((folder / "study.json").read_text())
    flips = [mains[i].metrics["docked"] != twins[i].metrics["docked"] for i in range(3)]
    assert [row["sensitive"] for row in rows] == [str(int(f)) for f in flips]
    robust = 3 - sum(flips)
    assert record["robustness"] == {
        "perturbation_m": 1e-9,
        "verdicts": 3,
        "robust": robust,
        "sensitive": [i for i in range(3) if flips[i]],
    }
    assert (
        f"**{robust} of 3 verdicts robust to a 1e-9 m perturbation of the start**" in (folder / "study.md").read_text()
    )


def test_perturbed_moves_the_start_by_1e9_m_on_x_y_z():
    cfg = apply_overrides(PRESETS["case2"], {"initial.perturbation": 0.0})  # whatever UUV_PERTURB says
    moved = perturbed(cfg)
    assert moved.initial.perturbation == PERTURBATION_M == 1e-9
    assert [b - a for a, b in zip(cfg.initial.pose, moved.initial.pose)] == pytest.approx([1e-9] * 3 + [0.0] * 3)
    top = perturbed(perturbed(cfg))
    assert top.initial.perturbation == 2e-9, "the run's own perturbation + 1e-9"
    at_bound = perturbed(point_config(cfg, {"initial.perturbation": 1e-3}, {"initial.perturbation": False}))
    assert at_bound.initial.perturbation == 1e-3 - 1e-9, "within the field's bounds: moved the other way"


def test_no_robustness_is_recorded_and_still_reruns(tmp_path):
    out = tmp_path / "study"
    done = uuv(
        "study", "case2", "--samples", "1", "--vary", "navigation.seed=0:1000", "--no-robustness", "--out", str(out)
    )
    assert done.returncode == 0, done.stderr[-2000:]
    markdown = (out / "study.md").read_text()
    assert ROBUSTNESS_OFF in markdown and "--no-robustness`." in markdown
    assert json.loads((out / "study.json").read_text())["robustness"] is None
    assert [row["sensitive"] for row in rows_of(out)] == [""]
    rerun = uuv("rerun", str(out), "0")
    assert rerun.returncode == 0 and "outcome: identical" in rerun.stdout, rerun.stdout + rerun.stderr[-2000:]


def test_a_study_reruns_as_it_ran_whatever_the_environments_perturbation(tiny, tmp_path):
    """A study made under UUV_PERTURB records the start perturbation in its command; one made
    without records none, which a rerun reads as 0: either reruns as it ran in any environment."""
    out = tmp_path / "perturbed"
    made = uuv(
        "study", "case2", "--samples", "1", "--vary", "navigation.seed=0:1000", "--out", str(out), perturb="1e-9"
    )
    assert made.returncode == 0, made.stderr[-2000:]
    assert "--set initial.perturbation=1e-09" in (out / "study.md").read_text()
    for folder, perturb in ((out, ""), (tiny[0], "1e-9")):
        rerun = uuv("rerun", str(folder), "0", perturb=perturb)
        assert rerun.returncode == 0 and "outcome: identical" in rerun.stdout, rerun.stdout + rerun.stderr[-2000:]


def test_a_row_whose_config_differs_exits_non_zero(tiny, tmp_path):
    folder = tmp_path / "edited"
    shutil.copytree(tiny[0], folder)
    markdown = (folder / "study.md").read_text()
    (folder / "study.md").write_text(
        markdown.replace("--set navigation.kind=acoustic", "--set navigation.kind=perfect")
    )
    done = uuv("rerun", str(folder), "2")
    assert done.returncode == 1, done.stdout + done.stderr[-2000:]
    assert "config: DIFFERENT" in done.stdout


@pytest.mark.parametrize(
    ("args", "named"),
    [(["nowhere", "0"], "nowhere/study.md: cannot read"), (["{tiny}", "3"], "ROW: ")],
)
def test_bad_rerun_input_names_what_is_wrong(tiny, args, named):
    done = uuv("rerun", *(a.format(tiny=tiny[0]) for a in args))
    assert done.returncode == 2 and f"error: {named}" in done.stderr, done.stderr
