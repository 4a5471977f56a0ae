"""Fan-out of a running job's frames to websocket clients.

Each client has one bounded slot (the newest frame) that its own sender drains at the client's
rate: a slow client only gets fewer live frames; it never holds up the job, the server or other
clients. A bounded history of frames serves what a client's rate skipped (and a late joiner's
replay), within the client's :class:`ReplayBudget`. The stream tells its owner when its first client
comes and its last one goes (``on_watch``): a job nobody watches reports its frames in batches.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections import deque
from collections.abc import Callable, Sequence

from app.decimation import spread
from app.messages import FinalMessage, Frame

RATE_WINDOW_S = 1.0  # the job's pace is measured over the frames that arrived in this last span


class Subscriber:
    """One client's view of a job: the newest unsent frame, and the final message once there."""

    def __init__(self) -> None:
        self.latest: Frame | None = None
        self.final: FinalMessage | None = None
        self.wake = asyncio.Event()  # a frame or the final message is waiting
        self.ended = asyncio.Event()  # the final message is waiting

    def offer(self, frame: Frame) -> None:
        self.latest = frame  # replaces the one the client has not taken yet
        self.wake.set()

    def close(self, final: FinalMessage) -> None:
        self.final = final
        self.wake.set()
        self.ended.set()


def evenly(n: int, most: int, first: bool, last: bool) -> list[int]:
    """Indices of at most ``most`` of ``n`` frames in time order, evenly spaced together with the
    frames a client already has on either side of them: the first (the last) of the ``n`` is kept
    when there is none before (after) them. ``first`` and ``last``: :func:`app.decimation.spread`."""
    if most >= n:
        return list(range(n))
    if first and last:
        return [int(i) for i in spread(n, most)]
    low, high = (0 if first else -1), (n - 1 if last else n)  # kept ends, or the frames on either side
    steps = max(1, most + (not first) + (not last) - 1)
    return sorted({round(low + (i + (not first)) * (high - low) / steps) for i in range(most)})


class ReplayBudget:
    """How many frames a client gets besides its live ones: at most ``replay`` over the whole run,
    spent evenly over it (once a share ``p`` of the run is computed, at most ``ceil(p * replay)``),
    the run's last sample always (unless ``replay`` is 0)."""

    def __init__(self, replay: int) -> None:
        self.replay = replay
        self.spent = 0

    def take(self, frames: Sequence[Frame], progress: float, first: bool) -> list[Frame]:
        """What the budget allows of ``frames`` (those up to ``progress`` of the run, just before a live
        frame; ``first``: the client has had none before them)."""
        chosen = [frames[i] for i in evenly(len(frames), math.ceil(progress * self.replay) - self.spent, first, False)]
        self.spent += len(chosen)
        return chosen

    def rest(self) -> int:
        """How many frames the rest of the run may have: what is left, and at least its last sample."""
        return max(self.replay - self.spent, min(self.replay, 1))


class JobStream:
    """The frames of one queued or running job: a bounded history and the live subscribers."""

    def __init__(self, history_limit: int, on_watch: Callable[[bool], None] | None = None) -> None:
        self.on_watch = on_watch  # called with True when the first subscriber comes, False when the last goes
        self.history: list[Frame] = []
        self.history_limit = history_limit
        self.progress = 0.0  # the share of the run's samples computed by the newest frame (1: all of them)
        self.subscribers: set[Subscriber] = set()
        self.final: FinalMessage | None = None
        self._arrivals: deque[tuple[float, float]] = deque()  # (monotonic arrival, frame t) of recent frames

    def publish(self, frame: Frame, progress: float, earlier: Sequence[Frame] = ()) -> None:
        """A new frame, computed when ``progress`` of the run was (0 < progress <= 1), after the
        frames ``earlier`` (those of a batch that came with it, for the history only)."""
        now = time.monotonic()
        self._arrivals.append((now, float(frame["t"])))
        while now - self._arrivals[0][0] > RATE_WINDOW_S:
            self._arrivals.popleft()
        self.progress = progress
        self.history.extend(earlier)
        self.history.append(frame)
        while len(self.history) > self.history_limit:
            thinned = self.history[::2]  # thin out evenly, keeping the first and the newest frame
            if thinned[-1] is not frame:
                thinned.append(frame)
            self.history = thinned
        for subscriber in self.subscribers:
            subscriber.offer(frame)

    @property
    def computed(self) -> bool:
        """Whether the run's last sample is in (only the final message is still to come)."""
        return self.progress >= 1.0

    def between(self, after_t: float | None, before_t: float) -> list[Frame]:
        """The history's frames with ``after_t < t < before_t`` (no lower bound for None), in time order."""
        return [f for f in self.history if (after_t is None or f["t"] > after_t) and f["t"] < before_t]

    def position(self) -> tuple[float, float, float]:
        """``(t, pace, age)``: the newest frame's simulated time, the simulated seconds the job ran
        per wall-clock second over the last :data:`RATE_WINDOW_S` (0 before two frames), and the
        wall-clock seconds since that frame arrived."""
        if not self._arrivals:
            return 0.0, 0.0, 0.0
        (first_at, first_t), (last_at, last_t) = self._arrivals[0], self._arrivals[-1]
        pace = (last_t - first_t) / (last_at - first_at) if last_at > first_at else 0.0
        return last_t, pace, time.monotonic() - last_at

    def subscribe(self) -> Subscriber:
        """A new subscriber: offered every frame published from now on, and the final message."""
        subscriber = Subscriber()
        if self.final is not None:
            subscriber.close(self.final)
            return subscriber
        self.subscribers.add(subscriber)
        if len(self.subscribers) == 1 and self.on_watch is not None:
            self.on_watch(True)
        return subscriber

    def unsubscribe(self, subscriber: Subscriber) -> None:
        if subscriber not in self.subscribers:
            return
        self.subscribers.discard(subscriber)
        if not self.subscribers and self.on_watch is not None:
            self.on_watch(False)

    @property
    def watched(self) -> bool:
        """Whether a client follows the job now."""
        return bool(self.subscribers)

    def close(self, final: FinalMessage) -> None:
        self.final = final
        for subscriber in self.subscribers:
            subscriber.close(final)
        self.subscribers.clear()
