"""A run's figures off the critical path: rendered after its results are stored, or beside writing them.

- :func:`render_later`: one background thread per process renders, figure after figure, while
  the process goes on (a service worker takes its next job); a job is complete without them.
- :class:`FigurePool`: processes for ``uuv run``: one, forked before the simulation, imports
  matplotlib while it runs; given the result, it forks the others, and each takes the next figure
  (dearest first) until none is left.

Every PNG is written atomically (app.report.figures.save_figure): a reader sees a figure whole or
not at all. A figure that fails to render is reported on stderr and skipped.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import sys
import traceback
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path
from typing import Self

from app.simulate import RunResult

_BACKGROUND = ThreadPoolExecutor(max_workers=1, thread_name_prefix="uuv-figures")


def render(result: RunResult, out_dir: Path, names: list[str] | None = None) -> list[Path]:
    """The figures ``names`` (all by default) as ``out_dir/<name>.png``; failures are skipped."""
    from app.report.figures import FIGURES, save_figure  # matplotlib only where figures are drawn

    written = []
    for name in FIGURES if names is None else names:
        path = out_dir / f"{name}.png"
        try:
            save_figure(FIGURES[name](result), path)
        except Exception:  # noqa: BLE001 - one figure that cannot be drawn does not stop the others
            print(f"figure {name} of {out_dir} failed:", file=sys.stderr)
            traceback.print_exc()
            continue
        written.append(path)
    return written


def render_later(result: RunResult, out_dir: Path) -> Future[list[Path]]:
    """Render every figure into ``out_dir`` in this process's background thread."""
    return _BACKGROUND.submit(render, result, out_dir)


def _warm_up() -> None:
    import app.report.figures  # noqa: F401 - matplotlib imported while the simulation runs

    gc.freeze()  # all loaded so far stays: the collector scans only the figures' objects, here and in forks


# the figures dearest first, as measured on case2 (tau costs about six times weights): taken in
# this order, the processes finish about together (a figure not listed goes first)
DEAREST_FIRST = (
    "tau",
    "increments",
    "disturbance",
    "errors",
    "profiles",
    "path_3d",
    "velocities",
    "heading",
    "attitude",
    "iterations",
    "weights",
)


def _render_taken(result: RunResult, out_dir: Path, names: list[str], todo: int) -> list[Path]:
    """Render ``names[i]`` for each byte ``i`` this process reads off the pipe ``todo``, until it is empty."""
    written = []
    while taken := os.read(todo, 1):  # a pipe hands each byte to one reader
        written += render(result, out_dir, [names[taken[0]]])
    return written


def _render_forked(result: RunResult, out_dir: Path, processes: int) -> list[Path]:
    """Every figure of ``result``, rendered by this process and ``processes - 1`` forks of it."""
    from app.report.figures import FIGURES

    names = sorted(FIGURES, key=lambda name: DEAREST_FIRST.index(name) if name in DEAREST_FIRST else -1)
    todo, feed = os.pipe()
    os.write(feed, bytes(range(len(names))))
    os.close(feed)
    context = multiprocessing.get_context("fork")
    forks = []
    for _ in range(processes - 1):
        receive, send = context.Pipe(duplex=False)
        fork = context.Process(target=lambda send=send: send.send(_render_taken(result, out_dir, names, todo)))
        fork.start()
        send.close()  # the fork's copy alone: if it dies, receiving ends
        forks.append((fork, receive))
    written = _render_taken(result, out_dir, names, todo)
    os.close(todo)
    for fork, receive in forks:
        try:
            written += receive.recv()
        except EOFError:  # it died before sending: its exit code tells
            pass
        fork.join()
        if fork.exitcode:
            raise ChildProcessError(f"a process rendering the figures of {out_dir} exited with {fork.exitcode}")
    return written


class FigurePool:
    """``workers`` processes that render a run's figures in parallel (a context manager)."""

    def __init__(self, workers: int = 2) -> None:
        self.workers = workers
        self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork"))
        self._pool.submit(_warm_up)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self._pool.shutdown(wait=True)

    def submit(self, result: RunResult, out_dir: Path) -> list[Future[list[Path]]]:
        """Start rendering every figure of ``result`` into ``out_dir``."""
        return [self._pool.submit(_render_forked, result, out_dir, self.workers)]
