"""One browser tab of the 3D scene: its panel, its scene nodes, its job, and its replay.

A session runs its job as an ordinary job of the service and follows the job's websocket frames
on a thread of its own. Edits during a run go to the job as live updates; when the service says a
field needs a restart, the session cancels the job and submits a new one with the panel's values,
and says so in a notification; a refused edit snaps back to the value the job keeps.

A replay shows a finished job, or a finished comparison with one vehicle per controller in its
own colour, moved together by one time slider.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

import numpy as np
from viser import ClientHandle

from app.api.frames import frames_from_columns
from app.config.loader import ConfigError, apply_overrides, validate
from app.config.schema import RunConfig
from app.messages import FinalMessage, Frame
from app.scene.charts import LiveCharts, OverlayCharts
from app.scene.client import JobError, JobService
from app.scene.nodes import PALETTE, SceneNodes, Vehicle, hex_rgb, legend_html
from app.scene.panel import Actions, Panel, assign
from app.scene.replay import Track, track_from_series

DEFAULT_PRESET = "case2"
TRAIL_EVERY = 10  # frames between trail redraws (software-rendering browsers are slow)
REPLAY_POINTS = 3000  # most samples loaded for a replay
REPLAY_FPS = 25.0
REPLAY_TRAIL = 1500  # most trail points per vehicle in a replay
REPLAY_TRAIL_S = 0.2  # while playing, trails are redrawn at most this often (the poses every frame)
FOLLOW_OFFSET = np.array([-4.0, -4.0, 2.5])  # camera offset from the vehicle when following (m)
OVERVIEW_DIRECTION = np.array([0.75, -0.6, 0.28])  # from the path's centre towards the overview camera
OVERVIEW_DISTANCE = 1.1  # camera distance in path diagonals
OVERVIEW_LEAST = 14.0  # m: the diagonal used for shorter paths, so the (drawn 4.8 m) vehicles fit in view
SURFACE_CLEARANCE = 0.5  # m: the overview camera stays this far below the sea surface


class Session:
    """The state of one client; every viser call goes to ``client.scene`` / ``client.gui`` only."""

    def __init__(self, client: ClientHandle, jobs: JobService, replay_first: bool = False) -> None:
        self.client = client
        self.jobs = jobs
        self.lock = threading.RLock()
        self.job_id: str | None = None
        self.generation = 0  # bumped when the followed job changes: old stream threads stop
        self.following = False
        self.replay: list[tuple[Track, Vehicle]] = []  # what the time slider moves
        self.overlay: OverlayCharts | None = None  # the charts of a comparison replay
        self.trail_at = 0.0  # when the replay's trails were last redrawn
        self.last_eta = np.zeros(6)  # the pose of the (first) vehicle on screen, for the follow camera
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
        )
        self.panel = Panel(client, names, self.preset, actions, replay_first=replay_first)
        with self.panel.charts_folder:
            self.charts = LiveCharts(client.gui)
        self.nodes = SceneNodes(client)
        self.show_config(self.config())

    # the config the panel describes

    def config(self) -> RunConfig:
        """The preset with the panel's values; a ConfigError names the field if one is invalid."""
        return apply_overrides(validate(self.preset["config"]), self.panel.overrides())

    def show_config(self, cfg: RunConfig) -> None:
        """Draw ``cfg``'s world and look at it from the side and above (unless following the vehicle)."""
        self.nodes.draw_world(cfg)
        self.last_eta = np.asarray(cfg.initial.eta0, dtype=np.float64)
        self.charts.set_bounds(_bounds(cfg.constraints.search), _bounds(cfg.constraints.docking))
        if not self.following:
            self._overview()

    def _overview(self) -> None:
        """The camera on the whole path, from the side and above but under the sea surface."""
        reference = self.nodes.reference
        lo, hi = reference.min(axis=0), reference.max(axis=0)
        centre = (lo + hi) / 2
        direction = OVERVIEW_DIRECTION / np.linalg.norm(OVERVIEW_DIRECTION)
        position = centre + OVERVIEW_DISTANCE * max(float(np.linalg.norm(hi - lo)), OVERVIEW_LEAST) * direction
        position[2] = min(position[2], -SURFACE_CLEARANCE)  # look at the dive from under the sea surface
        with self.client.atomic():
            self.client.camera.position = tuple(position)
            self.client.camera.look_at = tuple(centre)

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
            self.stop_replay()
            self.job_id = job_id
            self.generation += 1
            generation = self.generation
            self.show_config(cfg)
            self.charts.clear()
            assign(self.panel.progress, 0.0)
            self.panel.keep(list(overrides))
            self.panel.status.content = f"Running job `{job_id[:8]}` ({cfg.controller}, {cfg.solver.name})"
        threading.Thread(
            target=self._follow, args=(job_id, generation, cfg.duration), daemon=True, name=f"scene-job-{job_id[:8]}"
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
        """Move the transition zone along the path as k_T1/k_T2 change."""
        if k_T2 >= k_T1:
            self.nodes.set_switching(k_T1, k_T2)

    def set_follow(self, on: bool) -> None:
        """Follow the (first) vehicle from where it is now, or go back to the overview."""
        self.following = on
        self.nodes.set_follow(on)
        if on:
            self._camera(self.last_eta)
        else:
            self._overview()

    # following a job

    def _follow(self, job_id: str, generation: int, duration: float) -> None:
        count = 0
        try:
            for message in self.jobs.frames(job_id):
                if generation != self.generation:
                    return
                if message["type"] == "final":
                    self._finished(job_id, message)
                    return
                self.show_frame(message, duration)
                count += 1
                if count % TRAIL_EVERY == 0:
                    self.nodes.show_trail()
        except Exception as exc:  # noqa: BLE001 - a lost stream ends this view of the job, not the session
            if generation == self.generation:
                self.panel.status.content = f"Lost the job's stream: {exc}"

    def show_frame(self, frame: Frame, duration: float) -> None:
        eta = np.asarray([math.nan if v is None else v for v in frame["eta"]], dtype=np.float64)
        if not np.all(np.isfinite(eta)):
            return
        self.nodes.pose(eta)
        self.last_eta = eta
        self.nodes.add_trail(eta[:3])
        self.nodes.light_signal(eta[:3])
        self.charts.push(frame)
        assign(self.panel.progress, min(100.0, 100.0 * frame["t"] / duration))
        if self.following:
            self._camera(eta)

    def _finished(self, job_id: str, final: FinalMessage) -> None:
        self.nodes.show_trail()
        self.charts.draw()
        metrics = final.get("metrics") or {}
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

    def _camera(self, eta: np.ndarray) -> None:
        psi = eta[5]
        c, s = math.cos(psi), math.sin(psi)
        offset = np.array(
            [c * FOLLOW_OFFSET[0] - s * FOLLOW_OFFSET[1], s * FOLLOW_OFFSET[0] + c * FOLLOW_OFFSET[1], FOLLOW_OFFSET[2]]
        )
        with self.client.atomic():  # position first: viser keeps the orientation when it moves the camera
            self.client.camera.position = tuple(eta[:3] + offset)
            self.client.camera.look_at = tuple(eta[:3])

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

    def _track(self, job: dict[str, Any]) -> tuple[RunConfig, Track, dict[str, list[Any]]]:
        """A finished job's config, its track and its series (thinned to REPLAY_POINTS samples at most)."""
        cfg = validate(self.jobs.config(job["id"]))
        every = max(1, math.ceil(cfg.steps / REPLAY_POINTS))
        data = self.jobs.timeseries(job["id"], every)
        return cfg, track_from_series(cfg.controller, job["id"], data), data

    def load_job(self, job_id: str) -> bool:
        try:
            cfg, track, data = self._track({"id": job_id})
        except (JobError, ConfigError) as exc:
            self.notify("Cannot replay", f"job {job_id}: {exc}", "red")
            return False
        with self.lock:
            self._start_replay(cfg, [(track, self.nodes.vehicle)])
            self.nodes.mark_crossing(self.jobs.job(job_id).get("metrics") or {})
            self.charts.clear()
            for frame in frames_from_columns(data):
                self.charts.push(frame)
            self.charts.draw()
            assign(self.panel.replay_id, job_id)
            self.panel.replay_status.content = self.panel.status.content = (
                f"Replay of job `{job_id[:8]}` ({cfg.name}, {cfg.controller}): {track.end:.1f} s"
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
        for i, job in enumerate(comparison["jobs"]):
            try:
                cfg, track, _ = self._track(job)
            except (JobError, ConfigError):
                missing.append(f"{job['controller']} ({job['status']})")
                continue
            if len(track.t):
                loaded.append((cfg, track, PALETTE[i % len(PALETTE)]))
        if not loaded:
            self.notify("Cannot replay", f"comparison {comparison_id[:8]} has no stored run", "red")
            return False
        cfg = loaded[0][0]
        with self.lock:
            fleet = self.nodes.show_fleet([(track.label, hex_rgb(color)) for _, track, color in loaded])
            self._start_replay(cfg, [(track, vehicle) for (_, track, _), vehicle in zip(loaded, fleet, strict=True)])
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
        """Show ``cfg``'s world and make ``replay`` what the time slider moves (under the lock)."""
        self.generation += 1
        self.stop_replay()
        self.show_config(cfg)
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
                vehicle.set_trail(track.path_until(t), REPLAY_TRAIL)
        charts = self.overlay or self.charts
        charts.move_cursor(t, force=not self.playing)
        self.last_eta = replay[0][0].eta_at(t)
        self.nodes.light_signal(self.last_eta[:3])
        if self.following:
            self._camera(self.last_eta)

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
            self.charts.set_visible(True)
            self.panel.legend.content = legend_html()
        self.charts.cursor = None
        self.panel.replay_time.disabled = self.panel.replay_button.disabled = True

    def close(self) -> None:
        """The tab went away: stop following (its job runs on, as any job)."""
        self.generation += 1
        self.playing = False


def _bounds(b: Any) -> dict[str, float]:
    return {k: getattr(b, k) for k in ("roll_min", "roll_max", "pitch_min", "pitch_max")}
