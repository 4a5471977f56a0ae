"""Fan-out of a running job's frames to websocket clients.

Each client has one bounded slot (the newest frame) that its own sender drains at the client's
rate: a slow client only gets fewer frames; it never holds up the job, the server or other clients.
A bounded history of frames serves the replay for late joiners.
"""

from __future__ import annotations

import asyncio
import time
from collections import deque

from app.messages import FinalMessage, Frame

RATE_WINDOW_S = 1.0  # the job's pace is measured over the frames that arrived in this last span


class Subscriber:
    """One client's view of a job: the newest unsent frame, and the final message once there."""

    def __init__(self) -> None:
        self.latest: Frame | None = None
        self.final: FinalMessage | None = None
        self.dropped = 0
        self.wake = asyncio.Event()  # a frame or the final message is waiting
        self.ended = asyncio.Event()  # the final message is waiting

    def offer(self, frame: Frame) -> None:
        if self.latest is not None:
            self.dropped += 1
        self.latest = frame
        self.wake.set()

    def close(self, final: FinalMessage) -> None:
        self.final = final
        self.wake.set()
        self.ended.set()


class JobStream:
    """The frames of one queued or running job: a bounded history and the live subscribers."""

    def __init__(self, history_limit: int) -> None:
        self.history: list[Frame] = []
        self.history_limit = history_limit
        self.subscribers: set[Subscriber] = set()
        self.final: FinalMessage | None = None
        self._arrivals: deque[tuple[float, float]] = deque()  # (monotonic arrival, frame t) of recent frames

    def publish(self, frame: Frame) -> None:
        now = time.monotonic()
        self._arrivals.append((now, float(frame["t"])))
        while now - self._arrivals[0][0] > RATE_WINDOW_S:
            self._arrivals.popleft()
        self.history.append(frame)
        if len(self.history) > self.history_limit:
            thinned = self.history[::2]  # thin out evenly, keeping the first and the newest frame
            if thinned[-1] is not frame:
                thinned.append(frame)
            self.history = thinned
        for subscriber in self.subscribers:
            subscriber.offer(frame)

    def position(self) -> tuple[float, float, float]:
        """``(t, pace, age)``: the newest frame's simulated time, the simulated seconds the job ran
        per wall-clock second over the last :data:`RATE_WINDOW_S` (0 before two frames), and the
        wall-clock seconds since that frame arrived."""
        if not self._arrivals:
            return 0.0, 0.0, 0.0
        (first_at, first_t), (last_at, last_t) = self._arrivals[0], self._arrivals[-1]
        pace = (last_t - first_t) / (last_at - first_at) if last_at > first_at else 0.0
        return last_t, pace, time.monotonic() - last_at

    def subscribe(self) -> tuple[Subscriber, list[Frame]]:
        """A new subscriber and the frames computed so far (taken together: no gap, no repeat)."""
        subscriber = Subscriber()
        if self.final is not None:
            subscriber.close(self.final)
        else:
            self.subscribers.add(subscriber)
        return subscriber, list(self.history)

    def unsubscribe(self, subscriber: Subscriber) -> None:
        self.subscribers.discard(subscriber)

    def close(self, final: FinalMessage) -> None:
        self.final = final
        for subscriber in self.subscribers:
            subscriber.close(final)
        self.subscribers.clear()
