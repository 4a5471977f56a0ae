"""uuv compare: fast controllers first, each result written as it ends, native output kept apart,
and each case set only beside what the paper reports for it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from app.config.loader import load_config
from app.workflows.compare import NATIVE_LOG, by_speed, paper_section, run_comparison


def test_fast_controllers_run_first():
    assert by_speed(["mpc", "pmpc-fttsmc", "mpc-smc"]) == ["mpc-smc", "pmpc-fttsmc", "mpc"]


def test_each_case_is_compared_only_with_what_the_paper_reports_for_it():
    ours = {"mpc": {"iteration_reduction_pct": 62.1, "settling_reduction_pct": 10.0}}
    case1 = "\n".join(paper_section(load_config("case1-ltv"), ours))
    assert "80 %" in case1 and "62.1 %" in case1, case1
    case2 = "\n".join(paper_section(load_config("case2"), ours))
    assert "no comparison" in case2 and "62.1" not in case2 and "80 %" not in case2, case2


def test_each_controller_is_written_as_it_finishes(tmp_path: Path):
    cfg = load_config("case2", {"duration": 0.3, "solver.name": "qpoases"})
    seen: dict[str, set[str]] = {}
    progress: dict[str, int] = {}

    def done(name: str) -> None:  # what a stopped comparison would keep at this point
        rows = json.loads((tmp_path / "comparison.json").read_text())["controllers"]
        seen[name] = set(rows)
        assert (tmp_path / name / "metrics.json").is_file(), f"{name} not written when it finished"

    report = run_comparison(
        cfg,
        ["pmpc-fttsmc", "mpc-smc"],
        tmp_path,
        workers=1,
        on_done=done,
        on_progress=lambda name, n, total: progress.__setitem__(name, n),
    )
    assert seen == {"mpc-smc": {"mpc-smc"}, "pmpc-fttsmc": {"mpc-smc", "pmpc-fttsmc"}}, seen
    assert progress == {"mpc-smc": cfg.steps, "pmpc-fttsmc": cfg.steps}, progress
    assert set(report["controllers"]) == {"mpc-smc", "pmpc-fttsmc"} and report["paper"] is None
    assert (tmp_path / "errors.png").is_file()


def test_native_output_goes_to_the_log_not_the_terminal(tmp_path: Path):
    """In a fresh process (qpOASES prints its banner once per process, on first use): the banner
    lands in native.log, and nothing native reaches the terminal that shows the progress bars."""
    script = (
        "from pathlib import Path; from app.config.loader import load_config; "
        "from app.workflows.compare import run_comparison; "
        "cfg = load_config('case2', {'duration': 0.1, 'solver.name': 'qpoases'}); "
        f"run_comparison(cfg, ['mpc-smc'], Path({str(tmp_path)!r}), workers=1)"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300, check=True)
    assert "qpOASES" not in done.stdout + done.stderr, done.stdout + done.stderr
    assert "qpOASES" in (tmp_path / NATIVE_LOG).read_text(), "qpOASES' banner belongs in the native log"
