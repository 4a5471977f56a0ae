"""``uuv reproduce`` produces every figure its report lists."""

import re

import pytest

from app.cli import main

pytestmark = pytest.mark.slow


def test_report_lists_only_figures_it_wrote(tmp_path):
    out = tmp_path / "repro"
    assert main(["reproduce", "--out", str(out), "--solver", "daqp", "--set", "duration=0.6", "--quiet"]) == 0
    report = (out / "report.md").read_text()
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report)
    assert len(images) >= 15, images
    missing = [p for p in images if not (out / p).is_file() or (out / p).stat().st_size < 5000]
    assert not missing, f"listed but not written: {missing}"
    for section in ("Case 1", "Case 2", "Observers", "doubled"):
        assert section in report
    html = (out / "report.html").read_text()
    assert html.count("<img") == len(images) and "<table>" in html
    for controller in ("pmpc-fttsmc", "mpc-smc", "mpc"):
        assert (out / "case1" / controller / "metrics.json").is_file()
