"""Where jobs run: a pool of local worker processes, or a Dask distributed cluster.

Both report to the job manager through one thread-safe ``report(message)`` call, with the
messages of :mod:`app.messages`: the worker's, plus a :class:`~app.messages.Finished` per job.
Worker loss, by a stated rule, recorded as a job event:

- a local worker process that dies (a crash, ``kill -9``, the OOM killer) has its job finished as
  ``failed``, never re-run (the job may be what killed it; ``POST /api/jobs/{id}/rerun`` runs it
  again), with a ``worker_lost`` event naming the process, its exit code and the sample reached;
  the worker is replaced;
- a Dask worker lost mid-job has its task rescheduled by the Dask scheduler on another worker (up to
  ``distributed.scheduler.allowed-failures`` times, then the job fails with ``KilledWorker``); each
  move is recorded as a ``rescheduled`` event naming the worker lost and the one that took it over.

Live config edits of a running job reach a local worker through a one-way pipe of its own; the
Dask executor does not take them. Whether a client watches a job (its frames are sent at once, not
batched: app.api.worker) reaches a local worker through a shared value, a Dask task through a Dask
event it polls.
"""

from __future__ import annotations

import asyncio
import multiprocessing as mp
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from itertools import pairwise
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any, Protocol

from app.api.settings import Settings
from app.api.worker import (
    JobSpec,
    exit_with_parent,
    outcome_of,
    run_and_write,
    simulate_job,
    write_failure,
    write_results,
)
from app.messages import Event as JobEvent
from app.messages import Finished, Outcome, WorkerMessage, failure
from app.simulate import RunResult

Report = Callable[[WorkerMessage], None]
CANCEL_POLL_S = 0.25  # how often a Dask task asks the scheduler whether it was cancelled, or is watched
TOPIC = "uuv-jobs"
PLACED = "placed"  # a Dask task's first message on TOPIC: which worker runs it (kept by the executor)
STOP_JOIN_S = 5.0  # how long a stopping executor waits for its workers (all together) before killing them


class Executor(Protocol):
    """Runs at most ``capacity`` jobs at once; the job manager queues the rest."""

    name: str
    capacity: int

    async def start(self, report: Report) -> None: ...

    def submit(self, spec: JobSpec) -> None: ...

    def cancel(self, job_id: str) -> None: ...

    def update(self, job_id: str, overrides: dict[str, Any]) -> bool:
        """Hand dotted overrides to the running job; False if this executor cannot reach it."""
        ...

    def watch(self, job_id: str, watched: bool) -> None:
        """Tell the running job whether a client watches it now."""
        ...

    async def stop(self) -> None: ...


def _pending_updates(edits: Connection, seq: int) -> dict[str, Any] | None:
    """The live edits sent for job ``seq`` since the last call, merged (later ones win); stale ones dropped."""
    merged: dict[str, Any] = {}
    while edits.poll():
        target, overrides = edits.recv()
        if target == seq:
            merged.update(overrides)
    return merged or None


def _worker_main(conn: Connection, cancel_seq: Any, edits: Connection, watched_seq: Any) -> None:
    """A local worker process: run job after job received on ``conn`` until it receives None.

    Ctrl-C in a terminal reaches the whole process group: the worker ignores it, and the server,
    which stops its workers itself, marks their jobs interrupted.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    exit_with_parent()
    while (item := conn.recv()) is not None:
        seq, spec = item
        outcome = run_and_write(
            spec,
            conn.send,
            partial(_raised_for, cancel_seq, seq),
            partial(_pending_updates, edits, seq),
            partial(_raised_for, watched_seq, seq),
        )
        conn.send(Finished(kind="finished", job=spec.job_id, outcome=outcome))


def _raised_for(flag: Any, seq: int) -> bool:
    """Whether the shared ``flag`` (the seq of the job it is raised for) is raised for job ``seq``."""
    return bool(flag.value == seq)


def _worker_lost(pid: int | None, code: int | None, last_t: float, sample_time: float) -> JobEvent:
    """The event of a job whose local worker process died: who, how, and how far the job had got."""
    how = f"killed by {signal.Signals(-code).name}" if code is not None and code < 0 else f"exit code {code}"
    k = round(last_t / sample_time) if sample_time > 0 else 0
    return JobEvent(
        k=k,
        t=last_t,
        kind="worker_lost",
        detail=f"local worker process {pid} died ({how}) after t = {last_t:.2f} s; the job is failed, not "
        "re-run (a job may be what killed its worker): POST /api/jobs/{id}/rerun runs it again",
    )


class _Slot:
    """One worker process, the pipe to it, and the job it runs.

    A pipe per worker (not one shared queue) means a worker killed mid-message can only break
    its own channel, never hold a lock the others need.
    """

    def __init__(self, ctx: Any) -> None:
        self.conn, child = ctx.Pipe(duplex=True)
        self.cancel_seq = ctx.RawValue("q", -1)  # lock-free: a killed worker cannot hold it
        self.watched_seq = ctx.RawValue("q", -1)  # the job a client watches
        edits, self.edits = ctx.Pipe(duplex=False)  # live config edits, tagged with the job's seq
        self.process = ctx.Process(
            target=_worker_main, args=(child, self.cancel_seq, edits, self.watched_seq), daemon=True
        )
        self.process.start()
        child.close()
        edits.close()
        self.job: str | None = None
        self.seq = -1
        self.sample_time = 0.0  # the running job's T (s), and the time of its last frame
        self.last_t = 0.0


class LocalExecutor:
    """``workers`` spawned processes, each running one job at a time."""

    name = "local"

    def __init__(self, workers: int) -> None:
        self.capacity = workers
        self._ctx = mp.get_context("spawn")
        self._slots: list[_Slot] = []
        self._lock = threading.Lock()
        self._seq = 0
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None

    async def start(self, report: Report) -> None:
        self._report = report
        self._slots = [_Slot(self._ctx) for _ in range(self.capacity)]
        self._thread = threading.Thread(target=self._listen, daemon=True, name="uuv-workers")
        self._thread.start()

    def submit(self, spec: JobSpec) -> None:
        with self._lock:
            slot = next((s for s in self._slots if s.job is None), None)
            if slot is None:
                raise RuntimeError("no idle worker")
            self._seq += 1
            slot.job, slot.seq = spec.job_id, self._seq
            slot.sample_time, slot.last_t = float(spec.config["T"]), 0.0
            try:
                slot.conn.send((slot.seq, spec))
            except OSError:
                pass  # the worker just died: the listener replaces it and fails this job

    def cancel(self, job_id: str) -> None:
        with self._lock:
            for slot in self._slots:
                if slot.job == job_id:
                    slot.cancel_seq.value = slot.seq

    def update(self, job_id: str, overrides: dict[str, Any]) -> bool:
        with self._lock:
            slot = next((s for s in self._slots if s.job == job_id), None)
            if slot is None:
                return False
            try:
                slot.edits.send((slot.seq, overrides))
            except OSError:
                return False  # the worker just died: the listener fails its job
            return True

    def watch(self, job_id: str, watched: bool) -> None:
        with self._lock:
            for slot in self._slots:
                if slot.job == job_id:
                    slot.watched_seq.value = slot.seq if watched else -1

    def _listen(self) -> None:
        """Forward the workers' messages; replace a worker that died and fail its job."""
        while not self._stopping.is_set():
            with self._lock:
                handles: dict[Any, _Slot] = {s.conn: s for s in self._slots}
                handles.update({s.process.sentinel: s for s in self._slots})
            for ready in wait(list(handles), timeout=0.2):
                slot = handles[ready]
                if ready is slot.conn:
                    self._receive(slot)
                elif not self._stopping.is_set():
                    self._replace(slot)

    def _receive(self, slot: _Slot) -> None:
        try:
            message = slot.conn.recv()
        except (EOFError, OSError):
            return  # the worker died; its sentinel reports it
        if message["kind"] == "finished":
            with self._lock:
                if slot.job == message["job"]:
                    slot.job = None
        elif message["kind"] == "progress":
            slot.last_t = message["frame"]["t"]
        self._report(message)

    def _replace(self, slot: _Slot) -> None:
        with self._lock:
            if slot not in self._slots:
                return
            slot.process.join(1.0)  # reap it, so that its exit code is known
            job, code, pid = slot.job, slot.process.exitcode, slot.process.pid
            slot.conn.close()
            slot.edits.close()
            self._slots[self._slots.index(slot)] = _Slot(self._ctx)
        if job is not None:
            outcome = failure(f"worker process died (exit code {code}) while running the job")
            outcome["events"].append(_worker_lost(pid, code, slot.last_t, slot.sample_time))
            self._report(Finished(kind="finished", job=job, outcome=outcome))

    async def stop(self) -> None:
        self._stopping.set()
        if self._thread is not None:
            await asyncio.to_thread(self._thread.join, STOP_JOIN_S)
        await asyncio.to_thread(self._shut_down, list(self._slots))

    @staticmethod
    def _shut_down(slots: list[_Slot]) -> None:
        for slot in slots:
            try:
                slot.conn.send(None) if slot.job is None else slot.process.terminate()
            except OSError:
                slot.process.terminate()
        deadline = time.monotonic() + STOP_JOIN_S  # one wait for them all, not one each
        for slot in slots:
            slot.process.join(max(0.0, deadline - time.monotonic()))
            if slot.process.is_alive():
                slot.process.kill()
                slot.process.join(1.0)
            slot.conn.close()
            slot.edits.close()


def _cancel_event_name(job_id: str) -> str:
    return f"uuv-cancel-{job_id}"


def _watch_event_name(job_id: str) -> str:
    return f"uuv-watch-{job_id}"


def dask_task(spec: JobSpec) -> RunResult | Outcome:
    """The Dask task of one job: returns the full RunResult (or a failure outcome) to the server."""
    from distributed import Event, get_worker

    worker = get_worker()
    worker.log_event(TOPIC, {"kind": PLACED, "job": spec.job_id, "worker": worker.address})
    cancel_event, watch_event = Event(_cancel_event_name(spec.job_id)), Event(_watch_event_name(spec.job_id))
    last_poll, was_cancelled, is_watched = 0.0, False, False

    def poll() -> None:
        nonlocal last_poll, was_cancelled, is_watched
        now = time.monotonic()
        if not was_cancelled and now - last_poll >= CANCEL_POLL_S:
            last_poll, was_cancelled, is_watched = now, cancel_event.is_set(), watch_event.is_set()

    def cancelled() -> bool:
        poll()
        return was_cancelled

    def watched() -> bool:
        poll()
        return is_watched

    return simulate_job(spec, lambda message: worker.log_event(TOPIC, message), cancelled, watched=watched)


class DaskExecutor:
    """Jobs as tasks on a Dask cluster; progress and frames come back on a Dask event topic.

    The task returns the run's result to the server, which writes the files: workers need no
    access to the data dir.
    """

    name = "dask"

    def __init__(self, address: str, capacity: int) -> None:
        self.address = address
        self.capacity = capacity
        self._tasks: dict[str, asyncio.Task[None]] = {}
        self._placed: dict[str, list[str]] = {}  # job -> the workers its task was started on, in order
        self._watched: set[str] = set()  # jobs whose watch event is set (cleared when they end)
        self._writer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="uuv-write")

    async def start(self, report: Report) -> None:
        from distributed import Client

        self._report = report
        self._client = await Client(self.address, asynchronous=True)
        self._client.subscribe_topic(TOPIC, self._on_event)

    def _on_event(self, event: tuple[float, Any]) -> None:
        message = event[1]
        if message.get("kind") == PLACED:
            self._placed.setdefault(message["job"], []).append(message["worker"])
        else:
            self._report(message)

    def submit(self, spec: JobSpec) -> None:
        future = self._client.submit(
            dask_task, spec, key=f"uuv-job-{spec.job_id}-{time.time_ns()}", pure=False, retries=0
        )
        self._tasks[spec.job_id] = asyncio.create_task(self._finish(spec, future))

    async def _finish(self, spec: JobSpec, future: Any) -> None:
        try:
            outcome = await self._outcome(spec, future)
            placed = self._placed.get(spec.job_id, [])
            if future.status == "finished":  # the worker holding the result ran the last attempt
                holders = (await self._client.who_has([future])).get(future.key, ())
                placed = placed + [w for w in holders[:1] if not placed or placed[-1] != w]
        finally:
            self._tasks.pop(spec.job_id, None)
            self._placed.pop(spec.job_id, None)
            if spec.job_id in self._watched:
                self._set_watch(spec.job_id, False)
        outcome["events"][:0] = [_rescheduled(lost, new) for lost, new in pairwise(placed)]
        self._report(Finished(kind="finished", job=spec.job_id, outcome=outcome))

    async def _outcome(self, spec: JobSpec, future: Any) -> Outcome:
        try:
            result: RunResult | Outcome = await future
        except Exception as exc:  # noqa: BLE001 - a lost or failed task is that job's failure
            return failure(f"dask task failed: {type(exc).__name__}: {exc}")
        if isinstance(result, dict):
            return result
        try:
            await asyncio.get_running_loop().run_in_executor(self._writer, _write, result, spec)
        except Exception as exc:  # noqa: BLE001 - a run whose files cannot be written has failed
            return write_failure(exc, Path(spec.out_dir))
        return outcome_of(result)

    def cancel(self, job_id: str) -> None:
        from distributed import Event

        if job_id in self._tasks:
            asyncio.ensure_future(Event(_cancel_event_name(job_id), client=self._client).set())

    def update(self, job_id: str, overrides: dict[str, Any]) -> bool:
        return False  # Dask tasks take no live edits: the caller restarts the job instead

    def watch(self, job_id: str, watched: bool) -> None:
        if job_id in self._tasks:
            self._set_watch(job_id, watched)

    def _set_watch(self, job_id: str, watched: bool) -> None:
        from distributed import Event

        event = Event(_watch_event_name(job_id), client=self._client)
        asyncio.ensure_future(event.set() if watched else event.clear())
        (self._watched.add if watched else self._watched.discard)(job_id)

    async def stop(self) -> None:
        from distributed import Event

        running = dict(self._tasks)
        await asyncio.gather(
            *(Event(_cancel_event_name(j), client=self._client).set() for j in running), return_exceptions=True
        )
        for task in running.values():
            task.cancel()
        await asyncio.gather(*running.values(), return_exceptions=True)
        await self._client.close()
        self._writer.shutdown(wait=True)


def _rescheduled(lost: str, new: str) -> JobEvent:
    """The event of a Dask task moved to another worker: it ran again from its start."""
    return JobEvent(
        k=0,
        t=0.0,
        kind="rescheduled",
        detail=f"the Dask worker {lost} running the job was lost; the scheduler rescheduled it on {new}, "
        "which ran it again from t = 0",
    )


def _write(result: RunResult, spec: JobSpec) -> None:
    write_results(result, Path(spec.out_dir), spec.figures)


def make_executor(settings: Settings) -> Executor:
    """The executor the settings name."""
    if settings.executor == "dask" and settings.scheduler:
        return DaskExecutor(settings.scheduler, settings.workers)
    return LocalExecutor(settings.workers)
