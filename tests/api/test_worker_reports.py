"""What a worker reports of a run: a job nobody watches sends its frames in a few batches, a watched one
sends each at once; both give the server the same history (a frame at every percent of the run, from
its first sample to its last), and a client that comes mid-run turns the batches into a stream."""

from __future__ import annotations

import math
import time

import pytest

from app.api.worker import PROGRESS_FRAMES, UNWATCHED_HZ, UNWATCHED_REPORTS, JobSpec, simulate_job
from app.config.loader import config_to_dict, load_config
from app.messages import Progress, WorkerMessage

CONFIG = config_to_dict(load_config("case1", {"duration": 12.0}))  # 1200 samples: a frame every 12
SAMPLES = 1200


def run(watched) -> tuple[list[Progress], float]:
    """The progress reports of one run (``watched()`` asked at every callback), and its wall time (s)."""
    sent: list[WorkerMessage] = []
    began = time.perf_counter()
    result = simulate_job(JobSpec("job", CONFIG, "/nowhere", False, 100.0), sent.append, lambda: False, watched=watched)
    assert not isinstance(result, dict) and result.status == "succeeded", result
    return [m for m in sent if m["kind"] == "progress"], time.perf_counter() - began


def history(reports: list[Progress]) -> list[float]:
    """The times of the frames the server's stream gets, in the order it gets them."""
    return [frame["t"] for report in reports for frame in (*report["earlier"], report["frame"])]


def on_the_grid(times: list[float]) -> set[int]:
    """The samples of a frame at every 1/PROGRESS_FRAMES of the run that ``times`` hold."""
    step = math.ceil(SAMPLES / PROGRESS_FRAMES)
    return {k for k in range(0, SAMPLES, step) if any(round(t / 0.01) == k for t in times)}


def test_an_unwatched_run_reports_a_few_batches_that_hold_the_whole_grid():
    reports, elapsed = run(lambda: False)
    most = UNWATCHED_REPORTS + math.ceil(UNWATCHED_HZ * elapsed) + 1
    assert len(reports) <= most, f"{len(reports)} reports in {elapsed:.2f} s (at most {most})"
    times = history(reports)
    assert times == sorted(times) and len(set(times)) == len(times), "frames in time order, none twice"
    assert len(on_the_grid(times)) == PROGRESS_FRAMES, "a frame at every percent of the run"
    assert times[0] == 0.0 and reports[-1]["frame"]["t"] == pytest.approx(11.99) and reports[-1]["progress"] == 1.0
    for report in reports:  # each batch ends at the sample the run had reached: the server knows where it is
        assert report["progress"] == pytest.approx((round(report["frame"]["t"] / 0.01) + 1) / SAMPLES)
    shares = [r["progress"] for r in reports]
    widest = max(b - a for a, b in zip([0.0, *shares], shares, strict=False))
    assert widest <= 1 / UNWATCHED_REPORTS + 0.05, f"progress reported in steps of up to {widest:.2f}: {shares}"


def test_a_watched_run_sends_every_frame_at_once():
    reports, _ = run(lambda: True)
    assert all(r["earlier"] == [] for r in reports), "no batches while a client watches"
    times = history(reports)
    assert times == sorted(times) and len(on_the_grid(times)) == PROGRESS_FRAMES
    assert len(reports) >= PROGRESS_FRAMES, f"only {len(reports)} frames"


def test_a_client_coming_mid_run_turns_the_batches_into_a_stream():
    calls = []

    def watched() -> bool:
        calls.append(None)
        return len(calls) > 20  # a client comes at the 21st callback, about halfway

    reports, _ = run(watched)
    batched = [i for i, r in enumerate(reports) if r["earlier"]]
    assert batched, "the run reported in batches before the client came"
    after = reports[batched[-1] + 1 :]
    assert after and all(r["earlier"] == [] for r in after), "then each frame at once"
    assert len(after) > len(reports[: batched[-1] + 1]), "and many more reports than before"
    times = history(reports)
    assert times == sorted(times) and len(on_the_grid(times)) == PROGRESS_FRAMES, "the history is whole"
