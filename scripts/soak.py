"""A soak of the job service: many short jobs through a real ``uuv serve`` (127.0.0.1, 2 workers),
then what grew. Prints its figures and writes them into docs/reliability.md (the "Soak" section,
which scripts/reliability.py keeps when it rewrites the rest).

    nice -n 10 .venv/bin/python -m scripts.soak [--jobs 1000] [--out docs/reliability.md]   (from the repository root)

The mix, drawn with a fixed seed: plain short runs of every fast preset, runs with config overrides,
runs failing on purpose (a diverging gain), runs cancelled (queued or mid-run), and paced runs
edited live mid-run. Measured: resident memory and open file descriptors of the server and of each
worker after warm-up and at the end, the database's size, the p50/p99 latency of ``GET /api/jobs``
after warm-up and at the end, and every accepted job found again, ended as its kind expects.
Bounded: ``--jobs`` jobs at most ``IN_FLIGHT`` at a time, each waited for at most ``JOB_TIMEOUT_S``.
"""

from __future__ import annotations

import argparse
import os
import platform
import random
import statistics
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import psutil

from app.messages import ENDED
from app.version import code_version
from tests.probe import ServiceProcess

PRESETS = ("case1", "case2", "case2-literal", "case2-large-disturbance", "remus-spiral")
KINDS = (("plain", 50), ("overrides", 15), ("failing", 10), ("cancelled", 15), ("live", 10))  # kind, weight
EXPECTED = {
    "plain": {"succeeded"},
    "overrides": {"succeeded"},
    "failing": {"failed"},
    "cancelled": {"cancelled", "succeeded"},  # a cancel may arrive after a short run ended
    "live": {"succeeded"},
}
IN_FLIGHT = 8  # jobs driven at once (each by a client thread), under the per-client limit
JOB_TIMEOUT_S = 300.0
POLL_S = 0.25
LATENCY_REQUESTS = 200  # GET /api/jobs timed at each checkpoint
SAMPLE_S = 2.0  # how often memory and descriptors are sampled
WARM_UP = 0.1  # the fraction of the jobs after which the warm-up figures are taken
START_MARK, END_MARK = "<!-- soak:start -->", "<!-- soak:end -->"


def job_body(kind: str, rng: random.Random) -> dict[str, Any]:
    """The request of one job of ``kind``."""
    preset = rng.choice(PRESETS)
    duration = round(rng.uniform(0.1, 0.3), 2)
    body: dict[str, Any] = {"preset": preset, "overrides": {"duration": duration}, "figures": False}
    if kind == "overrides":
        body["overrides"] |= {
            "fttsmc.k1": round(rng.uniform(0.2, 0.4), 3),
            "disturbance.frequency": round(rng.uniform(0.5, 2.0), 2),
        }
    elif kind == "failing":
        body["overrides"] |= {"fttsmc.C1": 10000, "fttsmc.C2": 10000}  # diverges: fails with its reason
    elif kind in ("cancelled", "live"):
        body["overrides"]["duration"] = 2.0
        body["pace"] = 2.0  # lasts about a second: time to cancel or edit it mid-run
    return body


@dataclass
class Outcome:
    kind: str
    job_id: str | None
    status: str | None = None
    answer: int = 0
    edit: int | None = None  # the live edit's HTTP status, for a live job


@dataclass
class Sample:
    done: int
    server_rss: int
    server_fds: int
    workers: dict[int, tuple[int, int]] = field(default_factory=dict)  # pid -> (rss, fds)


def drive(http: httpx.Client, kind: str, body: dict[str, Any], rng: random.Random) -> Outcome:
    """Submit one job, cancel or edit it as its kind asks, and wait for it to end."""
    answer = http.post("/api/jobs", json=body)
    if answer.status_code != 202:
        return Outcome(kind, None, answer=answer.status_code)
    job_id = answer.json()["id"]
    outcome = Outcome(kind, job_id, answer=202)
    if kind == "cancelled":
        time.sleep(rng.uniform(0.0, 1.0))  # some while queued, some mid-run
        http.post(f"/api/jobs/{job_id}/cancel")
    elif kind == "live":
        deadline = time.monotonic() + JOB_TIMEOUT_S
        while time.monotonic() < deadline and http.get(f"/api/jobs/{job_id}").json()["status"] == "queued":
            time.sleep(POLL_S / 2)
        edit = http.post(f"/api/jobs/{job_id}/updates", json={"overrides": {"fttsmc.k1": 0.35}})
        outcome.edit = edit.status_code
    deadline = time.monotonic() + JOB_TIMEOUT_S
    while time.monotonic() < deadline:
        status = http.get(f"/api/jobs/{job_id}").json()["status"]
        if status in ENDED:
            outcome.status = status
            break
        time.sleep(POLL_S)
    return outcome


def process_figures(server: ServiceProcess, done: int) -> Sample:
    assert server.process is not None
    parent = psutil.Process(server.process.pid)
    sample = Sample(done, parent.memory_info().rss, parent.num_fds())
    for child in parent.children():
        try:  # the worker processes only: not the resource tracker, nor a compiler a run started
            if any("spawn_main" in part for part in child.cmdline()):
                sample.workers[child.pid] = (child.memory_info().rss, child.num_fds())
        except psutil.NoSuchProcess:
            pass
    return sample


def latency(http: httpx.Client) -> dict[str, float]:
    """p50 and p99 of ``GET /api/jobs`` (its default page), in ms."""
    times = []
    for _ in range(LATENCY_REQUESTS):
        started = time.perf_counter()
        http.get("/api/jobs").raise_for_status()
        times.append((time.perf_counter() - started) * 1000)
    times.sort()
    return {"p50": statistics.median(times), "p99": times[int(0.99 * (len(times) - 1))]}


def database_bytes(data: Path) -> int:
    return sum(p.stat().st_size for p in data.glob("jobs.db*"))


def tree_bytes(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def soak(jobs: int, seed: int) -> dict[str, Any]:
    rng = random.Random(seed)
    kinds = rng.choices([k for k, _ in KINDS], weights=[w for _, w in KINDS], k=jobs)
    bodies = [job_body(kind, rng) for kind in kinds]
    data = Path(tempfile.mkdtemp(prefix="uuv-soak-")) / "data"
    server = ServiceProcess(data, workers=2)
    server.start()
    samples: list[Sample] = []
    outcomes: list[Outcome] = []
    lock = threading.Lock()
    stop = threading.Event()
    checkpoints: dict[str, dict[str, Any]] = {}

    def sampler() -> None:
        while not stop.wait(SAMPLE_S):
            with lock:
                done = len(outcomes)
            samples.append(process_figures(server, done))

    def one(i: int) -> Outcome:
        with httpx.Client(base_url=server.base, timeout=60) as http:
            outcome = drive(http, kinds[i], bodies[i], random.Random(seed + i))
        with lock:
            outcomes.append(outcome)
            done = len(outcomes)
        if done == max(1, int(WARM_UP * jobs)):
            checkpoints["warm"] = checkpoint(server, data)
        return outcome

    watcher = threading.Thread(target=sampler, daemon=True)
    watcher.start()
    started = time.monotonic()
    try:
        with ThreadPoolExecutor(IN_FLIGHT) as pool:
            list(pool.map(one, range(jobs)))
        wall_s = time.monotonic() - started
        checkpoints["end"] = checkpoint(server, data)
        listed = listed_ids(server)
    finally:
        stop.set()
        watcher.join()
        server.close()
    return summarize(jobs, seed, outcomes, samples, checkpoints, listed, wall_s)


def checkpoint(server: ServiceProcess, data: Path) -> dict[str, Any]:
    with httpx.Client(base_url=server.base, timeout=60) as http:
        timing = latency(http)
    figures = process_figures(server, -1)
    return {
        "latency": timing,
        "server_rss": figures.server_rss,
        "server_fds": figures.server_fds,
        "workers": figures.workers,
        "db_bytes": database_bytes(data),
        "data_bytes": tree_bytes(data),
    }


def listed_ids(server: ServiceProcess) -> set[str]:
    ids: set[str] = set()
    offset = 0
    while True:
        page = server.http.get("/api/jobs", params={"limit": 500, "offset": offset}).json()["data"]
        ids.update(j["id"] for j in page)
        if len(page) < 500:
            return ids
        offset += 500


def window(samples: list[Sample], low: int, high: int) -> list[Sample]:
    return [s for s in samples if low <= s.done < high] or samples[-1:]


def summarize(
    jobs: int,
    seed: int,
    outcomes: list[Outcome],
    samples: list[Sample],
    checkpoints: dict[str, dict[str, Any]],
    listed: set[str],
    wall_s: float,
) -> dict[str, Any]:
    warm_n = max(1, int(WARM_UP * jobs))
    early = window(samples, warm_n, 2 * warm_n)  # the samples just after warm-up ...
    late = window(samples, jobs - warm_n, jobs + 1)  # ... and over the last tenth

    def median(values: list[int]) -> float:
        return float(statistics.median(values)) if values else 0.0

    server_rss = (median([s.server_rss for s in early]), median([s.server_rss for s in late]))
    tenths = [median([s.server_rss for s in window(samples, i * warm_n, (i + 1) * warm_n)]) for i in range(10)]
    pids = sorted({pid for s in samples for pid in s.workers})
    workers = {
        pid: (
            median([s.workers[pid][0] for s in early if pid in s.workers]),
            median([s.workers[pid][0] for s in late if pid in s.workers]),
            max(s.workers[pid][1] for s in samples if pid in s.workers),
        )
        for pid in pids
    }
    accepted = [o for o in outcomes if o.job_id is not None]
    unexpected = [o for o in accepted if o.status not in EXPECTED[o.kind]]
    lost = [o for o in accepted if o.job_id not in listed or o.status is None]
    by_kind: dict[str, dict[str, int]] = {}
    for o in outcomes:
        counts = by_kind.setdefault(o.kind, {})
        key = o.status or f"http {o.answer}"
        counts[key] = counts.get(key, 0) + 1
    edits: dict[str, int] = {}
    for o in outcomes:
        if o.edit is not None:
            edits[str(o.edit)] = edits.get(str(o.edit), 0) + 1
    return {
        "jobs": jobs,
        "seed": seed,
        "wall_s": wall_s,
        "accepted": len(accepted),
        "refused": len(outcomes) - len(accepted),
        "by_kind": by_kind,
        "edits": edits,
        "unexpected": [(o.kind, o.job_id, o.status) for o in unexpected][:10],
        "unexpected_n": len(unexpected),
        "lost": len(lost),
        "server_rss": server_rss,
        "server_rss_tenths": tenths,
        "workers": workers,
        "server_fds": (checkpoints["warm"]["server_fds"], checkpoints["end"]["server_fds"]),
        "server_fds_max": max(s.server_fds for s in samples) if samples else 0,
        "checkpoints": checkpoints,
        "samples": len(samples),
    }


def mib(n: float) -> str:
    return f"{n / 2**20:.0f} MiB"


def growth(before: float, after: float) -> str:
    return f"{100 * (after - before) / before:+.1f} %" if before else "n/a"


def report(s: dict[str, Any], command: str) -> str:
    warm, end = s["checkpoints"]["warm"], s["checkpoints"]["end"]
    kinds = "; ".join(
        f"{kind}: " + ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))
        for kind, counts in sorted(s["by_kind"].items())
    )
    rows = [
        ("jobs submitted / accepted / refused", f"{s['jobs']} / {s['accepted']} / {s['refused']}"),
        ("wall time", f"{s['wall_s']:.0f} s ({s['jobs'] / s['wall_s']:.1f} jobs/s, {IN_FLIGHT} in flight)"),
        ("how they ended, by kind", kinds),
        ("live edits answered", ", ".join(f"{n} x HTTP {code}" for code, n in sorted(s["edits"].items()))),
        ("ended otherwise than their kind expects", str(s["unexpected_n"])),
        ("**jobs lost** (accepted, then not found or never ended)", f"**{s['lost']}**"),
        (
            "server RSS after warm-up -> end (median of samples)",
            f"{mib(s['server_rss'][0])} -> {mib(s['server_rss'][1])} ({growth(*s['server_rss'])})",
        ),
        ("server RSS over each tenth of the jobs (median)", ", ".join(mib(v) for v in s["server_rss_tenths"])),
    ]
    for i, (pid, (early, late, fds)) in enumerate(sorted(s["workers"].items()), 1):
        rows.append(
            (f"worker {i} (pid {pid}) RSS after warm-up -> end", f"{mib(early)} -> {mib(late)} ({growth(early, late)})")
        )
        rows.append((f"worker {i} open file descriptors, most seen", str(fds)))
    rows += [
        (
            "server open file descriptors after warm-up -> end (most seen)",
            f"{s['server_fds'][0]} -> {s['server_fds'][1]} ({s['server_fds_max']})",
        ),
        ("database (jobs.db and its WAL) after warm-up -> end", f"{mib(warm['db_bytes'])} -> {mib(end['db_bytes'])}"),
        ("data dir after warm-up -> end", f"{mib(warm['data_bytes'])} -> {mib(end['data_bytes'])}"),
        (
            f"`GET /api/jobs` p50 / p99 after warm-up ({LATENCY_REQUESTS} requests)",
            f"{warm['latency']['p50']:.1f} / {warm['latency']['p99']:.1f} ms",
        ),
        ("`GET /api/jobs` p50 / p99 at the end", f"{end['latency']['p50']:.1f} / {end['latency']['p99']:.1f} ms"),
    ]
    table = "\n".join(["| measure | value |", "|---|---|", *(f"| {k} | {v} |" for k, v in rows)])
    return (
        f"{START_MARK}\n## Soak\n\n"
        f"Made by `{command}` on {time.strftime('%Y-%m-%d', time.gmtime())} (version {code_version()}, "
        f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores shared with other work, Python "
        f"{platform.python_version()}): {s['jobs']} short jobs through a real `uuv serve` on 127.0.0.1 with 2 "
        f"worker processes, seed {s['seed']}; warm-up is the first {int(WARM_UP * 100)} % of the jobs. Memory and "
        f"descriptors sampled every {SAMPLE_S:.0f} s ({s['samples']} samples).\n\n{table}\n{END_MARK}\n"
    )


def write_section(out: Path, section: str) -> None:
    """Put ``section`` in place of the soak section of ``out`` (appended if it has none)."""
    text = out.read_text() if out.exists() else ""
    if START_MARK in text and END_MARK in text:
        head, rest = text.split(START_MARK, 1)
        text = head + section + rest.split(END_MARK, 1)[1].lstrip("\n")
    else:
        text = text.rstrip("\n") + "\n\n" + section
    out.write_text(text)


def keep_section(old: str, new: str) -> str:
    """``new`` (scripts/reliability.py's page) with the soak section of ``old`` kept at its end."""
    if START_MARK not in old or END_MARK not in old:
        return new
    section = START_MARK + old.split(START_MARK, 1)[1].split(END_MARK, 1)[0] + END_MARK + "\n"
    return new.rstrip("\n") + "\n\n" + section


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=20)
    parser.add_argument("--out", type=Path, default=Path("docs/reliability.md"), help="'-' to only print")
    args = parser.parse_args(argv)
    if args.jobs < 10:
        parser.error("--jobs: at least 10 (a tenth is the warm-up)")
    summary = soak(args.jobs, args.seed)
    command = "nice -n 10 .venv/bin/python -m scripts.soak" + (f" --jobs {args.jobs}" if args.jobs != 1000 else "")
    section = report(summary, command)
    print(section)
    if str(args.out) != "-":
        write_section(args.out, section)
    return 0 if summary["lost"] == 0 and summary["unexpected_n"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
