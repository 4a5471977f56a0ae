"""One browser tab of the 3D scene: its panel, its scene nodes, its job, and its replay.

A session runs its job as an ordinary job of the service and follows the job's websocket frames
on a thread of its own. Edits during a run go to the job as live updates; when the service says a
field needs a restart, the session cancels the job and submits a new one with the panel's values,
and says so in a notification.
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
from app.scene.charts import LiveCharts
from app.scene.client import Frame, JobError, JobService
from app.scene.nodes import SceneNodes
from app.scene.panel import Actions, Panel

DEFAULT_PRESET = "case2"
TRAIL_EVERY = 10  # frames between trail redraws (software-rendering browsers are slow)
REPLAY_POINTS = 3000  # most samples loaded for a replay
REPLAY_FPS = 30.0
FOLLOW_OFFSET = np.array([-4.0, -4.0, 2.5])  # camera offset from the vehicle when following (m)
OVERVIEW_DIRECTION = np.array([0.75, -0.6, 0.28])  # from the path's centre towards the overview camera
OVERVIEW_DISTANCE = 1.1  # camera distance in path diagonals
SURFACE_CLEARANCE = 0.5  # m: the overview camera stays this far below the sea surface


class Session:
    """The state of one client; every viser call goes to ``client.scene`` / ``client.gui`` only."""

    def __init__(self, client: ClientHandle, jobs: JobService) -> None:
        self.client = client
        self.jobs = jobs
        self.lock = threading.RLock()
        self.job_id: str | None = None
        self.generation = 0  # bumped when the followed job changes: old stream threads stop
        self.following = False
        self.replay: dict[str, np.ndarray] | None = None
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
        self.panel = Panel(client, names, self.preset, actions)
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
        centre = self.nodes.draw_world(cfg)
        self.charts.set_bounds(_bounds(cfg.constraints.search), _bounds(cfg.constraints.docking))
        if not self.following:
            reference = self.nodes.reference
            diagonal = float(np.linalg.norm(reference.max(axis=0) - reference.min(axis=0)))
            direction = OVERVIEW_DIRECTION / np.linalg.norm(OVERVIEW_DIRECTION)
            position = centre + OVERVIEW_DISTANCE * max(diagonal, 5.0) * direction
            position[2] = min(position[2], -SURFACE_CLEARANCE)  # look at the dive from under the sea surface
            with self.client.atomic():
                self.client.camera.position = tuple(position)
                self.client.camera.look_at = tuple(centre)

    def notify(self, title: str, body: str, color: str = "blue") -> None:
        self.client.add_notification(title, body, auto_close_seconds=6.0, color=color)  # type: ignore[arg-type]

    # panel actions

    def choose_preset(self, name: str) -> None:
        with self.lock:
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
            self.panel.progress.value = 0.0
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
            self.panel.progress.value = 0.0
            self.panel.status.content = "Ready."

    def edit(self, overrides: dict[str, Any]) -> None:
        """An edit in the panel: a live update of the running job, or a restart if it cannot take it."""
        with self.lock:
            job_id = self.job_id
        if job_id is None:
            self.panel.status.content = f"Changed {', '.join(overrides)}: used by the next run."
            return
        try:
            answer = self.jobs.update(job_id, overrides)
        except JobError as exc:
            if exc.status == 409:  # the job has just ended: the edit stays in the panel for the next run
                return
            self.notify("Edit refused", exc.fields(), "red")
            return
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
        self.following = on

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
        self.nodes.add_trail(eta[:3])
        self.charts.push(frame)
        self.panel.progress.value = min(100.0, 100.0 * frame["t"] / duration)
        if self.following:
            self._camera(eta)

    def _finished(self, job_id: str, final: dict[str, Any]) -> None:
        self.nodes.show_trail()
        self.charts.draw()
        metrics = final.get("metrics") or {}
        settle = metrics.get("settling_time_s")
        text = f"Job `{job_id[:8]}` {final['status']}"
        if settle is not None:
            text += f": settled in {settle:.2f} s, final error {metrics.get('final_error_m', math.nan):.3f} m"
        with self.lock:
            if self.job_id == job_id:
                self.job_id = None
            self.panel.status.content = text
            if final["status"] == "succeeded":
                self.panel.progress.value = 100.0
            self.panel.replay_id.value = job_id

    def _camera(self, eta: np.ndarray) -> None:
        psi = eta[5]
        c, s = math.cos(psi), math.sin(psi)
        offset = np.array(
            [c * FOLLOW_OFFSET[0] - s * FOLLOW_OFFSET[1], s * FOLLOW_OFFSET[0] + c * FOLLOW_OFFSET[1], FOLLOW_OFFSET[2]]
        )
        with self.client.atomic():
            self.client.camera.look_at = tuple(eta[:3])
            self.client.camera.position = tuple(eta[:3] + offset)

    # replay of a finished job

    def load_replay(self, job_id: str) -> None:
        """Load a finished job's series and config; the time slider and Play then move through it."""
        if not job_id:
            return
        try:
            cfg = validate(self.jobs.config(job_id))
            every = max(1, math.ceil(cfg.steps / REPLAY_POINTS))
            data = self.jobs.timeseries(job_id, every)
        except (JobError, ConfigError) as exc:
            self.notify("Cannot replay", f"job {job_id}: {exc}", "red")
            return
        with self.lock:
            self.generation += 1
            self.stop_replay()
            self.show_config(cfg)
            self.replay = {
                k: np.asarray([math.nan if v is None else v for v in data[k]], dtype=np.float64)
                for k in ("t", "x", "y", "z", "phi", "theta", "psi")
            }
            t = self.replay["t"]
            self.charts.clear()
            for frame in _replay_frames(data):
                self.charts.push(frame)
            self.charts.draw()
            self.panel.loading = True
            self.panel.replay_time.max = float(t[-1]) if len(t) else 1.0
            self.panel.replay_time.value = 0.0
            self.panel.loading = False
            self.panel.replay_time.disabled = self.panel.replay_button.disabled = False
            self.panel.replay_id.value = job_id
            self.panel.status.content = f"Replay of job `{job_id[:8]}` ({cfg.name}, {cfg.controller}): {t[-1]:.1f} s"
        self.seek(0.0)

    def seek(self, t: float) -> None:
        replay = self.replay
        if replay is None or not len(replay["t"]):
            return
        k = int(np.clip(np.searchsorted(replay["t"], t), 0, len(replay["t"]) - 1))
        eta = np.array([replay[n][k] for n in ("x", "y", "z", "phi", "theta", "psi")])
        self.nodes.pose(eta)
        self.nodes.set_trail(np.column_stack([replay["x"][: k + 1], replay["y"][: k + 1], replay["z"][: k + 1]]))
        if self.following:
            self._camera(eta)

    def toggle_play(self) -> None:
        with self.lock:
            if self.playing:
                self.playing = False
                return
            if self.replay is None:
                return
            self.playing = True
        threading.Thread(target=self._play, daemon=True, name="scene-replay").start()

    def _play(self) -> None:
        replay = self.replay
        if replay is None:
            return
        end = float(replay["t"][-1])
        t = float(self.panel.replay_time.value)
        if t >= end:
            t = 0.0
        last = time.monotonic()
        while self.playing and t < end:
            time.sleep(1.0 / REPLAY_FPS)
            now = time.monotonic()
            t = min(end, t + (now - last) * self.panel.speed())
            last = now
            self.panel.loading = True
            self.panel.replay_time.value = t
            self.panel.loading = False
            self.seek(t)
        self.playing = False

    def stop_replay(self) -> None:
        self.playing = False
        self.replay = None
        self.panel.replay_time.disabled = self.panel.replay_button.disabled = True

    def close(self) -> None:
        """The tab went away: stop following (its job runs on, as any job)."""
        self.generation += 1
        self.playing = False


def _bounds(b: Any) -> dict[str, float]:
    return {k: getattr(b, k) for k in ("roll_min", "roll_max", "pitch_min", "pitch_max")}


def _replay_frames(data: dict[str, list[Any]]) -> list[Frame]:
    """Chart frames from a stored time series (the columns of timeseries.csv)."""
    frames = []
    for k, t in enumerate(data["t"]):
        p = [data[n][k] for n in ("x", "y", "z")]
        p_d = [data[n][k] for n in ("x_d", "y_d", "z_d")]
        error = math.dist(p, p_d) if None not in p and None not in p_d else None
        frames.append(
            {
                "t": t,
                "eta": [data[n][k] for n in ("x", "y", "z", "phi", "theta", "psi")],
                "error": error,
                "w_H": data["w_H"][k],
                "phase": data["phase"][k],
                "iterations": {"H": data["iter_H"][k], "S": data["iter_S"][k]},
            }
        )
    return frames
