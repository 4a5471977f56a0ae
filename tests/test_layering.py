"""Imports point one way: app.sim and app.control never reach the web or the 3D scene."""

import subprocess
import sys


def test_core_does_not_import_web_or_scene():
    code = (
        "import sys, app.simulate, app.control.registry, app.report.writer;"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in {'fastapi', 'viser', 'uvicorn', 'starlette'});"
        "print(','.join(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"the core imported {out}"
