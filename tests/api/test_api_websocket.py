"""Websocket frames: live frames then the final message, a fast job whole to every client, a late joiner's
replay, bounded fan-out."""

from __future__ import annotations

import asyncio
import math
import threading
import time
from itertools import pairwise
from types import SimpleNamespace
from typing import cast

import numpy as np
import pyarrow as pa
import pytest
from fastapi import WebSocket
from hypothesis import given
from hypothesis import strategies as st

from app.api.manager import JobManager
from app.api.routes.ws import _stream
from app.api.streams import JobStream, ReplayBudget, evenly
from app.api.worker import CALLBACK_EVERY
from app.decimation import spread
from app.messages import Frame, WorkerMessage, final_message
from app.report.files import STATE_NAMES
from app.report.frames import frames_from_columns
from tests.support import LONG, SHORT, submit, wait_ended, wait_progress, wait_until

pytestmark = pytest.mark.timeout(120)
FRAME_KEYS = {
    "type", "t", "eta", "eta_hat", "nu", "p_d", "psi_path", "tau", "tau_min", "tau_max", "tau_cmd", "tau_d", "tau_d_hat", "w_H",
    "phase", "iterations",
    "solve_ms",
    "error", "act", "act_limits", "wall",
}  # fmt: skip


def receive_all(ws, limit: int = 100_000) -> list[dict]:
    messages = []
    for _ in range(limit):
        messages.append(ws.receive_json())
        if messages[-1]["type"] == "final":
            return messages
    raise AssertionError(f"no final message after {limit} messages")


def test_live_frames_then_final(client):
    job = submit(client, {**LONG, "overrides": {"duration": 20.0}})
    with client.websocket_connect(f"/ws/jobs/{job['id']}?rate=50") as ws:
        started = time.monotonic()
        messages = receive_all(ws)
        elapsed = time.monotonic() - started
    frames, final = messages[:-1], messages[-1]
    assert final["status"] == "succeeded" and final["metrics"]["samples"] == 2000, final
    assert frames, "expected frames before the final message"
    assert all(set(f) == FRAME_KEYS for f in frames)
    times = [f["t"] for f in frames]
    assert times == sorted(times) and len(set(times)) == len(times), "frames must move forward in time"
    assert times[-1] == pytest.approx(19.99), "the last sample must be streamed"
    assert len(frames[-1]["eta"]) == 6 and len(frames[-1]["p_d"]) == 3 and frames[-1]["error"] >= 0
    truth = client.get(f"/api/jobs/{job['id']}/timeseries").json()["data"]
    live = [f for f in frames if f["wall"] is not None]  # built in the worker from its run log
    assert len(live) > 10, f"only {len(live)} live frames of a paced job"
    for frame in live[:: max(1, len(live) // 10)]:
        k = round(frame["t"] / 0.01)
        for name in ("tau_d", "tau_cmd", "tau"):
            assert frame[name] == pytest.approx([truth[f"{name}_{j}"][k] for j in range(1, 7)]), (name, k)
        assert frame["psi_path"] == pytest.approx(truth["psi_path"][k]), k
    # at most about rate x wall time live frames, plus a replay of what ran before we connected and of
    # what came after the last live frame (each at most `replay`, default 500)
    assert len(frames) <= 50 * elapsed + 2 * 500 + 5, f"{len(frames)} frames in {elapsed:.2f} s at rate 50"


def test_late_joiner_gets_replay_then_final(client):
    job = submit(client, SHORT)
    wait_ended(client, job["id"])
    with client.websocket_connect(f"/ws/jobs/{job['id']}?replay=20") as ws:
        messages = receive_all(ws)
    frames = messages[:-1]
    assert messages[-1]["type"] == "final" and messages[-1]["status"] == "succeeded"
    assert 2 <= len(frames) <= 20, f"replay should be decimated to 20 frames, got {len(frames)}"
    assert frames[0]["t"] == 0.0 and frames[-1]["t"] == pytest.approx(0.49)


def test_joiner_mid_run_gets_replay_then_live(client):
    job = submit(client, LONG)
    wait_progress(client, job["id"])
    time.sleep(0.5)
    with client.websocket_connect(f"/ws/jobs/{job['id']}?rate=10&replay=1000") as ws:
        first = ws.receive_json()
        messages = [first, *receive_all(ws)]
    frames = messages[:-1]
    assert first["type"] == "frame" and first["t"] < 1.0, "a mid-run joiner starts with the replay from t = 0"
    assert messages[-1]["status"] == "succeeded"
    times = [f["t"] for f in frames]
    assert times == sorted(times) and len(set(times)) == len(times)
    assert times[-1] == pytest.approx(59.99)


def test_unknown_job_closes_with_4404(client):
    with client.websocket_connect("/ws/jobs/0123456789abcdef0123456789abcdef") as ws:
        message = ws.receive()
    assert message["type"] == "websocket.close" and message["code"] == 4404


# --- a fast job reaches every client whole, whenever it connects --------------------------------------
#
# The worker's reports are held back (a seam on JobManager._handle) and let through at chosen points, so
# the test, not the machine's speed, decides where in the run the client connects and whether the run
# outpaces the client's rate.


class HeldReports:
    """The manager's handling of worker reports, held until the test lets them through, in order."""

    def __init__(self, manager: JobManager, monkeypatch: pytest.MonkeyPatch) -> None:
        self.manager = manager
        self.handle = manager._handle
        self.held: list[WorkerMessage] = []
        monkeypatch.setattr(manager, "_handle", self.held.append)  # called on the server's loop

    def wait_finished(self) -> None:
        """Until the worker has reported its last message (nothing more comes for the job after it)."""
        wait_until(lambda: self.held and self.held[-1]["kind"] == "finished", 120, "the worker to finish")

    def index(self, progress: float) -> int:
        """How many held messages go up to the first frame at ``progress`` of the run or beyond."""
        return next(i + 1 for i, m in enumerate(self.held) if m["kind"] == "progress" and m["progress"] >= progress)

    def release(self, count: int) -> None:
        """Let the next ``count`` held messages through in one go on the server's loop (a burst: no
        client sender runs between them), and wait until they were handled."""
        batch, self.held[:count] = self.held[:count], []
        handled = threading.Event()

        def run() -> None:
            for message in batch:
                self.handle(message)
            handled.set()

        loop = self.manager._loop
        assert loop is not None
        loop.call_soon_threadsafe(run)
        assert handled.wait(30), "the server's loop did not handle the released reports"


FAST = {"preset": "case1", "overrides": {"duration": 4.0}, "figures": False}  # 400 samples


@pytest.fixture
def held(client, monkeypatch) -> HeldReports:
    return HeldReports(client.app.state.manager, monkeypatch)


def subscribed(client, job_id: str, count: int = 1) -> None:
    stream = client.app.state.manager.streams[job_id]
    wait_until(lambda: len(stream.subscribers) >= count, 30, "the websocket to subscribe")


def stored_times(client, job_id: str) -> list[float]:
    return client.get(f"/api/jobs/{job_id}/timeseries").json()["data"]["t"]


def assert_frames_are_the_runs_samples(client, job_id: str, frames: list[dict]) -> None:
    """In time order, each one a stored sample of the run (its state and forces, not just its time)."""
    times = [f["t"] for f in frames]
    assert times == sorted(times) and len(set(times)) == len(times), "frames must move forward in time"
    truth = client.get(f"/api/jobs/{job_id}/timeseries").json()["data"]
    for frame in frames:
        k = round(frame["t"] / 0.01)
        assert truth["t"][k] == frame["t"], (k, frame["t"])
        assert frame["eta"] == pytest.approx([truth[name][k] for name in ("x", "y", "z", "phi", "theta", "psi")]), k
        assert frame["tau"] == pytest.approx([truth[f"tau_{j}"][k] for j in range(1, 7)]), k


def test_fast_job_whole_to_a_client_that_connected_before_it_started(client, held):
    """The frames of the run come in one burst, then the final message: every stored sample, as a
    client connecting after the end gets them."""
    job = submit(client, FAST)
    held.wait_finished()
    with client.websocket_connect(f"/ws/jobs/{job['id']}") as ws:
        subscribed(client, job["id"])
        held.release(len(held.held) - 1)  # started and every frame; the sender wakes with the run computed
        held.release(1)  # finished
        frames = receive_all(ws)[:-1]
    assert [f["t"] for f in frames] == stored_times(client, job["id"]), "the whole run (400 samples <= replay)"
    assert_frames_are_the_runs_samples(client, job["id"], frames)


def test_fast_job_whole_to_a_client_that_connected_mid_run(client, held):
    """A third of the run before the client came (its replay), a third while it waits out its rate
    (caught up before the next live frame), the rest in a burst: the history's frames up to where it
    went live, then every stored sample after."""
    job = submit(client, FAST)
    held.wait_finished()
    stream = client.app.state.manager.streams[job["id"]]
    held.release(held.index(1 / 3))
    with client.websocket_connect(f"/ws/jobs/{job['id']}?rate=1000") as ws:
        subscribed(client, job["id"])
        replayed = [ws.receive_json() for _ in stream.history]
        held.release(held.index(2 / 3))
        t_live = stream.history[-1]["t"]
        caught_up = [ws.receive_json()]
        while caught_up[-1]["t"] < t_live:
            caught_up.append(ws.receive_json())
        history = [f["t"] for f in stream.history]
        held.release(len(held.held))
        messages = [*replayed, *caught_up, *receive_all(ws)]
    frames = messages[:-1]
    assert messages[-1]["status"] == "succeeded", messages[-1]
    assert [f["t"] for f in frames] == history + [t for t in stored_times(client, job["id"]) if t > t_live]
    assert history[0] == 0.0 and history[-1] == t_live and len(history) > 20, history
    assert_frames_are_the_runs_samples(client, job["id"], frames)


def test_fast_job_whole_to_a_client_that_connected_as_it_ended(client, held):
    """Every frame is in (the worker is writing the files) when the client connects: it waits for the
    final message and gets every stored sample, not the history's coarser frames."""
    job = submit(client, FAST)
    held.wait_finished()
    held.release(len(held.held) - 1)
    with client.websocket_connect(f"/ws/jobs/{job['id']}?replay=100") as ws:
        subscribed(client, job["id"])
        held.release(1)
        frames = receive_all(ws)[:-1]
    stored = stored_times(client, job["id"])
    assert [f["t"] for f in frames] == [stored[k] for k in spread(len(stored), 100)], "decimated to replay"
    assert_frames_are_the_runs_samples(client, job["id"], frames)


def test_fast_job_whole_to_a_client_that_connected_after_it_ended(client):
    job = submit(client, FAST)
    wait_ended(client, job["id"])
    with client.websocket_connect(f"/ws/jobs/{job['id']}") as ws:
        frames = receive_all(ws)[:-1]
    assert [f["t"] for f in frames] == stored_times(client, job["id"])
    assert_frames_are_the_runs_samples(client, job["id"], frames)


def test_fast_job_whole_to_a_client_that_connected_at_once(client):
    """The report's case as it happens, at whatever speed this machine runs it: no stretch of the run
    is skipped (no two frames further apart than the stream's frames, which come at every callback
    of a run this short), the last sample is there."""
    job = submit(client, FAST)
    with client.websocket_connect(f"/ws/jobs/{job['id']}") as ws:
        messages = receive_all(ws)
    frames, final = messages[:-1], messages[-1]
    assert final["status"] == "succeeded", final
    times = [f["t"] for f in frames]
    assert times[0] == 0.0 and times[-1] == pytest.approx(3.99), (times[0], times[-1])
    widest = max(b - a for a, b in pairwise(times))
    assert widest <= CALLBACK_EVERY * 0.01 + 1e-9, f"a stretch of {widest:.2f} s skipped: {times}"
    assert_frames_are_the_runs_samples(client, job["id"], frames)


# --- the stream and the sender, on their own -----------------------------------------------------------

N = 400  # samples of the made-up run below (T = 0.01 s)
COLUMNS = ("t", *STATE_NAMES, "x_d", "y_d", "z_d", "psi_path", "w_H", "phase", "iter_H", "iter_S") + tuple(
    f"{name}_{j}" for name in ("tau", "tau_cmd", "tau_d", "tau_d_hat") for j in range(1, 7)
)


def made_up_run(n: int = N) -> pa.Table:
    """A stored time series of ``n`` samples with the columns a frame is made of (x = t, to tell them apart)."""
    t = np.arange(n) * 0.01
    return pa.table({name: t if name in ("t", "x") else np.zeros(n) for name in COLUMNS})


def run_frames(table: pa.Table) -> list[tuple[float, Frame]]:
    """``(progress, frame)`` as a worker publishes them: after samples 0, 10, 20, ... and the last."""
    frames = frames_from_columns(table.to_pydict())
    return [
        ((k + 1) / len(frames), frames[k]) for k in sorted({*range(0, len(frames), CALLBACK_EVERY), len(frames) - 1})
    ]


class Socket:
    """What ``_stream`` sends, recorded; ``sent`` is set at each message."""

    def __init__(self, store: object, stream: JobStream) -> None:
        manager = SimpleNamespace(streams={JOB: stream})
        self.app = SimpleNamespace(state=SimpleNamespace(manager=manager, store=store, db=None))
        self.messages: list[dict] = []
        self.sent = asyncio.Event()

    async def send_json(self, message: dict) -> None:
        self.messages.append(message)
        self.sent.set()

    async def until(self, t: float) -> None:
        while not any(m.get("t") == t for m in self.messages):
            self.sent.clear()
            await self.sent.wait()


class Store:
    """A result store whose one job's time series is ``table`` (None: none stored); with ``gate``, a
    read waits until the gate opens (a slow disk)."""

    def __init__(self, table: pa.Table | None, gate: threading.Event | None = None) -> None:
        self.table, self.gate, self.asked = table, gate, threading.Event()

    def timeseries(self, job_id: str) -> pa.Table | None:
        self.asked.set()
        if self.gate is not None:
            assert self.gate.wait(30), "the test never opened the gate"
        return self.table


JOB = "0" * 32
SUCCEEDED, FAILED = final_message("succeeded", "", None), final_message("failed", "it diverged", None)


def test_a_client_gets_what_its_rate_skipped_spread_over_the_run_within_its_replay():
    """A client whose sender wakes once a tenth of the run: before each live frame (the newest of that
    tenth) it gets frames its slot dropped, from the history, at most ceil(progress x replay) in all by
    then (two at the start: the first sample is always sent); the rest of the run, once its last sample is in, comes from the stored series."""
    table = made_up_run()
    published = run_frames(table)
    replay = 12

    async def scenario() -> tuple[list[dict], list[tuple[float, float]]]:
        stream = JobStream(history_limit=1000)
        socket = Socket(Store(table), stream)
        sending = asyncio.create_task(_stream(cast(WebSocket, socket), JOB, 1000.0, replay))
        await asyncio.sleep(0)
        assert stream.subscribers, "the sender subscribes at once"
        live = []
        for tenth in range(1, 10):  # the slot keeps only the newest frame of each tenth
            batch = [(p, f) for p, f in published if (tenth - 1) / 10 < p <= tenth / 10]
            for progress, frame in batch:
                stream.publish(frame, progress)
            live.append((batch[-1][0], batch[-1][1]["t"]))
            await socket.until(live[-1][1])
        for progress, frame in published:
            if progress > 0.9:
                stream.publish(frame, progress)
        stream.close(SUCCEEDED)
        await sending
        return socket.messages, live

    messages, live = asyncio.run(scenario())
    frames, final = messages[:-1], messages[-1]
    assert final == SUCCEEDED
    times = [f["t"] for f in frames]
    assert times == sorted(times) and len(set(times)) == len(times), times
    assert {t for _, t in live} <= set(times), "each tenth's newest frame is sent live"
    for progress, t in live:
        before = [u for u in times if u < t and u not in {v for _, v in live}]
        assert len(before) <= max(2, math.ceil(progress * replay)), (progress, before)  # the first two always
    others = [t for t in times if t not in {v for _, v in live}]
    assert len(others) == replay, f"{len(others)} frames besides the live ones, for replay = {replay}"
    assert times[0] == 0.0 and times[-1] == pytest.approx(3.99), "the run from its first sample to its last"
    widest, grid = max(b - a for a, b in pairwise(times)), N * 0.01 / replay
    assert widest <= 2 * grid, (
        f"a stretch of {widest:.2f} s (more than twice the {grid:.2f} s replay grid) skipped: {times}"
    )


def test_the_final_message_waits_for_a_slow_store():
    """The run is computed and ended while the sender reads the stored series from a slow disk: the
    final message comes after every stored sample, never before."""
    table = made_up_run()
    gate = threading.Event()
    store = Store(table, gate)

    async def scenario() -> list[dict]:
        stream = JobStream(history_limit=1000)
        socket = Socket(store, stream)
        sending = asyncio.create_task(_stream(cast(WebSocket, socket), JOB, 25.0, 500))
        await asyncio.sleep(0)
        for progress, frame in run_frames(table):
            stream.publish(frame, progress)
        stream.close(SUCCEEDED)
        await asyncio.to_thread(store.asked.wait, 30)
        for _ in range(10):
            await asyncio.sleep(0)
        assert socket.messages == [], "nothing may be sent while the stored series is being read"
        gate.set()
        await sending
        return socket.messages

    messages = asyncio.run(scenario())
    assert [m["t"] for m in messages[:-1]] == table.column("t").to_pylist(), "every stored sample"
    assert messages[-1]["type"] == "final"


def test_without_a_stored_series_the_rest_comes_from_the_history():
    """A run that failed after some samples stores no series: the client gets what the stream's history
    holds after its last frame, not just the newest frame."""
    table = made_up_run()
    published = run_frames(table)[:20]  # failed at about t = 1.9 s

    async def scenario() -> list[dict]:
        stream = JobStream(history_limit=1000)
        socket = Socket(Store(None), stream)
        sending = asyncio.create_task(_stream(cast(WebSocket, socket), JOB, 25.0, 500))
        await asyncio.sleep(0)
        for progress, frame in published:
            stream.publish(frame, progress)
        stream.close(FAILED)
        await sending
        return socket.messages

    messages = asyncio.run(scenario())
    assert [m["t"] for m in messages[:-1]] == [f["t"] for _, f in published]
    assert messages[-1] == FAILED


@given(st.integers(0, 300), st.integers(-2, 320), st.booleans(), st.booleans())
def test_evenly_keeps_as_many_as_it_may_and_the_ends_it_must(n, most, first, last):
    chosen = evenly(n, most, first, last)
    assert chosen == sorted(set(chosen)) and all(0 <= i < n for i in chosen), chosen
    assert len(chosen) == max(0, min(n, most)), (len(chosen), n, most)
    if chosen and first:
        assert chosen[0] == 0
    if chosen and last and not (first and len(chosen) == 1):  # room for one of both ends: the first
        assert chosen[-1] == n - 1
    if first and last:
        assert chosen == list(spread(n, most)), "both ends: the late joiner's decimation"
    if 2 <= len(chosen) < n:  # evenly: no step more than twice another, counting the frames either side
        ends = ([] if first else [-1]) + chosen + ([] if last else [n])
        steps = np.diff(ends)
        assert steps.max() <= 2 * steps.min() + 1, (ends, steps)


def test_the_replay_budget_spends_evenly_and_keeps_the_last_sample():
    budget = ReplayBudget(10)
    frames = [{"type": "frame", "t": k / 100} for k in range(100)]
    opening = budget.take(frames[:50], 0.5, first=True)
    assert len(opening) == 5 and opening[0] is frames[0], "half the run: half the budget, from its first sample"
    assert budget.take(frames[50:60], 0.5, first=False) == [], "nothing more until the run goes on"
    assert [f["t"] for f in budget.take(frames[50:89], 0.9, first=False)] == [0.57, 0.65, 0.73, 0.81]
    assert budget.rest() == 1
    budget.take(frames[90:], 1.0, first=False)
    assert budget.rest() == 1, "the last sample is owed even when the budget is spent"
    assert ReplayBudget(0).rest() == 0, "replay = 0: no frames but the live ones"


def test_slow_subscriber_holds_one_frame():
    """A client that never reads keeps one slot (the newest frame); publishing is a plain call that
    waits for no client, and the history stays within its limit, first and newest frames kept."""
    stream = JobStream(history_limit=100)
    slow = stream.subscribe()
    fast = stream.subscribe()
    for k in range(10_000):
        stream.publish({"type": "frame", "t": float(k)}, (k + 1) / 10_000)
        if k % 2 == 0:
            fast.latest = None  # the fast client drains its slot
    assert slow.latest == {"type": "frame", "t": 9999.0}
    assert len(stream.history) <= 100 and stream.history[0]["t"] == 0.0 and stream.history[-1]["t"] == 9999.0
    assert stream.computed
    stream.close({"type": "final", "status": "succeeded"})
    assert slow.final == fast.final == {"type": "final", "status": "succeeded"}


def test_position_moves_on_at_the_jobs_recent_pace(monkeypatch):
    """What a live edit's k_next rests on: the newest frame's time, the simulated seconds per wall-clock
    second over the last RATE_WINDOW_S, and how long ago that frame came."""
    clock = [100.0]
    monkeypatch.setattr("app.api.streams.time.monotonic", lambda: clock[0])
    stream = JobStream(history_limit=100)
    assert stream.position() == (0.0, 0.0, 0.0)
    stream.publish({"type": "frame", "t": 0.0}, 0.001)
    assert stream.position() == (0.0, 0.0, 0.0)  # one frame: no pace yet
    for _ in range(30):  # slow at first (1 s of simulation per wall-clock second), then 20x
        clock[0] += 0.1
        stream.publish({"type": "frame", "t": stream.position()[0] + 0.1}, 0.5)
    for _ in range(10):
        clock[0] += 0.1
        stream.publish({"type": "frame", "t": stream.position()[0] + 2.0}, 0.9)
    clock[0] += 0.25
    t, pace, age = stream.position()
    assert t == pytest.approx(23.0) and age == pytest.approx(0.25)
    assert pace == pytest.approx(20.0), "the pace is measured over the last second only"
