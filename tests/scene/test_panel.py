"""The scene's panel without a browser (a stand-in for viser's GUI API that behaves like it: an
assigned value calls the update callbacks): a refused edit snaps back to the value the job keeps,
and the schema's fields fill the folders by themselves."""

from __future__ import annotations

import math
import threading
from typing import Any

import pytest

from app.config.loader import apply_overrides, config_to_dict, validate
from app.config.presets import PRESETS
from app.scene.client import JobError, UpdateAnswer
from app.scene.panel import Actions, Panel
from app.scene.schedule import Schedule
from app.scene.session import Session
from tests.scene.fakes import Client, preset


def panel(edits: list[dict[str, Any]] | None = None, name: str = "case2") -> tuple[Panel, Client]:
    sent = edits if edits is not None else []
    nothing = lambda *_: None
    actions = Actions(nothing, nothing, nothing, sent.append, nothing, nothing, nothing, nothing, nothing)
    client = Client()
    return Panel(client, list(PRESETS), preset(name), actions), client  # type: ignore[arg-type]


def test_k_T1_past_k_T2_snaps_back_to_the_kept_value():
    edits: list[dict[str, Any]] = []
    p, _ = panel(edits)
    assert (p.k_T1.value, p.k_T2.value) == (1400, 1600)
    p.k_T1.user_sets(1800)
    assert p.k_T1.value == 1400, "the box and slider show the value the job keeps"
    assert "Refused" in p.status.content and "1800" in p.status.content and "1400" in p.status.content
    assert edits == [], "nothing refused is sent to the job"
    p.k_T1.user_sets(1500)
    assert p.k_T1.value == 1500 and edits == [{"allocator.k_T1": 1500, "allocator.k_T2": 1600}]


def test_an_edit_the_service_refuses_snaps_back_and_an_accepted_one_is_kept():
    p, client = panel()

    class Service:
        def update(self, job_id: str, overrides: dict[str, Any]) -> UpdateAnswer:
            if overrides.get("fttsmc.k1", 0) == -1.0:
                raise JobError(422, [{"loc": ["body", "overrides", "fttsmc.k1"], "msg": "must be positive"}])
            return UpdateAnswer(True, [])

    session = Session.__new__(Session)  # the edit path only: a panel, a job, a service
    session.panel, session.jobs, session.client, session.job_id = p, Service(), client, "job-1"
    session.lock = threading.RLock()
    k1 = p.inputs["fttsmc.k1"]
    k1.user_sets("0.5")
    session.edit({"fttsmc.k1": 0.5})
    assert p.kept["fttsmc.k1"] == "0.5"
    k1.user_sets("-1")
    session.edit({"fttsmc.k1": -1.0})
    assert k1.value == "0.5", f"the refused value stays on screen: {k1.value!r}"
    assert "Edit refused" in p.status.content and "0.5" in p.status.content, p.status.content
    assert client.notes[-1][0] == "Edit refused"


def test_an_unreadable_value_snaps_back():
    edits: list[dict[str, Any]] = []
    p, _ = panel(edits)
    gains = p.inputs["fttsmc.C1"]
    before = gains.value
    gains.user_sets("35, 26, x")
    assert gains.value == before and edits == [] and "fttsmc.C1" in p.status.content


@pytest.mark.parametrize(
    "name", [n for n in PRESETS if n in ("case1", "case2", "case1-ltv", "case2-ltv", "remus-spiral")]
)
def test_every_pmpc_field_of_the_schema_is_in_the_panel(name):
    p, _ = panel(name=name)
    pmpc = {f["field"] for f in preset(name)["fields"] if f["field"].startswith("pmpc.")}
    assert pmpc <= set(p.inputs), f"missing from the panel: {sorted(pmpc - set(p.inputs))}"


def edited(name: str, edits: list[dict[str, Any]], **overrides: Any) -> Schedule:
    """A stored job's schedule: preset ``name`` with ``overrides`` and ``edits``."""
    return Schedule(validate({**config_to_dict(apply_overrides(PRESETS[name], overrides)), "edits": edits}))


def test_a_replayed_jobs_own_config_shows_read_only_with_run_this_again():
    p, _ = panel(name="case2")  # the panel opened on case2; the job replayed is a case2-ltv one
    job = edited("case2-ltv", [], duration=12.0)
    p.show_job(job, "**Job `0ebb994b`: its own config**")
    ltv = PRESETS["case2-ltv"]
    assert p.inputs["pmpc.prediction"].value == ltv.pmpc.prediction == "ltv", "the job's prediction, not case2's"
    assert p.inputs["pmpc.roll_weight"].value == ltv.pmpc.roll_weight != PRESETS["case2"].pmpc.roll_weight
    assert p.duration.value == 12.0 and p.preset.value == "case2-ltv"
    assert "0ebb994b" in p.source.content
    editable = [name for name, handle in p.shown.items() if not handle.disabled]
    assert editable == [] and p.preset.disabled, f"read-only, yet editable: {editable}"
    assert p.job_buttons.visible and not p.buttons.visible, "Run this again in place of Run"
    assert "No edits" in p.schedule_text.content and p.schedule_text.visible
    p.load(preset("case2"))
    assert p.inputs["pmpc.prediction"].value == "frozen-J" and p.preset.value == "case2"
    assert not any(handle.disabled for handle in p.shown.values()) and p.buttons.visible and not p.job_buttons.visible


def test_the_values_in_force_follow_the_replay_time_and_the_edit_schedule_says_when_each_changed():
    p, _ = panel()
    job = edited(
        "case2", [{"k": 500, "overrides": {"allocator.k_T1": 1100}}, {"k": 800, "overrides": {"fttsmc.k1": 0.7}}]
    )
    p.show_job(job, "job")
    k1, k1_new = "0.3, 0.3, 0.3, 0.3, 0.3, 0.3", "0.7, 0.7, 0.7, 0.7, 0.7, 0.7"  # a 6-vector, shown as the panel does
    assert PRESETS["case2"].fttsmc.k1 == (0.3,) * 6
    assert (p.k_T1.value, p.inputs["fttsmc.k1"].value) == (1400, k1), "as submitted at the start"
    assert "2.00 s" in p.transition.content
    p.show_at(5.0)
    assert (p.k_T1.value, p.inputs["fttsmc.k1"].value) == (1100, k1)
    assert "5.00 s" in p.transition.content, (
        f"the prescribed transition uses the values in force: {p.transition.content}"
    )
    rows = p.schedule_text.content.splitlines()[1:]
    assert rows[0] == "- t = 5.00 s (k = 500): k_T1 1400 → 1100 (**in force**)", rows
    assert rows[1] == f"- t = 8.00 s (k = 800): k1 {k1} → {k1_new} (later)", rows
    p.show_at(9.0)
    assert (p.k_T1.value, p.inputs["fttsmc.k1"].value) == (1100, k1_new)
    p.show_at(0.0)
    assert (p.k_T1.value, p.inputs["fttsmc.k1"].value) == (1400, k1), "back to the start"
    assert all(handle.disabled for handle in p.shown.values()), "still read-only"


def test_an_edited_attitude_bound_is_listed_in_degrees():
    p, _ = panel()
    p.show_job(edited("case2", [{"k": 300, "overrides": {"constraints.docking.roll_max": math.radians(4.0)}}]), "job")
    (row,) = p.schedule_text.content.splitlines()[1:]
    assert row.startswith("- t = 3.00 s (k = 300): docking roll_max 3 deg → 4 deg (later)"), row
