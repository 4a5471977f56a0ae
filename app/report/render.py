"""A run's figures off the critical path: rendered after its results are stored, or beside writing them.

- :func:`render_later`: one background thread per process renders, figure after figure, while
  the process goes on (a service worker takes its next job); a job is complete without them.
- :class:`FigurePool`: worker processes for ``uuv run``, forked before the simulation so that
  matplotlib is imported while it runs; each renders a share of the figures.

Every PNG is written atomically (app.report.figures.save_figure): a reader sees a figure whole or
not at all. A figure that fails to render is reported on stderr and skipped.
"""

from __future__ import annotations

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


def _render_share(result: RunResult, out_dir: Path, share: int, shares: int) -> list[Path]:
    from app.report.figures import FIGURES

    return render(result, out_dir, list(FIGURES)[share::shares])


class FigurePool:
    """``workers`` processes that render a run's figures in parallel (a context manager)."""

    def __init__(self, workers: int = 2) -> None:
        self.workers = workers
        self._pool = ProcessPoolExecutor(max_workers=workers)
        for _ in range(workers):
            self._pool.submit(_warm_up)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self._pool.shutdown(wait=True)

    def submit(self, result: RunResult, out_dir: Path) -> list[Future[list[Path]]]:
        """Start rendering every figure of ``result`` into ``out_dir``, a share per worker."""
        return [self._pool.submit(_render_share, result, out_dir, i, self.workers) for i in range(self.workers)]
