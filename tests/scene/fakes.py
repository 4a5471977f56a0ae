"""Stand-ins for what a scene session talks to, without a browser or a server: viser's GUI API
(an assigned value calls the update callbacks, as in the browser), its scene and camera (they
record what was set), and the job service (its answers given by the test)."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, Self

import numpy as np

from app.api.routes.presets import config_schema, describe_fields
from app.config.loader import config_to_dict, validate
from app.config.presets import PRESETS
from app.messages import StreamMessage
from app.report.files import STATE_NAMES
from app.scene.client import JobError, UpdateAnswer
from app.sim.trajectory import desired_positions


class Handle:
    """A GUI or scene handle: any attribute can be set; ``value`` calls the update callbacks."""

    def __init__(self, value: Any = None, **props: Any) -> None:
        self._value, self.content = value, ""
        self.visible, self.disabled, self.removed = True, False, False
        self.callbacks: list[Any] = []
        self.__dict__.update(props)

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

    def click(self, option: str | None = None) -> None:
        """What a click on a button (of a group: on ``option``) does."""
        event = type("Event", (), {"target": type("Target", (), {"value": option})()})()
        for cb in self.callbacks:
            cb(event)

    def remove(self) -> None:
        self.removed = True

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *_: object) -> None: ...


class Gui:
    """viser's GuiApi as the panel and the charts use it; ``labels`` finds a handle by its label."""

    def __init__(self) -> None:
        self.labels: dict[str, Handle] = {}
        self.uplots: dict[str, Handle] = {}

    def _add(self, label: str, value: Any = None, content: str = "", **props: Any) -> Handle:
        handle = Handle(value, **props)
        handle.content = content
        self.labels.setdefault(label, handle)
        return handle

    def configure_theme(self, **_: Any) -> None: ...

    def add_folder(self, label: str, visible: bool = True, **_: Any) -> Handle:
        return self._add(label, visible=visible)

    def add_dropdown(
        self, label: str, options: Any, initial_value: Any = None, visible: bool = True, **_: Any
    ) -> Handle:
        return self._add(label, initial_value, options=tuple(options), visible=visible)

    def add_number(self, label: str, initial_value: Any, **_: Any) -> Handle:
        return self._add(label, initial_value)

    def add_slider(self, label: str, min: Any, max: Any, step: Any, initial_value: Any, **_: Any) -> Handle:
        return self._add(label, initial_value, min=min, max=max)

    def add_text(self, label: str, initial_value: str, **_: Any) -> Handle:
        return self._add(label, initial_value)

    def add_checkbox(self, label: str, initial_value: bool, **_: Any) -> Handle:
        return self._add(label, initial_value)

    def add_markdown(self, content: str, visible: bool = True, **_: Any) -> Handle:
        return self._add(f"md:{content}", content=content, visible=visible)

    add_html = add_markdown

    def add_button(self, label: str, **_: Any) -> Handle:
        return self._add(label)

    def add_button_group(self, label: str, options: Any, visible: bool = True, **_: Any) -> Handle:
        return self._add(f"buttons:{'/'.join(options)}", options=tuple(options), visible=visible)

    def add_progress_bar(self, value: float, **_: Any) -> Handle:
        return self._add("progress", value)

    def add_uplot(self, data: Any, series: Any, title: str = "", visible: bool = True, **props: Any) -> Handle:
        handle = Handle(data=data, series=series, title=title, visible=visible, **props)
        self.uplots[title] = handle
        return handle


class Scene:
    """viser's SceneApi: every node is a :class:`Handle` kept by its name."""

    def __init__(self) -> None:
        self.nodes: dict[str, Handle] = {}

    def set_up_direction(self, *_: Any) -> None: ...

    def __getattr__(self, method: str) -> Any:
        if not method.startswith("add_"):
            raise AttributeError(method)

        def add(name: str, *args: Any, **props: Any) -> Handle:
            node = Handle(**{k: v for k, v in props.items() if k not in ("value",)})
            self.nodes[name] = node
            return node

        return add


class Camera:
    """A client's camera: what the session set, and the callbacks it attached."""

    def __init__(self) -> None:
        self.position = np.array([3.0, 3.0, 3.0])
        self.look_at = np.zeros(3)
        self.up_direction = np.array([0.0, 0.0, 1.0])
        self.fov = 1.3
        self.image_width, self.image_height = 1440, 900
        self.callbacks: list[Any] = []

    def on_update(self, cb: Any) -> Any:
        self.callbacks.append(cb)
        return cb

    def moved_by_viewer(self, position: Any, look_at: Any) -> None:
        """What the browser reports after the viewer turned or zoomed the camera."""
        self.position, self.look_at = np.asarray(position, float), np.asarray(look_at, float)
        for cb in self.callbacks:
            cb(self)


class Client:
    def __init__(self) -> None:
        self.gui = Gui()
        self.scene = Scene()
        self.camera = Camera()
        self.notes: list[tuple[str, str]] = []

    def add_notification(self, title: str, body: str, **_: Any) -> None:
        self.notes.append((title, body))

    @contextmanager
    def atomic(self) -> Iterator[None]:
        yield


def preset(name: str = "case2") -> dict[str, Any]:
    """A preset as GET /api/presets/{name} gives it."""
    data = config_to_dict(PRESETS[name])
    fields = [f.model_dump() for f in describe_fields(config_schema(), data)]
    return {"name": name, "config": data, "fields": fields, "json_schema": config_schema()}


def series(config: dict[str, Any], samples: int = 50) -> dict[str, list[Any]]:
    """A stored run's columns (GET .../timeseries?format=json), the vehicle on its reference."""
    cfg = validate(config)
    t = np.arange(samples, dtype=np.float64) * cfg.T
    p = desired_positions(cfg.trajectory, t)
    zeros = [0.0] * samples
    columns: dict[str, list[Any]] = {"t": list(t), "phase": [0] * samples}
    for i, axis in enumerate("xyz"):
        columns[axis] = list(p[:, i])
        columns[f"{axis}_d"] = list(p[:, i])
    columns.update({name: zeros for name in ("phi", "theta", "psi", *STATE_NAMES[6:], "w_H")})
    for force in ("tau", "tau_d", "tau_d_hat"):
        columns.update({f"{force}_{j}": zeros for j in range(1, 7)})
    columns.update({"iter_H": [None] * samples, "iter_S": [None] * samples})  # daqp counts none
    columns.update({"solve_ms_H": [0.1] * samples, "solve_ms_S": [0.05] * samples})
    return columns


class Jobs:
    """A job service whose stored jobs and configs the test gives; it records what it was asked."""

    def __init__(self) -> None:
        self.stored: dict[str, dict[str, Any]] = {}  # id -> JobPublic
        self.configs: dict[str, dict[str, Any]] = {}
        self.submitted: list[tuple[str, dict[str, Any]]] = []
        self.reruns: list[str] = []
        self.streams: dict[str, list[StreamMessage]] = {}
        self.followed: list[str] = []
        self.comparisons: dict[str, dict[str, Any]] = {}
        self.release = threading.Event()  # a stream sends its messages once this is set
        self.release.set()

    def store(self, job_id: str, config: dict[str, Any], **public: Any) -> None:
        cfg = validate(config)
        self.configs[job_id] = config
        self.stored[job_id] = {
            "id": job_id,
            "status": "succeeded",
            "controller": cfg.controller,
            "solver": cfg.solver.name,
            "rerun_of": None,
            "reruns": [],
            **public,
        }

    def presets(self) -> list[str]:
        return list(PRESETS)

    def preset(self, name: str) -> dict[str, Any]:
        return preset(name)

    def submit(self, preset_name: str, overrides: dict[str, Any]) -> str:
        self.submitted.append((preset_name, overrides))
        return f"submitted{len(self.submitted):024d}"

    def rerun(self, job_id: str) -> str:
        if job_id not in self.stored:
            raise JobError(404, f"no job {job_id}")
        self.reruns.append(job_id)
        new = f"rerun{len(self.reruns):027d}"
        self.store(new, self.configs[job_id], status="queued", rerun_of=job_id)
        return new

    def cancel(self, job_id: str) -> None: ...

    def update(self, job_id: str, overrides: dict[str, Any]) -> UpdateAnswer:
        return UpdateAnswer(True, [])

    def job(self, job_id: str) -> dict[str, Any]:
        if job_id not in self.stored:
            raise JobError(404, f"no job {job_id}")
        return self.stored[job_id]

    def config(self, job_id: str) -> dict[str, Any]:
        return self.configs[job_id]

    def timeseries(self, job_id: str, every: int) -> dict[str, list[Any]]:
        return series(self.configs[job_id])

    def comparison(self, comparison_id: str) -> dict[str, Any]:
        if comparison_id not in self.comparisons:
            raise JobError(404, "no comparison")
        return self.comparisons[comparison_id]

    def frames(self, job_id: str) -> Iterator[StreamMessage]:
        self.followed.append(job_id)
        self.release.wait(30)
        yield from self.streams.get(job_id, [])
