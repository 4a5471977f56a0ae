"""What runs inside a worker (a local process or a Dask task): one job, start to end.

The worker reports through ``send`` (the typed dicts of :mod:`app.messages`, so they cross a
multiprocessing pipe or a Dask event topic alike), learns of a cancellation through ``cancelled``,
of live config edits through ``updates`` (dotted overrides, or None; see
:func:`app.simulate.simulate`) and of whether anyone watches the job (a websocket or scene client)
through ``watched``: a :class:`~app.messages.Started`, then :class:`~app.messages.Progress`, and it
returns the :class:`~app.messages.Outcome`.

The run calls back every :data:`CALLBACK_EVERY` samples (a native batch's length: none is cut
short; a paced run every :data:`PACED_CALLBACK_EVERY`). Frames are made from the run's log at every
1/:data:`PROGRESS_FRAMES` of the run however fast it computes (the stream's history, a late joiner's
replay, then covers a run that took 30 ms). A watched job sends each at once, and more, at most
``frame_hz`` a second; a job nobody watches sends them in batches
(:attr:`~app.messages.Progress.earlier`), at most :data:`UNWATCHED_HZ` reports a second plus one at
every 1/:data:`UNWATCHED_REPORTS` of the run: a study's jobs cost the server a few messages each.
"""

from __future__ import annotations

import math
import os
import shutil
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from app.api.disk import disk_full_message, is_disk_full
from app.config.loader import validate
from app.control.fused import BATCH
from app.messages import EditRecord, Frame, Outcome, WorkerMessage, failure
from app.prepare import prepare
from app.report.files import FIGURES_DIR
from app.report.frames import frame_from_log
from app.report.render import render_later
from app.report.study import study_point
from app.report.writer import result_summary, write_run
from app.sim.runner import RunLog
from app.simulate import RunResult, UpdateSource, simulate

Send = Callable[[WorkerMessage], None]
CALLBACK_EVERY = BATCH  # samples between the callbacks of a run
PACED_CALLBACK_EVERY = 10  # of a paced run (it sleeps between them anyway): smoother live frames, quicker edits
PROGRESS_FRAMES = 100  # a frame at least at every 1/100 of a run: at most 100 more a job than frame_hz sends
UNWATCHED_HZ = 4.0  # most reports a second of a job nobody watches (its frames batched)
UNWATCHED_REPORTS = 10  # and one at least at every 1/10 of its run, however fast it computes
PARTIAL = ".partial"  # a job folder being written (see app/api/storage.py); renamed when complete
ORPHAN_POLL_S = 0.2  # how often a local worker checks that the server that started it is alive


@dataclass(frozen=True)
class JobSpec:
    """Everything a worker needs to run one job (picklable)."""

    job_id: str
    config: dict[str, Any]
    out_dir: str
    figures: bool
    frame_hz: float
    pace: float | None = None  # at most this many times faster than real time; None: no pacing


def outcome_of(result: RunResult) -> Outcome:
    """The small, JSON-ready summary of a finished run that goes back to the server."""
    return {
        "status": result.status,
        "reason": result.reason,
        "metrics": result_summary(result),
        "events": list(result.events),
        "version": result.version,
        "edits": [EditRecord(k=e.k, overrides=e.overrides) for e in result.config.edits],
        "study": study_point(result),
    }


class _Reports:
    """The frames and progress reports of one run, made at its callbacks (see the module's docstring)."""

    def __init__(self, spec: JobSpec, send: Send, watched: Callable[[], bool]) -> None:
        self.job, self.send, self.watched, self.min_gap = spec.job_id, send, watched, 1.0 / spec.frame_hz
        self.grid_row = 0  # the next row of the grid at every 1/PROGRESS_FRAMES of the run
        self.made_at = -math.inf  # when the newest frame was made
        self.batch: list[tuple[float, Frame]] = []  # (progress, frame) made and not sent yet
        self.reported_at, self.reported_progress = -math.inf, 0.0  # the last batch sent

    def __call__(self, log: RunLog) -> None:
        now, total, current = time.perf_counter(), log.t.size, log.n - 1
        live, progress = self.watched(), log.n / total
        rows = []
        while self.grid_row <= current:
            rows.append(self.grid_row)
            self.grid_row += math.ceil(total / PROGRESS_FRAMES)
        if live:
            wanted = now - self.made_at >= self.min_gap
        else:  # a batch ends with the current sample, so that the server knows where the run is
            checkpoint = int(UNWATCHED_REPORTS * progress) > int(UNWATCHED_REPORTS * self.reported_progress)
            wanted = checkpoint or now - self.reported_at >= 1.0 / UNWATCHED_HZ
        due = wanted or log.n == total
        if due and (not rows or rows[-1] != current):
            rows.append(current)
        if rows:
            self.made_at = now
            self.batch += [((k + 1) / total, frame_from_log(log, k)) for k in rows]
        if live:
            for share, frame in self.batch:
                self._report(share, frame, [])
            self.batch.clear()
        elif due:
            self.reported_at, self.reported_progress = now, progress
            self._report(progress, self.batch[-1][1], [frame for _, frame in self.batch[:-1]])
            self.batch.clear()

    def _report(self, progress: float, frame: Frame, earlier: list[Frame]) -> None:
        self.send({"kind": "progress", "job": self.job, "progress": progress, "frame": frame, "earlier": earlier})


def simulate_job(
    spec: JobSpec,
    send: Send,
    cancelled: Callable[[], bool],
    updates: UpdateSource | None = None,
    watched: Callable[[], bool] = lambda: True,
) -> RunResult | Outcome:
    """Run the job's simulation with live progress; a failure outcome instead if it cannot start."""
    send({"kind": "started", "job": spec.job_id})
    reports = _Reports(spec, send, watched)
    paced_from: float | None = None  # when sample 0 ran, as if at `pace`; set once the run is built
    sample_time = float(spec.config["T"])

    def callback(log: RunLog) -> bool:
        nonlocal paced_from
        if spec.pace is not None:  # hold the run back to `pace` times real time, from its first samples
            if paced_from is None:  # not from the submission: a run that compiled first must not sprint after
                paced_from = time.perf_counter() - log.n * sample_time / spec.pace
            ahead = log.n * sample_time / spec.pace - (time.perf_counter() - paced_from)
            if ahead > 0:
                time.sleep(ahead)
        reports(log)
        return not cancelled()

    try:
        cfg = validate(spec.config)
        prepare(  # the run's native libraries, compiled in parallel when missing (once per shape)
            cfg,
            lambda ready, total: send(
                {"kind": "compiling", "job": spec.job_id, "status": {"built": ready, "total": total}}
            ),
        )
        every = CALLBACK_EVERY if spec.pace is None else PACED_CALLBACK_EVERY
        return simulate(cfg, callback=callback, callback_every=every, updates=updates)
    except Exception as exc:  # noqa: BLE001 - any error of a run is reported as that job's failure
        traceback.print_exc()
        return failure(f"{type(exc).__name__}: {exc}")


def write_results(result: RunResult, out_dir: Path, figures: bool) -> None:
    """Write the run's files into ``out_dir`` whole or not at all; then, with ``figures``, start
    rendering its figures into ``out_dir/figures`` in the background (app.report.render).

    The files go to ``<out_dir>.partial`` first, which is renamed to ``out_dir`` once every file is
    written; on any error the partial folder is removed and the error raised. So a reader of
    ``out_dir`` (the API) never sees half a result, whatever fails or is killed mid-write. The job
    is complete without its figures: they appear one by one (each PNG whole), and one that fails
    to render changes nothing else.
    """
    partial = out_dir.with_name(out_dir.name + PARTIAL)
    shutil.rmtree(partial, ignore_errors=True)
    try:
        write_run(result, partial, figures=False, csv=False)  # CSV downloads come from the Parquet copy
        os.replace(partial, out_dir)
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    if figures:
        render_later(result, out_dir / FIGURES_DIR)


def run_and_write(
    spec: JobSpec,
    send: Send,
    cancelled: Callable[[], bool],
    updates: UpdateSource | None = None,
    watched: Callable[[], bool] = lambda: True,
) -> Outcome:
    """Run the job and write its result files into ``spec.out_dir`` (the local executor)."""
    result = simulate_job(spec, send, cancelled, updates, watched)
    if isinstance(result, dict):
        return result
    try:
        write_results(result, Path(spec.out_dir), spec.figures)
    except Exception as exc:  # noqa: BLE001 - a run whose files cannot be written has failed
        traceback.print_exc()
        return write_failure(exc, Path(spec.out_dir))
    return outcome_of(result)


def write_failure(exc: Exception, out_dir: Path) -> Outcome:
    """The outcome of a run whose files could not be written into ``out_dir``; a full disk is named
    as such, with the data dir it is under (``<data_dir>/jobs/<id>``)."""
    detail = f"{type(exc).__name__}: {exc}"
    if is_disk_full(exc):
        return failure(f"{disk_full_message(out_dir.parent.parent, 'the results')} ({detail})")
    return failure(f"writing results failed: {detail}")


def exit_with_parent(poll_s: float = ORPHAN_POLL_S) -> None:
    """End this process soon after the process that started it dies (a server killed with -9).

    A daemon thread watches the parent id; an orphaned worker would otherwise finish its job and
    write files for a job the restarted server has already marked interrupted.
    """
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_s)
        os._exit(3)

    threading.Thread(target=watch, daemon=True, name="uuv-orphan-watch").start()
