"""WS /ws/jobs/{id}: a replay of what was computed so far, live frames at the client's rate (after
catching up with any that came before the first), what the client missed at the end, then the final
message.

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
from app.api.frames import decimate, frames_from_columns
from app.api.manager import JobManager
from app.api.storage import JOB_ID, ResultStore
from app.api.streams import JobStream, Subscriber
from app.decimation import spread
from app.messages import Frame, final_message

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

    Frames always move forward in time. When a job ends, the client first gets the stored samples
    after the last frame it was sent, decimated to ``replay``: a job that ran faster than ``rate``
    (a 4 s case in a fraction of a second) still reaches every client whole."""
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
        subscriber, history = stream.subscribe()
        try:
            replayed = decimate(history, replay)
            await _send_all(websocket, replayed)
            last_t = await _send_live(
                websocket, stream, subscriber, rate, replay, replayed[-1]["t"] if replayed else None
            )
        finally:
            stream.unsubscribe(subscriber)
        missed = await asyncio.to_thread(_stored_frames, app.state.store, job_id, replay, last_t)
        if missed is None:  # no stored series (a run that failed to start): the newest frame, if not sent
            latest = subscriber.latest
            missed = [latest] if latest is not None and (last_t is None or _after(latest, last_t)) else []
        await _send_all(websocket, missed)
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
    spread, the last one kept; None if the job has no stored time series."""
    table = store.timeseries(job_id)
    if table is None:
        return None
    if after_t is not None:
        table = table.filter(pc.greater(table.column("t"), after_t))
    return frames_from_columns(table.take(spread(table.num_rows, limit)).to_pydict())


def _after(frame: Frame, t: float) -> bool:
    return frame["t"] is not None and frame["t"] > t


async def _send_all(websocket: WebSocket, frames: list[Frame]) -> None:
    for frame in frames:
        await websocket.send_json(frame)


async def _send_live(
    websocket: WebSocket, stream: JobStream, subscriber: Subscriber, rate: float, replay: int, after_t: float | None
) -> float | None:
    """Send the newest frame at most ``rate`` times a second until the job ends; the time of the last
    frame sent (``after_t`` if none).

    Frames that arrive while this client waits out its interval replace each other in its one slot;
    the final message cuts the wait short (the frame then in the slot is left to the caller). Those
    that replaced each other before the first live frame (a fast job, a sender that woke late) are
    caught up from the stream's history first, decimated to ``replay``, so that what the client
    sees starts where its replay ended.
    """
    interval = 1.0 / rate
    caught_up = False
    while True:
        await subscriber.wake.wait()
        subscriber.wake.clear()
        if subscriber.final is not None:
            return after_t
        frame, subscriber.latest = subscriber.latest, None
        if frame is not None and (after_t is None or _after(frame, after_t)):
            if not caught_up and subscriber.dropped:
                gap = [f for f in stream.history if (after_t is None or _after(f, after_t)) and f["t"] < frame["t"]]
                await _send_all(websocket, decimate(gap, replay))
            caught_up = True
            await websocket.send_json(frame)
            after_t = frame["t"]
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(subscriber.ended.wait(), interval)
