"""A run's edit schedule: the live edits a run applied are its record, and running that record again
(``RunConfig.edits``) repeats the run to the bit, an edit inside a native batch included."""

import dataclasses
import json

import numpy as np
import pytest

from app.config.loader import ConfigError, in_force, load_config, load_file
from app.report.writer import write_run
from app.simulate import RunResult, simulate

EDIT = {"fttsmc.k1": 0.9, "allocator.k_T1": 1100, "disturbance.amplitude": 20.0}


def edited_live(source: str, overrides: dict, at_poll: int, every: int) -> RunResult:
    """``source`` with ``EDIT`` sent as a live edit at the ``at_poll``-th poll, polled every ``every`` samples."""
    polls = 0

    def updates():
        nonlocal polls
        polls += 1
        return EDIT if polls == at_poll else None

    return simulate(load_config(source, overrides), updates=updates, callback_every=every)


def assert_bit_equal(a: RunResult, b: RunResult) -> None:
    assert a.status == b.status and a.log.n == b.log.n, (a.reason, b.reason)
    for name in ("x", "tau", "tau_cmd", "tau_d", "tau_d_hat", "nu_cmd", "phase"):
        x, y = getattr(a.log, name), getattr(b.log, name)
        assert np.array_equal(x, y), f"{name} differs by {np.nanmax(np.abs(x - y)):.3g}"
    assert [(e.k, e.kind, e.detail) for e in a.events] == [(e.k, e.kind, e.detail) for e in b.events]


@pytest.mark.parametrize("fused", ["on", "off"])
def test_a_live_edited_run_repeats_to_the_bit_from_its_record(fused):
    live = edited_live("case2", {"duration": 4.0, "solver.fused": fused}, at_poll=4, every=7)
    (edit,) = live.config.edits
    assert edit.k == 22 and edit.overrides == EDIT, "polled after samples 0, 7, 14, 21: the edit runs from 22"
    assert edit.k % 25 != 0, "the replay's native batches (25 samples) must be cut inside a batch"
    assert live.in_force.allocator.k_T1 == 1100 and live.config.allocator.k_T1 == 1400, "record: as submitted"
    again = simulate(live.config)
    assert again.config == live.config, "the repeat records the same schedule"
    assert_bit_equal(live, again)
    unedited = simulate(load_config("case2", {"duration": 4.0, "solver.fused": fused}))
    assert np.abs(unedited.log.x - live.log.x).max() > 1e-6, "the edit must change the run"


def test_the_record_written_by_a_run_is_a_config_uuv_run_repeats(tmp_path):
    live = edited_live("case1", {"duration": 2.0}, at_poll=3, every=10)
    write_run(live, tmp_path, figures=False)
    stored = json.loads((tmp_path / "config.json").read_text())
    assert stored["config"]["edits"] == [{"k": 21, "overrides": EDIT}]
    assert_bit_equal(live, simulate(load_file(tmp_path / "config.json")))


def test_the_prescribed_transition_is_that_of_the_values_in_force():
    cfg = load_config("case2", {"edits": [{"k": 10, "overrides": {"allocator.k_T1": 1100}}]})
    assert cfg.prescribed_transition_s == pytest.approx(2.0), "as submitted: T (k_T2 - k_T1) = 0.01 (1600 - 1400)"
    assert in_force(cfg).prescribed_transition_s == pytest.approx(5.0)
    assert in_force(cfg, before=10).allocator.k_T1 == 1400, "before its sample the edit is not in force"


@pytest.mark.parametrize(
    "edits, field, message",
    [
        ([{"k": 10, "overrides": {"pmpc.Np": 20}}], "edits[0]", "cannot change during a run at k = 10: pmpc.Np"),
        ([{"k": 1500, "overrides": {"allocator.k_T1": 1450}}], "edits[0]", "allocator.k_T1"),  # already passed
        ([{"k": 10, "overrides": {"fttsmc.k1": -1}}], "edits[0].overrides.fttsmc.k1", "greater than"),
        ([{"k": 10, "overrides": {"nope": 1}}], "edits[0].overrides.nope", "unknown field"),
        (
            [{"k": 10, "overrides": {"edits": [{"k": 50, "overrides": {}}]}}],
            "edits[0]",
            "during a run at k = 10: edits",
        ),
        ([{"k": 20, "overrides": {}}, {"k": 10, "overrides": {}}], "config", "in order"),
        ([{"k": 99999, "overrides": {}}], "config", "below the run's"),
        ([{"k": 0, "overrides": {}}], "edits[0].k", "greater than or equal to 1"),
    ],
)
def test_a_schedule_that_could_not_apply_is_refused_naming_the_edit(edits, field, message):
    with pytest.raises(ConfigError) as info:
        load_config("case2", {"edits": edits})
    fields = dict(info.value.errors)
    assert field in fields and message in fields[field], info.value.errors


def test_dropping_the_schedule_keeps_everything_else():
    cfg = load_config("case2", {"edits": [{"k": 10, "overrides": {"fttsmc.k1": 0.9}}]})
    assert dataclasses.replace(cfg, edits=()) == load_config("case2")
