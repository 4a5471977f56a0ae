"""UUV_PERTURB (app.config.environment): the default of initial.perturbation for every run of a process."""

import json
import os
import subprocess
import sys

import pytest

from app.config.environment import PERTURB, EnvironmentValueError, perturbation


@pytest.mark.parametrize(("text", "value"), [(None, 0.0), ("", 0.0), (" 1e-9 ", 1e-9), ("0", 0.0), ("1e-3", 1e-3)])
def test_the_variable_reads_as_metres_and_unset_is_none(monkeypatch, text, value):
    if text is None:
        monkeypatch.delenv(PERTURB, raising=False)
    else:
        monkeypatch.setenv(PERTURB, text)
    assert perturbation() == value


@pytest.mark.parametrize("text", ["abc", "1e-9m", "-1e-9", "0.002", "nan", "inf"])
def test_a_value_it_cannot_take_is_an_error_naming_it(monkeypatch, text):
    monkeypatch.setenv(PERTURB, text)
    with pytest.raises(
        EnvironmentValueError, match=rf"^UUV_PERTURB='{text}': must be a number of metres from 0 to 0.001"
    ):
        perturbation()


PROCESS = """
import json
import numpy as np
from app.config.loader import config_to_dict, load_config, validate
from app.simulate import simulate

run = simulate(load_config("case2", {"duration": 0.05}))
record = config_to_dict(run.config)
stored = validate(record)
own = validate({**record, "initial": {**record["initial"], "perturbation": 0.0}})
print("OUT " + json.dumps({
    "preset": load_config("case2").initial.perturbation,
    "default": validate({}).initial.perturbation,
    "record": record["initial"]["perturbation"],
    "rerun": stored.initial.perturbation,
    "own": own.initial.perturbation,
    "start_off": (run.log.x[0, :3] - np.asarray(run.config.initial.eta0[:3])).tolist(),
}))
"""


def _process(value: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, PERTURB: value}
    return subprocess.run(
        [sys.executable, "-c", PROCESS], check=False, env=env, capture_output=True, text=True, timeout=300
    )


def test_a_process_under_uuv_perturb_starts_every_run_off_by_it_and_its_record_says_so():
    done = _process("1e-9")
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(next(line for line in done.stdout.splitlines() if line.startswith("OUT ")).removeprefix("OUT "))
    assert out["preset"] == out["default"] == out["record"] == 1e-9, out
    assert out["rerun"] == 1e-9, "a stored record runs again as it ran: the value is set, never added"
    assert out["own"] == 0.0, "a config that gives the field keeps its own value"
    assert out["start_off"] == pytest.approx([1e-9] * 3, rel=1e-6, abs=0), "x, y and z start 1e-9 m off eta0"


def test_a_process_under_a_bad_uuv_perturb_stops_at_once_naming_it():
    done = _process("one nanometre")
    assert done.returncode != 0
    assert "UUV_PERTURB='one nanometre': must be a number of metres" in done.stderr, done.stderr[-2000:]
