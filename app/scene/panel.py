"""The GUI panel of one session: pickers, the folders of gains and constraints (from the preset's
schema), k_T1/k_T2 with the prescribed transition time, Run/Stop/Reset, progress, the camera (the
vehicle and the path ahead, the whole path, or following a vehicle), a comparison's vehicles,
replay controls (first when the tab opens a replay), and the legend of the scene's colours.

The panel remembers the values the job keeps (or, with no job, the next run): an edit that is
refused, by the panel or by the service, is put back to them on screen. A replayed job's own
config is shown read-only, with the values in force at the replay time and its edit schedule,
and a "Run this again" button in place of Run."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeVar

from viser import ClientHandle, GuiInputHandle

if TYPE_CHECKING:
    from viser._gui_handles import _GuiInputHandle  # the base of every input handle, for typing

from app.config.loader import ConfigError, apply_overrides, config_to_dict, lookup, validate
from app.scene.fields import (
    AMPLITUDE,
    SWITCHING,
    FieldSpec,
    folder_fields,
    from_panel,
    nullable_fields,
    spec_of,
    to_panel,
)
from app.scene.nodes import legend_html
from app.scene.schedule import Schedule

Edit = Callable[[dict[str, Any]], None]  # called with the dotted overrides of one edit
SPEEDS = ("0.25x", "0.5x", "1x", "2x", "5x", "10x")
CAMERAS = ("Frame vehicle", "Whole path")  # the camera buttons: the vehicle and the path ahead, or all of it
NOBODY = "nobody"  # the Follow choice that follows no vehicle
RERUN_BUTTONS = ("Run this again", "Stop", "Reset")  # while a job's own config is shown
PRESET_SOURCE = "Values of the preset: edit any; Run starts a job with them."


T = TypeVar("T")


def assign(handle: _GuiInputHandle[T], value: T) -> None:
    """``handle.value = value`` for any input or progress bar, in one place: viser 1.1.1 declares the
    ``value`` setter apart from its getter (a method stands between them), which mypy reads as a
    read-only property."""
    handle.value = value  # type: ignore[misc]


@dataclass
class Actions:
    """What the panel's buttons and edits do (the session provides them)."""

    run: Callable[[], None]
    stop: Callable[[], None]
    reset: Callable[[], None]
    edit: Edit
    preset: Callable[[str], None]
    switching: Callable[[int, int], None]
    replay_load: Callable[[str], None]
    replay_seek: Callable[[float], None]
    replay_play: Callable[[], None]
    follow: Callable[[int | None], None] = field(default=lambda index: None)  # a vehicle's index, or None
    camera: Callable[[str], None] = field(default=lambda view: None)  # one of CAMERAS
    show_vehicle: Callable[[int, bool], None] = field(default=lambda index, on: None)
    rerun: Callable[[], None] = field(default=lambda: None)


class Panel:
    """Per-client GUI (``client.gui``): one tab's edits never reach another tab."""

    def __init__(
        self,
        client: ClientHandle,
        presets: list[str],
        preset: dict[str, Any],
        actions: Actions,
        replay_first: bool = False,
    ) -> None:
        self.gui = client.gui
        self.actions = actions
        self.loading = False  # True while values are set from a preset, so no edit is sent
        self.specs: dict[str, FieldSpec] = {}
        self.inputs: dict[str, GuiInputHandle[Any]] = {}
        info = {f["field"]: f for f in preset["fields"]}
        nullable = nullable_fields(preset.get("json_schema") or {})
        config = preset["config"]
        self.config = validate(config)  # the preset's; the transition shown is computed from it
        gui = self.gui
        gui.configure_theme(
            control_width="large", dark_mode=False, show_logo=False, show_share_button=False, brand_color=(31, 95, 191)
        )
        if replay_first:
            self._add_replay(expand=True)
        with gui.add_folder("Run", expand_by_default=True):  # a replayed job's own config shows here
            self.source = gui.add_markdown(PRESET_SOURCE)
            self.preset = gui.add_dropdown("Preset", presets, initial_value=preset["name"])
            self.controller = gui.add_dropdown(
                "Controller", info["controller"]["choices"], initial_value=config["controller"]
            )
            self.solver = gui.add_dropdown(
                "Solver", info["solver.name"]["choices"], initial_value=config["solver"]["name"]
            )
            self.duration = gui.add_number(
                "Duration (s)", float(config["duration"]), min=0.1, max=600.0, step=0.1, hint="Simulated time"
            )
            steps = round(config["duration"] / config["T"])
            self.k_T1 = gui.add_slider(
                "k_T1", 0, steps, 10, config["allocator"]["k_T1"], hint="Transition starts (sample)"
            )
            self.k_T2 = gui.add_slider(
                "k_T2", 0, steps, 10, config["allocator"]["k_T2"], hint="HMPC fully in charge (sample)"
            )
            self.transition = gui.add_markdown("")
            self.schedule_text = gui.add_markdown("", visible=False)
            self.buttons = buttons = gui.add_button_group("", ("Run", "Stop", "Reset"))
            self.job_buttons = gui.add_button_group("", RERUN_BUTTONS, visible=False)
            self.progress = gui.add_progress_bar(0.0, animated=False)
            self.status = gui.add_markdown("Ready.")
        self._show_transition()
        with gui.add_folder("View", expand_by_default=True):
            self.camera = gui.add_button_group("Camera", CAMERAS)
            self.follow = gui.add_dropdown(
                "Follow", (NOBODY, "vehicle"), initial_value=NOBODY, hint="The camera rides behind this vehicle"
            )
            self.vehicles_folder = gui.add_folder("Vehicles", visible=False)
            self.vehicle_toggles: list[GuiInputHandle[bool]] = []
            self.legend = gui.add_html(legend_html())
        for folder, names in folder_fields(list(info)).items():
            with gui.add_folder(folder, expand_by_default=False):
                for name in names:
                    self._add_field(spec_of(info[name], name in nullable), lookup(config, name))
        with gui.add_folder("Disturbance", expand_by_default=False):
            amplitude = lookup(config, AMPLITUDE)
            self.amplitude = gui.add_slider(
                "amplitude (N, N m)",
                0.0,
                60.0,
                0.5,
                float(max(amplitude)),
                hint="All six axes of Eq. 54 (paper: 10; large: 20)",
            )
        self.charts_folder = gui.add_folder("Live charts", expand_by_default=True)
        if not replay_first:
            self._add_replay(expand=False)

        self.T = float(config["T"])
        buttons.on_click(lambda e: {"Run": actions.run, "Stop": actions.stop, "Reset": actions.reset}[e.target.value]())
        self.job_buttons.on_click(
            lambda e: {RERUN_BUTTONS[0]: actions.rerun, "Stop": actions.stop, "Reset": actions.reset}[e.target.value]()
        )
        self.camera.on_click(lambda e: self._camera(e.target.value))
        self.preset.on_update(lambda _: None if self.loading else actions.preset(self.preset.value))
        self.duration.on_update(lambda _: self._duration())
        self.controller.on_update(lambda _: self._edit({"controller": self.controller.value}))
        self.solver.on_update(lambda _: self._edit({"solver.name": self.solver.value}))
        self.k_T1.on_update(lambda _: self._switching(SWITCHING[0]))
        self.k_T2.on_update(lambda _: self._switching(SWITCHING[1]))
        self.amplitude.on_update(lambda _: self._edit({AMPLITUDE: float(self.amplitude.value)}))
        self.follow.on_update(lambda _: None if self.loading else actions.follow(self._followed()))
        self.shown: dict[str, GuiInputHandle[Any]] = {
            **self.inputs,
            "duration": self.duration,
            "controller": self.controller,
            "solver.name": self.solver,
            SWITCHING[0]: self.k_T1,
            SWITCHING[1]: self.k_T2,
            AMPLITUDE: self.amplitude,
        }
        self.kept: dict[str, Any] = {}  # field -> the value shown for what the job (or next run) keeps
        self.keep(list(self.shown))
        self.schedule: Schedule | None = None  # the shown job's config and edits, while read-only
        self.in_force = 0  # how many of its edits the values shown include

    def _add_replay(self, expand: bool) -> None:
        gui, actions = self.gui, self.actions
        with gui.add_folder("Replay", expand_by_default=expand):
            self.replay_status = gui.add_markdown("Load a finished job or comparison by its id.")
            self.replay_id = gui.add_text("Job or comparison", "", hint="The id of a finished job or comparison")
            load = gui.add_button("Load")
            self.replay_time = gui.add_slider("Time (s)", 0.0, 1.0, 0.01, 0.0, disabled=True)
            self.replay_speed = gui.add_dropdown("Speed", SPEEDS, initial_value="1x")
            self.replay_button = gui.add_button("Play / pause", disabled=True)
        load.on_click(lambda _: actions.replay_load(self.replay_id.value.strip()))
        self.replay_time.on_update(
            lambda _: None if self.loading else actions.replay_seek(float(self.replay_time.value))
        )
        self.replay_button.on_click(lambda _: actions.replay_play())

    # the camera and a comparison's vehicles

    def _camera(self, view: str) -> None:
        self.loading = True
        try:
            assign(self.follow, NOBODY)
        finally:
            self.loading = False
        self.actions.camera(view)

    def _followed(self) -> int | None:
        options = list(self.follow.options)
        return None if self.follow.value == NOBODY else options.index(self.follow.value) - 1

    def set_vehicles(self, labels: list[str]) -> None:
        """One show/hide toggle per vehicle of a comparison, and a Follow choice for each; an empty
        list: the single vehicle of a run (no toggles)."""
        for toggle in self.vehicle_toggles:
            toggle.remove()
        self.vehicle_toggles = []
        self.loading = True
        try:
            assign(self.follow, NOBODY)
            self.follow.options = (NOBODY, *(labels or ["vehicle"]))
        finally:
            self.loading = False
        with self.vehicles_folder:
            for i, label in enumerate(labels):
                toggle = self.gui.add_checkbox(label, True, hint=f"Show {label}'s vehicle, path and label")
                toggle.on_update(self._toggled(i, toggle))
                self.vehicle_toggles.append(toggle)
        self.vehicles_folder.visible = bool(labels)

    def _toggled(self, index: int, toggle: GuiInputHandle[bool]) -> Callable[[Any], None]:
        return lambda _: self.actions.show_vehicle(index, bool(toggle.value))

    # a job's own config, read-only

    def show_job(self, schedule: Schedule, heading: str, rerun: bool = True) -> None:
        """Show a stored job's own config read-only, under ``heading``, with its edit schedule; the
        values shown are those in force at time 0 until :meth:`show_at` moves on. ``rerun``: offer
        "Run this again" (a comparison's config is shown without it)."""
        self.schedule, self.in_force = schedule, 0
        self._show_values(config_to_dict(schedule.config_at(0)))
        if schedule.cfg.name in self.preset.options:
            self.loading = True
            try:
                assign(self.preset, schedule.cfg.name)
            finally:
                self.loading = False
        self.source.content = heading
        self._set_readonly(True, rerun)
        self._show_schedule()

    def show_at(self, t: float) -> None:
        """The values in force at time ``t`` (s) of the shown job's run."""
        schedule = self.schedule
        if schedule is None or not schedule.edits:
            return
        k = round(t / self.T)
        count = schedule.count_at(k)
        if count == self.in_force:
            return
        self.in_force = count
        self._show_values(config_to_dict(schedule.config_at(k)))
        self._show_schedule()

    def _show_schedule(self) -> None:
        schedule = self.schedule
        if schedule is None:
            return
        if not schedule.edits:
            self.schedule_text.content = "**No edits**: these values held for the whole run."
            return
        rows = []
        for i, (edit, changed) in enumerate(schedule.changes()):
            what = ", ".join(
                f"{self._name(name)} {self._shown(name, old)} → {self._shown(name, new)}"
                for name, (old, new) in changed.items()
            )
            state = "**in force**" if i < self.in_force else "later"
            rows.append(f"- t = {edit.k * self.T:.2f} s (k = {edit.k}): {what} ({state})")
        self.schedule_text.content = (
            f"**Edits during the run** ({len(schedule.edits)}); the values above are those in force at the "
            "replay time:\n" + "\n".join(rows)
        )

    def _name(self, field: str) -> str:
        spec = self.specs.get(field)
        return spec.label if spec is not None else field.split(".")[-1]

    def _shown(self, field: str, value: Any) -> str:
        """A config value as the panel shows it (degrees for an attitude bound)."""
        spec = self.specs.get(field)
        if spec is None:
            return f"{value:g}" if isinstance(value, float) else str(value)
        shown = to_panel(spec, value)
        text = f"{shown:g}" if isinstance(shown, float) else str(shown)
        return text + (" deg" if spec.degrees and text else "")

    def _set_readonly(self, on: bool, rerun: bool = True) -> None:
        for handle in (self.preset, *self.shown.values()):
            handle.disabled = on
        self.schedule_text.visible = on
        self.job_buttons.visible = on and rerun
        self.buttons.visible = not (on and rerun)

    @property
    def readonly(self) -> bool:
        return self.schedule is not None

    def keep(self, fields: list[str]) -> None:
        """The values now shown for ``fields`` are what the job keeps (an accepted edit, a run, a preset)."""
        self.kept.update({name: self.shown[name].value for name in fields if name in self.shown})

    def snap_back(self, fields: list[str]) -> dict[str, Any]:
        """Put ``fields`` back to the values the job keeps (box and slider alike); returns them as shown."""
        restored = {name: self.kept[name] for name in fields if name in self.kept}
        self.loading = True
        try:
            for name, value in restored.items():
                assign(self.shown[name], value)
            self._show_transition()
        finally:
            self.loading = False
        return restored

    def _add_field(self, spec: FieldSpec, value: Any) -> None:
        gui, shown = self.gui, to_panel(spec, value)
        hint = f"{spec.description} ({spec.unit})" if spec.unit != "-" else spec.description
        handle: GuiInputHandle[Any]
        if spec.kind == "choice":
            handle = gui.add_dropdown(spec.label, spec.choices, initial_value=shown, hint=hint)
        elif spec.kind == "vector" or spec.nullable:
            handle = gui.add_text(spec.label, shown, hint=f"{hint}; empty: none" if spec.nullable else hint)
        else:
            step = 1 if spec.kind == "int" else _step(shown)
            handle = gui.add_number(spec.label, shown, min=spec.minimum, max=spec.maximum, step=step, hint=hint)
        self.specs[spec.field], self.inputs[spec.field] = spec, handle
        field = spec.field
        handle.on_update(lambda _: self._field_changed(field))

    def _field_changed(self, name: str) -> None:
        try:
            value = from_panel(self.specs[name], self.inputs[name].value)
        except ValueError as exc:
            self.snap_back([name])
            self.status.content = f"**Refused: {exc}**; kept {self.kept[name]}"
            return
        self._edit({name: value})

    def _edit(self, overrides: dict[str, Any]) -> None:
        if not self.loading:
            self.actions.edit(overrides)

    def _duration(self) -> None:
        steps = round(float(self.duration.value) / self.T)
        self.k_T1.max = self.k_T2.max = max(steps, 1)
        self._edit({"duration": float(self.duration.value)})

    def _switching(self, moved: str) -> None:
        k1, k2 = int(self.k_T1.value), int(self.k_T2.value)
        if self.loading:
            self._show_transition()
            return
        if k2 < k1:  # refused here: k_T2 must not be before k_T1 (Eq. 29)
            asked = k1 if moved == SWITCHING[0] else k2
            kept = self.snap_back([moved])[moved]
            self.status.content = (
                f"**Refused: {moved.split('.')[1]} = {asked}** would put k_T2 before k_T1; kept {kept}."
            )
            return
        self._show_transition()
        self.actions.switching(k1, k2)
        self.actions.edit({SWITCHING[0]: k1, SWITCHING[1]: k2})

    def _show_transition(self) -> None:
        k1, k2 = int(self.k_T1.value), int(self.k_T2.value)
        if k2 < k1:
            self.transition.content = "**k_T2 must not be before k_T1**"
            return
        try:
            cfg = apply_overrides(
                self.config, {"duration": float(self.duration.value), SWITCHING[0]: k1, SWITCHING[1]: k2}
            )
        except ConfigError as exc:
            self.transition.content = f"**{exc}**"
            return
        when = (
            f"from where the vehicle enters the signal range ({cfg.allocator.signal_range:g} m of the station; "
            "allocator.trigger = range: k_T1 itself is not used)"
            if cfg.allocator.trigger == "range"
            else f"from t = {k1 * cfg.T:.2f} s to {k2 * cfg.T:.2f} s"
        )
        self.transition.content = (
            f"Prescribed transition T~ = T (k_T2 − k_T1) = **{cfg.prescribed_transition_s:.2f} s** (Eq. 31), {when}"
        )

    def load(self, preset: dict[str, Any]) -> None:
        """Show ``preset``'s values, editable (no edits are sent while loading)."""
        self.schedule = None
        self._show_values(preset["config"])
        self.loading = True
        try:
            assign(self.preset, preset["name"])
        finally:
            self.loading = False
        self.source.content = PRESET_SOURCE
        self._set_readonly(False)

    def _show_values(self, config: dict[str, Any]) -> None:
        """Show the values of ``config`` (a full config tree; no edits are sent while showing them)."""
        self.config = validate(config)
        self.loading = True
        try:
            self.T = float(config["T"])
            steps = round(config["duration"] / config["T"])
            assign(self.duration, float(config["duration"]))
            self.k_T1.max = self.k_T2.max = steps
            assign(self.k_T1, config["allocator"]["k_T1"])
            assign(self.k_T2, config["allocator"]["k_T2"])
            assign(self.controller, config["controller"])
            assign(self.solver, config["solver"]["name"])
            assign(self.amplitude, float(max(lookup(config, AMPLITUDE))))
            for name, handle in self.inputs.items():
                assign(handle, to_panel(self.specs[name], lookup(config, name)))
            self._show_transition()
        finally:
            self.loading = False
        self.keep(list(self.shown))

    def overrides(self) -> dict[str, Any]:
        """Every value the panel edits, as dotted overrides of the preset (a ValueError if one is unreadable)."""
        out: dict[str, Any] = {name: from_panel(self.specs[name], h.value) for name, h in self.inputs.items()}
        out.update(
            {
                "duration": float(self.duration.value),
                "controller": self.controller.value,
                "solver.name": self.solver.value,
                SWITCHING[0]: int(self.k_T1.value),
                SWITCHING[1]: int(self.k_T2.value),
                AMPLITUDE: float(self.amplitude.value),
            }
        )
        return out

    def speed(self) -> float:
        return float(self.replay_speed.value.rstrip("x"))


def _step(value: Any) -> float:
    """An input step two decades below the value's magnitude."""
    magnitude = abs(float(value))
    return 10.0 ** (math.floor(math.log10(magnitude)) - 2) if magnitude > 0 else 0.001
