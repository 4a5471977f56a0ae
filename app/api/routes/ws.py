"""WS /ws/jobs/{id}: a replay of what was computed so far, live frames at the client's rate, then the final message."""

from __future__ import annotations

import asyncio
import contextlib
from typing import Annotated

from fastapi import APIRouter, Query, WebSocket, WebSocketDisconnect

from app.api.db import Database, JobRow
from app.api.frames import Frame, decimate, frames_from_table
from app.api.jobs import JobManager, final_message
from app.api.storage import JOB_ID, ResultStore
from app.api.streams import Subscriber

router = APIRouter(tags=["ws"])
UNKNOWN_JOB = 4404  # websocket close code for an unknown job id


@router.websocket("/ws/jobs/{job_id}")
async def job_frames(
    websocket: WebSocket,
    job_id: str,
    rate: Annotated[float, Query(gt=0, le=1000, description="Live frames per second of wall time")] = 25.0,
    replay: Annotated[int, Query(ge=0, le=100_000, description="Most frames in the replay")] = 500,
) -> None:
    app = websocket.app
    manager: JobManager = app.state.manager
    await websocket.accept()
    try:
        stream = manager.streams.get(job_id)
        if stream is not None:
            subscriber, history = stream.subscribe()
            try:
                await _send_all(websocket, decimate(history, replay))
                await _send_live(websocket, subscriber, rate, history[-1]["t"] if history else None)
            finally:
                stream.unsubscribe(subscriber)
        else:
            row = _ended_job(app.state.db, job_id)
            if row is None:
                await websocket.close(code=UNKNOWN_JOB, reason=f"no job {job_id!r}")
                return
            await _send_all(websocket, await asyncio.to_thread(_stored_frames, app.state.store, job_id, replay))
            await websocket.send_json(final_message(row.status, row.reason, row.metrics))
        await websocket.close()
    except WebSocketDisconnect:
        return


def _ended_job(db: Database, job_id: str) -> JobRow | None:
    if not JOB_ID.match(job_id):
        return None
    with db.session() as session:
        return session.get(JobRow, job_id)


def _stored_frames(store: ResultStore, job_id: str, limit: int) -> list[Frame]:
    table = store.timeseries(job_id)
    if table is None or limit == 0:
        return []
    every = max(1, -(-table.num_rows // limit))
    last = table.num_rows - 1
    indices = sorted({*range(0, table.num_rows, every), last})[-limit:]
    return frames_from_table(table.take(indices))


async def _send_all(websocket: WebSocket, frames: list[Frame]) -> None:
    for frame in frames:
        await websocket.send_json(frame)


async def _send_live(websocket: WebSocket, subscriber: Subscriber, rate: float, after_t: float | None) -> None:
    """Send the newest frame at most ``rate`` times a second until the job ends, then the final message.

    Frames that arrive while this client waits out its interval replace each other in its one slot;
    the final message cuts the wait short.
    """
    interval = 1.0 / rate

    async def send(frame: Frame | None) -> None:
        if frame is not None and (after_t is None or frame["t"] > after_t):
            await websocket.send_json(frame)

    while True:
        await subscriber.wake.wait()
        subscriber.wake.clear()
        frame, subscriber.latest = subscriber.latest, None
        await send(frame)
        if subscriber.final is not None:
            await send(subscriber.latest)
            await websocket.send_json(subscriber.final)
            return
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(subscriber.ended.wait(), interval)
