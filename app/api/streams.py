"""Fan-out of a running job's frames to websocket clients.

Each client has one bounded slot (the newest frame) that its own sender drains at the client's
rate: a slow client only gets fewer frames; it never holds up the job, the server or other clients.
A bounded history of frames serves the replay for late joiners.
"""

from __future__ import annotations

import asyncio

from app.messages import FinalMessage, Frame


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

    def publish(self, frame: Frame) -> None:
        self.history.append(frame)
        if len(self.history) > self.history_limit:
            thinned = self.history[::2]  # thin out evenly, keeping the first and the newest frame
            if thinned[-1] is not frame:
                thinned.append(frame)
            self.history = thinned
        for subscriber in self.subscribers:
            subscriber.offer(frame)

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
