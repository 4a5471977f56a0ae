"""The shared helpers behind the wire and the config: statuses declared once, decimation, dotted
paths, the phase bounds of the baselines, and a server that loads no plotting library."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from app.config.loader import config_to_dict, flatten, get_preset, lookup
from app.control.phase_bounds import PhaseBounds
from app.decimation import spread
from app.messages import ACTIVE, ENDED, JOB_STATUSES


def test_every_status_is_active_or_ended_exactly_once():
    assert sorted(JOB_STATUSES) == sorted(ACTIVE + ENDED), (JOB_STATUSES, ACTIVE, ENDED)
    assert not set(ACTIVE) & set(ENDED)


@pytest.mark.parametrize(("n", "most"), [(0, 5), (1, 5), (5, 5), (6, 5), (1000, 7), (10, 2), (10, 1), (10, 0)])
def test_spread_keeps_at_most_most_evenly_with_the_ends(n, most):
    idx = spread(n, most)
    assert len(idx) == min(n, max(most, 0)), f"{len(idx)} indices of {n} for at most {most}"
    assert np.all(np.diff(idx) > 0), "indices must increase"
    if len(idx) >= 2:
        assert idx[0] == 0 and idx[-1] == n - 1, idx
        gaps = np.diff(idx)
        assert gaps.max() - gaps.min() <= 1, f"uneven gaps {gaps}"
    elif len(idx) == 1:
        assert idx[0] == n - 1, "a single kept sample is the newest"


def test_flatten_and_lookup_are_inverse_on_a_config():
    data = config_to_dict(get_preset("case2"))
    flat = flatten(data, lists=True)
    assert flat["pmpc.Np"] == data["pmpc"]["Np"]
    assert flat["disturbance.phases[2]"] == data["disturbance"]["phases"][2]
    for name, value in flat.items():
        assert lookup(data, name) == value, name
    assert flatten(data)["disturbance.phases"] == data["disturbance"]["phases"], "lists stay whole by default"
    for missing in ("pmpc.nope", "disturbance.phases[6]", "pmpc.Np[0]", "a[b"):
        with pytest.raises(KeyError):
            lookup(data, missing)


def test_phase_bounds_are_reported_once_per_phase():
    cfg = get_preset("case2")
    imposed: list = []
    bounds = PhaseBounds(cfg.constraints, imposed.append)
    for k in range(20):
        bounds(docking=k >= 10)
    assert imposed == [cfg.constraints.search, cfg.constraints.docking], imposed


def test_building_the_server_imports_no_plotting_library():
    """matplotlib costs about a second at import: the server loads it only to render a figure."""
    code = (
        "import sys, tempfile, pathlib;"
        "from app.api.main import create_app; from app.api.settings import Settings;"
        "create_app(Settings(data_dir=pathlib.Path(tempfile.mkdtemp())));"
        "print(','.join(sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"building the app imported {out}"


def test_serve_options_default_to_the_settings(monkeypatch):
    """`uuv serve` declares no default of its own: with no option it builds the default Settings."""
    import argparse

    from app.api.cli import add_serve_arguments, settings_from_args
    from app.api.settings import Settings

    monkeypatch.delenv("UUV_API_TOKEN", raising=False)
    parser = argparse.ArgumentParser()
    add_serve_arguments(parser)
    assert settings_from_args(parser.parse_args([])) == Settings(scene=True)
    asked = settings_from_args(parser.parse_args(["--port", "9000", "--no-scene", "--max-queue", "7"]))
    assert (asked.port, asked.scene, asked.max_queue) == (9000, False, 7), asked


def test_the_prescribed_transition_is_the_configs():
    """Eq. 31 at the paper's values (T = 0.01 s, k_T1 = 1400, k_T2 = 1600): the one computation the
    API, the dashboard and the scene panel show."""
    assert get_preset("case2").prescribed_transition_s == pytest.approx(2.0)
