"""One browser tab of the 3D scene: its panel, its scene nodes, its job, and its replay.

A session runs its job as an ordinary job of the service and follows the job's websocket frames
on a thread of its own. Edits during a run go to the job as live updates; when the service says a
field needs a restart, the session cancels the job and submits a new one with the panel's values,
and says so in a notification; a refused edit snaps back to the value the job keeps.

A replay shows a finished job, with its own config read-only in the panel (the values in force at
the replay time, its edit schedule, and "Run this again", which re-runs it as a new job), or a
finished comparison with one vehicle per controller in its own colour, moved together by one time
slider, each vehicle labelled (labels laid out so that none covers another), shown or hidden, and
followed by the camera at will.

The camera starts on the vehicle and the part of the path ahead of it, and moves along with them
(keeping the viewer's own angle and zoom); "Whole path" shows all of it; Follow rides behind one
vehicle.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

import numpy as np
from viser import ClientHandle

from app.config.loader import ConfigError, apply_overrides, validate
from app.config.schema import RunConfig
from app.messages import ACTIVE, FinalMessage, Frame
from app.report.frames import frames_from_columns
from app.scene.camera import DEFAULT_SIZE, DIRECTION, FOV, View, current_part, framed, framing, place, slide
from app.scene.charts import LiveCharts, OverlayCharts
from app.scene.client import JobError, JobService
from app.scene.nodes import (
    PALETTE,
    SceneNodes,
    Vehicle,
    hex_rgb,
    legend_html,
    planned_switching,
    run_switching,
    vehicle_reach,
)
from app.scene.panel import CAMERAS, Actions, Panel, assign
from app.scene.replay import Track, track_from_series
from app.scene.schedule import Schedule

DEFAULT_PRESET = "case2"
TRAIL_EVERY = 10  # frames between trail redraws (software-rendering browsers are slow)
REPLAY_POINTS = 3000  # most samples loaded for a replay
REPLAY_FPS = 25.0
REPLAY_TRAIL = 1500  # most trail points per vehicle in a replay
REPLAY_TRAIL_S = 0.2  # while playing, trails are redrawn at most this often (the poses every frame)
FOLLOW_OFFSET = np.array([-4.0, -4.0, 2.5])  # camera offset from the vehicle when following (m)
CAMERA_STEP = 0.01  # m: the camera moves along with the vehicle when its aim moved at least this much
START_POLL_S = 0.5  # how often a job is asked what it waits for, until its first frame
TURNED = 1e-4  # 1 - cos of the angle between the camera's direction and ours: the viewer turned it


class Session:
    """The state of one client; every viser call goes to ``client.scene`` / ``client.gui`` only."""

    def __init__(self, client: ClientHandle, jobs: JobService, replay_first: bool = False) -> None:
        self.client = client
        self.jobs = jobs
        self.lock = threading.RLock()
        self.job_id: str | None = None
        self.generation = 0  # bumped when the followed job changes: old stream threads stop
        self.camera_mode = CAMERAS[0]  # or CAMERAS[1], the whole path
        self.followed: int | None = None  # the index of the vehicle the camera rides behind
        self.k_now = 0  # the sample shown now (the vehicle's), which decides the path's current part
        self.fired_at: int | None = None  # the sample the followed run's transition started at, once a frame shows it
        self.view = View(np.array([10.0, -10.0, -5.0]), np.zeros(3), np.array([0.0, 0.0, 1.0]), FOV, *DEFAULT_SIZE)
        self.direction = DIRECTION  # the viewer's angle: ours, until they turn the camera themselves
        self.shown_job: str | None = None  # the job whose own config the panel shows (read-only)
        self.replay: list[tuple[Track, Vehicle]] = []  # what the time slider moves
        self.overlay: OverlayCharts | None = None  # the charts of a comparison replay
        self.trail_at = 0.0  # when the replay's trails were last redrawn
        self.playing = False
        names = jobs.presets()
        self.preset_name = DEFAULT_PRESET if DEFAULT_PRESET in names else names[0]
        self.preset = jobs.preset(self.preset_name)
        actions = Actions(
            run=self.run,
            stop=self.stop,
            reset=self.reset,
            edit=self.edit,
            preset=self.choose_preset,
            switching=self.switching,
            replay_load=self.load_replay,
            replay_seek=self.seek,
            replay_play=self.toggle_play,
            follow=self.set_follow,
            camera=self.set_camera,
            show_vehicle=self.show_vehicle,
            rerun=self.rerun,
        )
        self.panel = Panel(client, names, self.preset, actions, replay_first=replay_first)
        with self.panel.charts_folder:
            self.charts = LiveCharts(client.gui)
        self.nodes = SceneNodes(client)
        client.camera.fov = FOV
        client.camera.on_update(self._camera_moved)
        self.show_config(self.config())

    # the config the panel describes

    def config(self) -> RunConfig:
        """The preset with the panel's values; a ConfigError names the field if one is invalid."""
        return apply_overrides(validate(self.preset["config"]), self.panel.overrides())

    def show_config(self, cfg: RunConfig, replay: list[tuple[Track, Vehicle]] | None = None) -> None:
        """Draw ``cfg``'s world, the vehicle at its start (each of a ``replay`` at its track's), and aim
        the camera as chosen."""
        self.nodes.draw_world(cfg)
        for track, vehicle in replay or []:
            vehicle.pose(track.eta_at(0.0))
        self.k_now = 0
        self.fired_at = None
        self.charts.set_bounds(_bounds(cfg.constraints.search), _bounds(cfg.constraints.docking))
        if self.followed is None:
            self._frame(self.camera_mode)
        self._aim()

    # the camera

    def _camera_moved(self, camera: Any) -> None:
        """The browser moved its camera (the viewer, or our own move echoed): remember it and re-lay
        the labels; if the viewer turned it, their angle is the one the camera keeps from now on."""
        view = View(
            np.asarray(camera.position, dtype=np.float64),
            np.asarray(camera.look_at, dtype=np.float64),
            np.asarray(camera.up_direction, dtype=np.float64),
            float(camera.fov),
            float(camera.image_width) or DEFAULT_SIZE[0],
            float(camera.image_height) or DEFAULT_SIZE[1],
        )
        turned = 1.0 - float(np.dot(view.axes()[0], self.view.axes()[0]))
        if turned > TURNED and self.followed is None:
            self.direction = framed(view)[0]
        self.view = view
        self.nodes.place_labels(self.view)

    def _set_view(self, view: View) -> None:
        self.view = view
        with self.client.atomic():  # position first: viser keeps the orientation when it moves the camera
            self.client.camera.position = tuple(view.position)
            self.client.camera.look_at = tuple(view.look_at)

    def _framed_points(self, whole: bool) -> np.ndarray:
        """What the camera frames: the shown vehicles and the path's current part, or the whole path."""
        path = self.nodes.reference if whole else current_part(self.nodes.reference, self.k_now)
        shown = [v.position for v in self.nodes.vehicles() if v.shown]
        return np.vstack([path, *shown]) if shown else path

    def _frame(self, mode: str) -> None:
        """Put the camera, from the side and above, on the vehicle and the path ahead, or on the whole path."""
        self.camera_mode, self.direction = mode, DIRECTION
        frame = framing(self._framed_points(mode == CAMERAS[1]), vehicle_reach())
        self._set_view(place(frame, DIRECTION, self.view.fov, self.view.width, self.view.height))

    def _aim(self) -> None:
        """Move the camera with what it shows (behind the followed vehicle, or along the path's current
        part), then lay out the vehicles' labels for the view."""
        vehicles = self.nodes.vehicles()
        if self.followed is not None and self.followed < len(vehicles):
            self._chase(vehicles[self.followed].eta)
        elif self.camera_mode == CAMERAS[0]:
            centre = framing(self._framed_points(False), vehicle_reach()).centre
            moved = slide(self.view, centre, self.direction)
            if np.linalg.norm(moved.look_at - self.view.look_at) >= CAMERA_STEP:
                self._set_view(moved)
        self.nodes.place_labels(self.view)

    def _chase(self, eta: np.ndarray) -> None:
        """The camera behind and above the vehicle at ``eta``, looking at it."""
        psi = eta[5]
        c, s = math.cos(psi), math.sin(psi)
        offset = np.array(
            [c * FOLLOW_OFFSET[0] - s * FOLLOW_OFFSET[1], s * FOLLOW_OFFSET[0] + c * FOLLOW_OFFSET[1], FOLLOW_OFFSET[2]]
        )
        self._set_view(
            View(eta[:3] + offset, np.asarray(eta[:3]), self.view.up, self.view.fov, self.view.width, self.view.height)
        )

    def set_camera(self, mode: str) -> None:
        """A camera button: the vehicle and the path ahead, or the whole path (following nobody)."""
        self.set_follow(None, frame=False)
        self._frame(mode)
        self._aim()

    def set_follow(self, index: int | None, frame: bool = True) -> None:
        """Ride behind vehicle ``index``, or (None) go back to the chosen camera."""
        self.followed = index
        self.nodes.set_follow(index is not None)
        if index is None and frame:
            self._frame(self.camera_mode)
        self._aim()

    def show_vehicle(self, index: int, on: bool) -> None:
        """A comparison's vehicle ``index`` shown or hidden, with its path and label."""
        vehicles = self.nodes.fleet
        if index < len(vehicles):
            vehicles[index].set_shown(on)
            self.nodes.place_labels(self.view)

    def notify(self, title: str, body: str, color: str = "blue") -> None:
        self.client.add_notification(title, body, auto_close_seconds=6.0, color=color)  # type: ignore[call-overload]

    # panel actions

    def choose_preset(self, name: str) -> None:
        with self.lock:
            self.stop_replay()
            self.preset_name, self.preset = name, self.jobs.preset(name)
            self.panel.load(self.preset)
            self.show_config(self.config())
            self.charts.clear()

    def run(self) -> None:
        """Submit the panel's config as a new job and follow it."""
        with self.lock:
            if self.panel.readonly:
                self.notify(
                    "The panel shows a stored config",
                    "Its values are read-only: Reset to edit the preset's values, then Run.",
                    "yellow",
                )
                return
            try:
                overrides = self.panel.overrides()
                cfg = apply_overrides(validate(self.preset["config"]), overrides)
            except (ValueError, ConfigError) as exc:
                self.notify("Cannot run", str(exc), "red")
                return
            if self.job_id is not None:
                self.jobs.cancel(self.job_id)
            try:
                job_id = self.jobs.submit(self.preset_name, overrides)
            except JobError as exc:
                self.notify("The job service refused the run", exc.fields(), "red")
                return
            self.panel.keep(list(overrides))
            self._start(job_id, cfg)

    def rerun(self) -> None:
        """Re-run the job whose own config the panel shows, as a new job (the original stays as it was), and follow it."""
        with self.lock:
            original = self.shown_job
            if original is None or self.panel.schedule is None:
                return
            if self.job_id is not None:
                self.jobs.cancel(self.job_id)
            try:
                job_id = self.jobs.rerun(original)
            except JobError as exc:
                self.notify("Cannot run this again", f"job {original[:8]}: {exc.fields()}", "red")
                return
            self.shown_job = job_id
            self.panel.show_job(self.panel.schedule, job_heading(job_id, self.panel.config.name, rerun_of=original))
            self._start(job_id, self.panel.schedule.config_at(0))

    def _start(self, job_id: str, cfg: RunConfig) -> None:
        """Follow the new job ``job_id`` of ``cfg`` on a thread of its own (under the lock)."""
        self.stop_replay()
        self.job_id = job_id
        self.generation += 1
        generation = self.generation
        self.show_config(cfg)
        self.charts.clear()
        assign(self.panel.progress, 0.0)
        self.panel.status.content = running_status(job_id, cfg)
        threading.Thread(
            target=self._follow, args=(job_id, generation, cfg), daemon=True, name=f"scene-job-{job_id[:8]}"
        ).start()

    def stop(self) -> None:
        with self.lock:
            if self.job_id is not None:
                self.jobs.cancel(self.job_id)
                self.panel.status.content = f"Stopping job `{self.job_id[:8]}`…"

    def reset(self) -> None:
        """Stop the job, restore the preset's values and the start of the scene."""
        self.stop()
        with self.lock:
            self.generation += 1
            self.job_id = None
            self.shown_job = None
            self.stop_replay()
            self.panel.load(self.preset)
            self.show_config(self.config())
            self.charts.clear()
            assign(self.panel.progress, 0.0)
            self.panel.status.content = "Ready."

    def edit(self, overrides: dict[str, Any]) -> None:
        """An edit in the panel: a live update of the running job, or a restart if it cannot take it."""
        with self.lock:
            job_id = self.job_id
        if job_id is None:
            self.panel.keep(list(overrides))
            self.panel.status.content = f"Changed {', '.join(overrides)}: used by the next run."
            return
        try:
            answer = self.jobs.update(job_id, overrides)
        except JobError as exc:
            if exc.status == 409:  # the job has just ended: the edit stays in the panel for the next run
                self.panel.keep(list(overrides))
                return
            kept = self.panel.snap_back(list(overrides))
            shown = ", ".join(f"{name.split('.')[-1]} = {value}" for name, value in kept.items())
            self.panel.status.content = f"**Edit refused**: {exc.fields()}. The job keeps {shown}."
            self.notify("Edit refused", f"{exc.fields()}; the job keeps {shown}", "red")
            return
        self.panel.keep(list(overrides))
        fields = ", ".join(overrides)
        if answer.sent:
            self.panel.status.content = f"Applied from the next step: {fields}"
            self.notify("Live edit applied", f"{fields} (recorded in the job's events)", "green")
        else:
            self.notify(
                "Run restarted",
                f"{', '.join(answer.restart)} cannot change during a run; the job was restarted with the new values.",
                "yellow",
            )
            self.run()

    def switching(self, k_T1: int, k_T2: int) -> None:
        """Move the transition zone along the path as k_T1/k_T2 change (under the range trigger: where
        the path enters the signal range, k_T2 - k_T1 long), until the run shows where it started."""
        if k_T2 < k_T1 or (self.fired_at is not None and (self.job_id is not None or self.replay)):
            return  # the path shows where the run's transition started
        try:
            cfg = self.config()
        except ConfigError:
            return
        self.nodes.set_switching(*planned_switching(cfg, self.nodes.reference, self.nodes.station))

    # following a job

    def _follow(self, job_id: str, generation: int, cfg: RunConfig) -> None:
        count = 0
        started = threading.Event()  # the first frame came: the job runs its samples
        threading.Thread(
            target=self._watch_start,
            args=(job_id, generation, cfg, started),
            daemon=True,
            name=f"scene-start-{job_id[:8]}",
        ).start()
        try:
            for message in self.jobs.frames(job_id):
                if generation != self.generation:
                    return
                if not started.is_set():  # no longer queued or compiling
                    started.set()
                    self.panel.status.content = running_status(job_id, cfg)
                if message["type"] == "final":
                    self._finished(job_id, message, cfg)
                    return
                self.show_frame(message, cfg)
                count += 1
                if count % TRAIL_EVERY == 0:
                    self.nodes.show_trail()
        except Exception as exc:  # noqa: BLE001 - a lost stream ends this view of the job, not the session
            if generation == self.generation:
                self.panel.status.content = f"Lost the job's stream: {exc}"
        finally:
            started.set()

    def _watch_start(self, job_id: str, generation: int, cfg: RunConfig, started: threading.Event) -> None:
        """Until the job's first frame, say what it waits for: a free worker, or its native code
        being built (JobPublic.compiling: the first run of a configuration in a worker)."""
        while not started.wait(START_POLL_S) and generation == self.generation:
            try:
                job = self.jobs.job(job_id)
            except JobError:
                return
            if job["status"] not in ACTIVE:
                return
            text = start_status(job) or running_status(job_id, cfg)
            if not started.is_set() and generation == self.generation and self.panel.status.content != text:
                self.panel.status.content = text

    def show_frame(self, frame: Frame, cfg: RunConfig) -> None:
        """One live frame of a run of ``cfg``: the vehicle, its trail (and, navigating acoustically, the
        estimate beside it), the signal-range sphere; the path's phases from where the transition started."""
        eta = np.asarray([math.nan if v is None else v for v in frame["eta"]], dtype=np.float64)
        if not np.all(np.isfinite(eta)):
            return
        estimate = None
        if cfg.navigation.kind == "acoustic" and frame.get("eta_hat"):
            estimate = np.asarray([math.nan if v is None else v for v in frame["eta_hat"][:3]], dtype=np.float64)
        self.nodes.pose(eta, frame.get("act"))
        self.nodes.add_trail(eta[:3], estimate)
        self.charts.push(frame)
        assign(self.panel.progress, min(100.0, 100.0 * frame["t"] / cfg.duration))
        self.k_now = round(frame["t"] / self.panel.T)
        if cfg.allocator.trigger == "range" and frame["phase"] > 0 and self.fired_at is None:  # the trigger fired
            self.fired_at = self.k_now
            self.nodes.set_switching(*run_switching(cfg, self.k_now, cfg.steps))
        self.nodes.light_signal(eta[:3])
        self.panel.show_at(frame["t"])
        self._aim()

    def _finished(self, job_id: str, final: FinalMessage, cfg: RunConfig) -> None:
        self.nodes.show_trail()
        self.charts.draw()
        metrics = final.get("metrics") or {}
        k_T1_used = metrics.get("k_T1_used")
        if cfg.allocator.trigger == "range" and isinstance(k_T1_used, int) and k_T1_used != self.fired_at:
            # exactly where it fired (the frames are sparser than the samples)
            self.fired_at = k_T1_used
            self.nodes.set_switching(*run_switching(cfg, k_T1_used, cfg.steps))
        self.nodes.mark_crossing(dict(metrics))
        settle = metrics.get("settling_time_s")
        text = f"Job `{job_id[:8]}` {final['status']}"
        if settle is not None:
            text += f": settled in {settle:.2f} s, final error {metrics.get('final_error_m', math.nan):.3f} m"
        with self.lock:
            if self.job_id == job_id:
                self.job_id = None
            self.panel.status.content = text
            if final["status"] == "succeeded":
                assign(self.panel.progress, 100.0)
            assign(self.panel.replay_id, job_id)

    # replay of a finished job or comparison

    def load_replay(self, replay_id: str, play: bool = False, comparison: bool = False) -> None:
        """A finished comparison's runs, or a finished job's (a comparison if no job has that id), into
        the replay; the time slider and Play then move through it, at once if ``play``."""
        if not replay_id:
            return
        if comparison:
            loaded = self.load_comparison(replay_id)
        else:
            try:
                self.jobs.job(replay_id)
                loaded = self.load_job(replay_id)
            except JobError as exc:
                if exc.status != 404:
                    self.notify("Cannot replay", f"{replay_id}: {exc}", "red")
                    return
                loaded = self.load_comparison(replay_id)
        if loaded and play and not self.playing:
            self.toggle_play()

    def _track(self, job_id: str, label: str) -> tuple[Schedule, Track, dict[str, list[Any]]]:
        """A finished job's config and edits, its track and its series (thinned to REPLAY_POINTS samples at most)."""
        schedule = Schedule(validate(self.jobs.config(job_id)))
        every = max(1, math.ceil(schedule.cfg.steps / REPLAY_POINTS))
        data = self.jobs.timeseries(job_id, every)
        return schedule, track_from_series(label, job_id, data), data

    def load_job(self, job_id: str) -> bool:
        """A finished job into the replay, its own config (read-only) and edit schedule in the panel."""
        try:
            job = self.jobs.job(job_id)
            schedule, track, data = self._track(job["id"], job["controller"])
        except (JobError, ConfigError) as exc:
            self.notify("Cannot replay", f"job {job_id}: {exc}", "red")
            return False
        cfg = schedule.config_at(0)
        metrics = job.get("metrics") or {}
        with self.lock:
            self.stop_replay()
            self._start_replay(cfg, [(track, self.nodes.vehicle)])
            if metrics.get("samples"):  # the phases as the run had them (the range trigger's sample, edits of k_T1)
                self.fired_at = metrics.get("k_T1_used")
                self.nodes.set_switching(*run_switching(schedule.config_at(cfg.steps), self.fired_at, cfg.steps))
            self.nodes.mark_crossing(metrics)
            self.shown_job = job["id"]
            self.panel.show_job(
                schedule, job_heading(job["id"], cfg.name, job.get("rerun_of"), job.get("reruns") or [])
            )
            self.charts.clear()
            for frame in frames_from_columns(data):
                self.charts.push(frame)
            self.charts.draw()
            assign(self.panel.replay_id, job["id"])
            self.panel.replay_status.content = self.panel.status.content = (
                f"Replay of job `{job['id'][:8]}` ({cfg.name}, {cfg.controller}): {track.end:.1f} s"
            )
        self.seek(0.0)
        return True

    def load_comparison(self, comparison_id: str) -> bool:
        """One vehicle per controller of a finished comparison, each in the dashboard's colour for
        its place in the comparison, with the error and attitude charts overlaid."""
        try:
            comparison = self.jobs.comparison(comparison_id)
        except JobError as exc:
            self.notify(
                "Cannot replay",
                f"{comparison_id}: {exc.fields() if exc.status != 404 else 'no such job or comparison'}",
                "red",
            )
            return False
        if comparison["status"] != "done":
            self.notify("Not finished yet", f"comparison {comparison_id[:8]} is {comparison['status']}", "yellow")
            return False
        loaded: list[tuple[RunConfig, Track, str]] = []
        missing: list[str] = []  # jobs without a stored run (interrupted, cancelled early) have no vehicle
        schedules: list[Schedule] = []
        for i, job in enumerate(comparison["jobs"]):
            try:
                schedule, track, _ = self._track(job["id"], job["controller"])
            except (JobError, ConfigError):
                missing.append(f"{job['controller']} ({job['status']})")
                continue
            if len(track.t):
                loaded.append((schedule.config_at(0), track, PALETTE[i % len(PALETTE)]))
                schedules.append(schedule)
        if not loaded:
            self.notify("Cannot replay", f"comparison {comparison_id[:8]} has no stored run", "red")
            return False
        cfg = loaded[0][0]
        with self.lock:
            self.stop_replay()
            fleet = self.nodes.show_fleet([(track.label, hex_rgb(color)) for _, track, color in loaded])
            self.panel.set_vehicles([track.label for _, track, _ in loaded])
            self._start_replay(cfg, [(track, vehicle) for (_, track, _), vehicle in zip(loaded, fleet, strict=True)])
            self.shown_job = None
            self.panel.show_job(
                schedules[0],
                f"**Comparison `{comparison_id[:8]}`: the config of its {loaded[0][1].label} run** "
                f"({cfg.name}), read-only; the other runs differ in their controller.",
                rerun=False,
            )
            self.charts.clear()
            self.charts.set_visible(False)
            with self.panel.charts_folder:
                self.overlay = OverlayCharts(
                    self.client.gui, [t for _, t, _ in loaded], [c for _, _, c in loaded], self.charts.bounds
                )
            self.panel.legend.content = legend_html([(track.label, hex_rgb(color)) for _, track, color in loaded])
            assign(self.panel.replay_id, comparison_id)
            labels = ", ".join(track.label for _, track, _ in loaded)
            end = max(track.end for _, track, _ in loaded)
            self.panel.replay_status.content = self.panel.status.content = (
                f"Replay of comparison `{comparison_id[:8]}` ({cfg.name}): "
                f"{len(loaded)} vehicles ({labels}), {end:.1f} s"
                + (f"; no stored run for {', '.join(missing)}" if missing else "")
            )
        self.seek(0.0)
        return True

    def _start_replay(self, cfg: RunConfig, replay: list[tuple[Track, Vehicle]]) -> None:
        """Show ``cfg``'s world and make ``replay`` what the time slider moves (under the lock, after
        :meth:`stop_replay`)."""
        self.generation += 1
        self.show_config(cfg, replay)
        self.replay = replay
        self.panel.loading = True
        self.panel.replay_time.max = max(track.end for track, _ in replay) or 1.0
        assign(self.panel.replay_time, 0.0)
        self.panel.loading = False
        self.panel.replay_time.disabled = self.panel.replay_button.disabled = False

    def seek(self, t: float) -> None:
        """Every replayed vehicle at replay time ``t``, with its path so far; the charts' cursor at ``t``."""
        replay = self.replay
        if not replay:
            return
        trails = not self.playing or time.monotonic() - self.trail_at >= REPLAY_TRAIL_S
        if trails:
            self.trail_at = time.monotonic()
        for track, vehicle in replay:
            vehicle.pose(track.eta_at(t))
            if trails:
                vehicle.set_trail(track.path_until(t), REPLAY_TRAIL, track.estimate_until(t))
        charts = self.overlay or self.charts
        charts.move_cursor(t, force=not self.playing)
        self.nodes.light_signal(replay[0][0].eta_at(t)[:3])
        self.k_now = round(t / self.panel.T)
        self.panel.show_at(t)
        self._aim()

    def toggle_play(self) -> None:
        with self.lock:
            if self.playing:
                self.playing = False
                return
            if not self.replay:
                return
            self.playing = True
        threading.Thread(target=self._play, args=(self.generation,), daemon=True, name="scene-replay").start()

    def _play(self, generation: int) -> None:
        replay = self.replay
        if not replay:
            return
        end = max(track.end for track, _ in replay)
        t = float(self.panel.replay_time.value)
        if t >= end:
            t = 0.0
        last = time.monotonic()
        while self.playing and t < end and generation == self.generation:
            time.sleep(1.0 / REPLAY_FPS)
            now = time.monotonic()
            t = min(end, t + (now - last) * self.panel.speed())
            last = now
            self.panel.loading = True
            assign(self.panel.replay_time, t)
            self.panel.loading = False
            self.seek(t)
        self.playing = False
        self.seek(t)  # the trails and the cursor exactly where the replay stopped

    def stop_replay(self) -> None:
        """No replay: the single vehicle and the live charts are back, and the slider is off."""
        self.playing = False
        self.replay = []
        if self.overlay is not None:
            self.overlay.remove()
            self.overlay = None
            self.nodes.show_fleet([])
            self.panel.set_vehicles([])
            self.followed = None
            self.nodes.set_follow(False)
            self.charts.set_visible(True)
            self.panel.legend.content = legend_html()
        self.charts.cursor = None
        self.panel.replay_time.disabled = self.panel.replay_button.disabled = True

    def close(self) -> None:
        """The tab went away: stop following (its job runs on, as any job)."""
        self.generation += 1
        self.playing = False


def start_status(job: dict[str, Any]) -> str | None:
    """What an active job that has sent no frame yet waits for, for the panel's status: a worker, or
    its native code; None when it waits for neither."""
    short = f"`{job['id'][:8]}`"
    if job["status"] == "queued":
        return f"Job {short} is queued: it starts when a worker is free."
    compiling = job.get("compiling")
    if not compiling:
        return None
    return (
        f"Job {short}: **compiling native code for this configuration (first run only)**, "
        f"{compiling['built']} of {compiling['total']} libraries built."
    )


def running_status(job_id: str, cfg: RunConfig) -> str:
    return f"Running job `{job_id[:8]}` ({cfg.controller}, {cfg.solver.name})"


def job_heading(job_id: str, scenario: str, rerun_of: str | None = None, reruns: list[str] | None = None) -> str:
    """The panel's heading for a stored job's own config, with the jobs it re-runs and that re-run it."""
    text = f"**Job `{job_id[:8]}`: its own config** ({scenario}), read-only."
    if rerun_of:
        text += f" A rerun of `{rerun_of[:8]}`."
    if reruns:
        text += f" Run again as {', '.join(f'`{r[:8]}`' for r in reruns)}."
    return text


def _bounds(b: Any) -> dict[str, float]:
    return {k: getattr(b, k) for k in ("roll_min", "roll_max", "pitch_min", "pitch_max")}
