"""WS /ws/jobs/{id}: a replay of what was computed so far, live frames at the client's rate (each after
the frames its rate skipped), the rest of the run from the stored series, then the final message.

The stream goes one way; the only message a client may send is ``{"type": "ping"}`` (answered with
``{"type": "pong"}``). Anything else closes the socket with 1008 (1003 for binary data) and a reason.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math

import pyarrow.compute as pc
from fastapi import APIRouter, WebSocket, WebSocketDisconnect

from app.api.db import Database, JobRow
from app.api.manager import JobManager
from app.api.storage import JOB_ID, ResultStore
from app.api.streams import JobStream, ReplayBudget, Subscriber, evenly
from app.messages import Frame, final_message
from app.report.frames import frames_from_columns

router = APIRouter(tags=["ws"])
UNKNOWN_JOB = 4404  # websocket close code for an unknown job id
MALFORMED = 1008  # websocket close code for a client message that is not {"type": "ping"} (policy violation)
BINARY = 1003  # websocket close code for binary data from the client (unsupported data)
Close = tuple[int, str] | None  # how to close the socket: code and reason; None for a normal close


@router.websocket("/ws/jobs/{job_id}")
async def job_frames(websocket: WebSocket, job_id: str) -> None:
    """Query parameters: ``rate`` (live frames per second of wall time, 0 < rate <= 1000, default 25) and
    ``replay`` (most frames in the replay, 0..100000, default 500); a bad one closes the socket with
    1008 and a reason naming it (checked after the handshake, so that the client can read why).

    Frames always move forward in time and cover the whole run: besides the live frames, the client
    gets at most ``replay`` frames spread over the run (the replay of what came before it, those its
    rate skipped, from the stream's history), and once the run's last sample is computed, the stored
    samples after its last frame: a job that ran faster than ``rate`` (a 4 s case in a fraction of a
    second) reaches every client whole, decimated to ``replay``, whenever it connected."""
    await websocket.accept()
    try:
        rate = _number(websocket, "rate", 25.0, float, 0.0, 1000.0, low_open=True)
        replay = int(_number(websocket, "replay", 500, int, 0, 100_000))
    except ValueError as exc:
        with contextlib.suppress(WebSocketDisconnect, OSError, RuntimeError):
            await websocket.close(code=MALFORMED, reason=str(exc))
        return
    sender = asyncio.create_task(_stream(websocket, job_id, rate, replay))
    watcher = asyncio.create_task(_watch_client(websocket))
    try:
        await asyncio.wait({sender, watcher}, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in (sender, watcher):
            task.cancel()
        await asyncio.gather(sender, watcher, return_exceptions=True)
    ended = watcher if watcher.done() and not watcher.cancelled() else sender
    if ended.cancelled():
        return
    error = ended.exception()
    if isinstance(error, (WebSocketDisconnect, OSError)):
        return  # the client went away
    if error is not None:
        raise error
    if ended is watcher and ended.result() is None:
        return  # the client closed the socket
    code, reason = ended.result() or (1000, "")
    with contextlib.suppress(WebSocketDisconnect, OSError, RuntimeError):
        await websocket.close(code=code, reason=reason)


async def _stream(websocket: WebSocket, job_id: str, rate: float, replay: int) -> Close:
    """Send the job's frames and final message; how to close the socket then."""
    app = websocket.app
    manager: JobManager = app.state.manager
    stream = manager.streams.get(job_id)
    if stream is not None:
        budget = ReplayBudget(replay)
        subscriber = stream.subscribe()
        try:
            last_t = await _follow(websocket, stream, subscriber, rate, budget)
        finally:
            stream.unsubscribe(subscriber)
        limit = budget.rest()
        rest = await asyncio.to_thread(_stored_frames, app.state.store, job_id, limit, last_t)
        if rest is None:  # no stored series (a run that failed): what the stream's history holds
            after = stream.between(last_t, math.inf)
            rest = [after[i] for i in evenly(len(after), limit, last_t is None, True)]
        await _send_all(websocket, rest)
        await websocket.send_json(subscriber.final)
        return None
    row = await asyncio.to_thread(_ended_job, app.state.db, job_id)
    if row is None:
        return UNKNOWN_JOB, f"no job {job_id[:40]!r}"
    stored = await asyncio.to_thread(_stored_frames, app.state.store, job_id, replay)
    await _send_all(websocket, stored or [])
    await websocket.send_json(final_message(row.status, row.reason, row.metrics))
    return None


async def _watch_client(websocket: WebSocket) -> Close:
    """Read what the client sends: None once it disconnects, a close code and reason for a bad message."""
    while True:
        message = await websocket.receive()
        if message["type"] == "websocket.disconnect":
            return None
        text = message.get("text")
        if text is None:
            return BINARY, 'binary data is not accepted; send {"type": "ping"} or nothing'
        try:
            data = json.loads(text)
        except ValueError:
            return MALFORMED, 'malformed message: not JSON; send {"type": "ping"} or nothing'
        if not isinstance(data, dict) or data.get("type") != "ping":
            return MALFORMED, 'malformed message: the only message accepted is {"type": "ping"}'
        await websocket.send_json({"type": "pong"})


def _number(
    websocket: WebSocket, name: str, default: float, kind: type, low: float, high: float, low_open: bool = False
) -> float:
    """The query parameter ``name`` as ``kind`` within its bounds; ValueError with a short reason."""
    raw = websocket.query_params.get(name)
    if raw is None:
        return default
    try:
        value = kind(raw)
    except ValueError:
        value = math.nan
    if not (value > low if low_open else value >= low) or not value <= high:
        bound = f"{low} < {name} <= {high}" if low_open else f"{low} <= {name} <= {high}"
        raise ValueError(
            f"query parameter {name}: need {'an integer' if kind is int else 'a number'} "
            f"with {bound} (got {raw[:20]!r})"
        )
    return value


def _ended_job(db: Database, job_id: str) -> JobRow | None:
    if not JOB_ID.match(job_id):
        return None
    with db.session() as session:
        return session.get(JobRow, job_id)


def _stored_frames(store: ResultStore, job_id: str, limit: int, after_t: float | None = None) -> list[Frame] | None:
    """At most ``limit`` frames of the job's stored samples (those after ``after_t`` if given), evenly
    spread, the last one kept (and the first if no ``after_t``); None if the job has no stored time series."""
    table = store.timeseries(job_id)
    if table is None:
        return None
    if after_t is not None:
        table = table.filter(pc.greater(table.column("t"), after_t))
    return frames_from_columns(table.take(evenly(table.num_rows, limit, after_t is None, True)).to_pydict())


async def _send_all(websocket: WebSocket, frames: list[Frame]) -> None:
    for frame in frames:
        await websocket.send_json(frame)


async def _follow(
    websocket: WebSocket, stream: JobStream, subscriber: Subscriber, rate: float, budget: ReplayBudget
) -> float | None:
    """Send a running job's frames until its final message, or until its last sample is computed;
    the time of the last frame sent (None if none).

    First the history (what was computed before the client came), then the newest frame at most
    ``rate`` times a second, each after the frames of the history it skipped, all within ``budget``:
    the client sees the run from its start, however fast it computes. Frames that arrive while the
    client waits out its interval replace each other in its one slot. Once the run's last sample is
    in, the sender waits for the final message: the caller sends the rest from the stored series, so
    a job faster than ``rate`` reaches the client whole, whenever it connected.
    """
    interval = 1.0 / rate
    last_t: float | None = None
    frame = stream.history[-1] if stream.history else None  # the history up to it is the replay
    while subscriber.final is None:
        if stream.computed:
            await subscriber.ended.wait()
            break
        if frame is not None and (last_t is None or frame["t"] > last_t):
            gap = stream.between(last_t, frame["t"])
            await _send_all(websocket, budget.take(gap, stream.progress, last_t is None))
            await websocket.send_json(frame)
            last_t = frame["t"]
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(subscriber.ended.wait(), interval)
        await subscriber.wake.wait()
        subscriber.wake.clear()
        frame, subscriber.latest = subscriber.latest, None
    return last_t
