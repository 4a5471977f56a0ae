"""The scene's panel without a browser (a stand-in for viser's GUI API that behaves like it: an
assigned value calls the update callbacks): a refused edit snaps back to the value the job keeps,
and the schema's fields fill the folders by themselves."""

from __future__ import annotations

import threading
from contextlib import contextmanager
from typing import Any

import pytest

from app.api.routes.presets import config_schema, describe_fields
from app.config.loader import config_to_dict
from app.config.presets import PRESETS
from app.scene.client import JobError, UpdateAnswer
from app.scene.panel import Actions, Panel
from app.scene.session import Session


class Handle:
    def __init__(self, value: Any = None) -> None:
        self._value, self.content = value, ""
        self.callbacks: list[Any] = []

    @property
    def value(self) -> Any:
        return self._value

    @value.setter
    def value(self, value: Any) -> None:
        if value != self._value:
            self._value = value
            for cb in self.callbacks:
                cb(None)

    def on_update(self, cb: Any) -> Any:
        self.callbacks.append(cb)
        return cb

    on_click = on_update

    def user_sets(self, value: Any) -> None:
        """What a browser does: the value arrives, then the callbacks run."""
        self.value = value


class Gui:
    def __init__(self) -> None:
        self.labels: dict[str, Handle] = {}

    def _add(self, label: str, value: Any = None, content: str = "") -> Handle:
        handle = Handle(value)
        handle.content = content
        self.labels.setdefault(label, handle)
        return handle

    def configure_theme(self, **_: Any) -> None: ...

    @contextmanager
    def add_folder(self, label: str, **_: Any):
        yield self._add(label)

    def add_dropdown(self, label: str, options: Any, initial_value: Any = None, **_: Any) -> Handle:
        return self._add(label, initial_value)

    def add_number(self, label: str, initial_value: Any, **_: Any) -> Handle:
        return self._add(label, initial_value)

    def add_slider(self, label: str, min: Any, max: Any, step: Any, initial_value: Any, **_: Any) -> Handle:
        return self._add(label, initial_value)

    def add_text(self, label: str, initial_value: str, **_: Any) -> Handle:
        return self._add(label, initial_value)

    def add_checkbox(self, label: str, initial_value: bool, **_: Any) -> Handle:
        return self._add(label, initial_value)

    def add_markdown(self, content: str, **_: Any) -> Handle:
        return self._add(f"md:{content}", content=content)

    add_html = add_markdown

    def add_button(self, label: str, **_: Any) -> Handle:
        return self._add(label)

    def add_button_group(self, label: str, options: Any, **_: Any) -> Handle:
        return self._add(f"buttons:{label}")

    def add_progress_bar(self, value: float, **_: Any) -> Handle:
        return self._add("progress", value)


class Client:
    def __init__(self) -> None:
        self.gui = Gui()
        self.notes: list[tuple[str, str]] = []

    def add_notification(self, title: str, body: str, **_: Any) -> None:
        self.notes.append((title, body))


def preset(name: str = "case2") -> dict[str, Any]:
    data = config_to_dict(PRESETS[name])
    fields = [f.model_dump() for f in describe_fields(config_schema(), data)]
    return {"name": name, "config": data, "fields": fields, "json_schema": config_schema()}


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
