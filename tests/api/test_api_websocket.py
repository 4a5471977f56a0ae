"""Websocket frames: live frames then the final message, a fast job whole to every client, a late joiner's
replay, bounded fan-out."""

from __future__ import annotations

import asyncio
import time

import pytest

from app.api.routes.ws import _send_live
from app.api.streams import JobStream
from tests.support import LONG, SHORT, submit, wait_ended, wait_progress

pytestmark = pytest.mark.timeout(120)
FRAME_KEYS = {
    "type", "t", "eta", "nu", "p_d", "psi_path", "tau", "tau_min", "tau_max", "tau_cmd", "tau_d", "tau_d_hat", "w_H",
    "phase", "iterations",
    "solve_ms",
    "error", "wall",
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


def test_fast_job_reaches_a_client_from_the_start_whole(client):
    """A 4 s case1 job computes in well under a second: the frames the client's rate held back come
    before the final message, in time order, decimated to its replay budget."""
    job = submit(client, {"preset": "case1", "overrides": {"duration": 4.0}, "figures": False})
    with client.websocket_connect(f"/ws/jobs/{job['id']}?rate=2&replay=100") as ws:
        messages = receive_all(ws)
    frames, final = messages[:-1], messages[-1]
    assert final["status"] == "succeeded", final
    times = [f["t"] for f in frames]
    assert len(frames) >= 10, f"only {len(frames)} frames before the final message: {times}"
    assert len(frames) <= 2 * 100 + 2 * 4 * 10, f"{len(frames)} frames: more than the replay budgets allow"
    assert times == sorted(times) and len(set(times)) == len(times), "frames must move forward in time"
    assert times[0] < 0.5 and times[-1] == pytest.approx(3.99), (times[0], times[-1])
    assert all(set(f) == FRAME_KEYS for f in frames)
    truth = client.get(f"/api/jobs/{job['id']}/timeseries").json()["data"]
    k = round(times[-1] / 0.01)
    for name in ("tau_d", "tau_cmd"):
        assert frames[-1][name] == pytest.approx([truth[f"{name}_{j}"][k] for j in range(1, 7)]), name
    assert frames[-1]["psi_path"] == pytest.approx(truth["psi_path"][k])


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


def test_slow_subscriber_holds_one_frame():
    """A client that never reads keeps one slot: publishing never waits and memory stays bounded."""
    stream = JobStream(history_limit=100)
    slow, _ = stream.subscribe()
    fast, _ = stream.subscribe()
    started = time.perf_counter()
    for k in range(10_000):
        stream.publish({"type": "frame", "t": float(k)})
        if k % 2 == 0:
            fast.latest = None  # the fast client drains its slot
    assert time.perf_counter() - started < 1.0
    assert slow.latest == {"type": "frame", "t": 9999.0} and slow.dropped == 9_999
    assert len(stream.history) <= 100 and stream.history[0]["t"] == 0.0 and stream.history[-1]["t"] == 9999.0
    stream.close({"type": "final", "status": "succeeded"})
    assert slow.final == fast.final == {"type": "final", "status": "succeeded"}


def test_position_moves_on_at_the_jobs_recent_pace(monkeypatch):
    """What a live edit's k_next rests on: the newest frame's time, the simulated seconds per wall-clock
    second over the last RATE_WINDOW_S, and how long ago that frame came."""
    clock = [100.0]
    monkeypatch.setattr("app.api.streams.time.monotonic", lambda: clock[0])
    stream = JobStream(history_limit=100)
    assert stream.position() == (0.0, 0.0, 0.0)
    stream.publish({"type": "frame", "t": 0.0})
    assert stream.position() == (0.0, 0.0, 0.0)  # one frame: no pace yet
    for _ in range(30):  # slow at first (1 s of simulation per wall-clock second), then 20x
        clock[0] += 0.1
        stream.publish({"type": "frame", "t": stream.position()[0] + 0.1})
    for _ in range(10):
        clock[0] += 0.1
        stream.publish({"type": "frame", "t": stream.position()[0] + 2.0})
    clock[0] += 0.25
    t, pace, age = stream.position()
    assert t == pytest.approx(23.0) and age == pytest.approx(0.25)
    assert pace == pytest.approx(20.0), "the pace is measured over the last second only"


def test_frames_that_came_before_the_first_live_one_are_caught_up_in_order():
    """A sender that wakes only after many frames (a fast job on a busy server) first sends those
    the slot dropped, from the stream's history, then goes live: no gap after the replay."""

    class Socket:
        def __init__(self) -> None:
            self.sent: list[float] = []

        async def send_json(self, frame: dict) -> None:
            self.sent.append(frame["t"])

    async def scenario():
        stream = JobStream(history_limit=1000)
        stream.publish({"type": "frame", "t": 0.0})
        subscriber, history = stream.subscribe()  # the replay holds t = 0
        for k in range(1, 71):  # computed before the sender wakes: the slot keeps only t = 0.7
            stream.publish({"type": "frame", "t": k / 100})
        socket = Socket()
        sending = asyncio.create_task(_send_live(socket, stream, subscriber, 1000.0, 20, history[-1]["t"]))
        await asyncio.sleep(0.05)
        stream.publish({"type": "frame", "t": 0.8})
        await asyncio.sleep(0.05)
        stream.close({"type": "final", "status": "succeeded"})
        assert await sending == 0.8
        return socket.sent

    sent = asyncio.run(scenario())
    assert sent == sorted(sent) and len(set(sent)) == len(sent), sent
    assert sent[0] == 0.01 and sent[-2:] == [0.7, 0.8], sent
    assert len(sent) == 20 + 2, "the caught-up frames are decimated to the replay budget"
