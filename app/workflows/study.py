"""A docking study on the command line (``uuv study``): a seeded Monte Carlo over config fields,
with the points ``POST /api/sweeps`` makes of the same request (app.config.points), run in local
worker processes or on a Dask cluster, written as the service's table (``study.csv``),
``study.json``, ``study.md`` and the figures of the error envelope and the entry-plane crossings.
Each run is repeated with its start moved by :data:`PERTURBATION_M` (the robustness check): a run
whose verdict flips is sensitive, its verdict decided by rounding rather than by the scenario."""

from __future__ import annotations

import contextlib
import csv
import re
import shlex
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from app.config.loader import ConfigError, apply_overrides, config_digest
from app.config.points import Point, Range, check_ranges, field_kinds, monte_carlo_points, point_overrides
from app.config.schema import RunConfig
from app.messages import StudyPoint
from app.prepare import prepare
from app.report.measures import HEADLINE_METRICS, Spread, measure_values, spread_of
from app.report.study import (
    Envelope,
    Success,
    common_funnel_radius,
    envelope,
    judged,
    sensitivity,
    study_point,
    success,
    trace_of,
)
from app.report.study_figures import crossings_figure, envelope_figure
from app.report.writer import atomic_write, result_summary, write_json
from app.simulate import simulate
from app.version import code_version
from app.workflows.pool import NATIVE_LOG, native_output_to, quiet_worker

ENVELOPE_PNG, CROSSINGS_PNG = "envelope.png", "crossings.png"
SCHEDULER_TIMEOUT_S = 15  # how long to try to reach a Dask scheduler
PERTURBATION_M = 1e-9  # the robustness check's move of each run's start (initial.perturbation, m)
PERTURBATION = f"{PERTURBATION_M:.0e}".replace("e-0", "e-") + " m"  # as study.md says it: "1e-9 m"
MADE_BY = "Made by `{}`."  # study.md's line with the command that asked for the study (uuv rerun reads it)


@dataclass(frozen=True)
class StudyRun:
    """One run of a study: its point, how it ended, its measures and what it adds to the study."""

    index: int
    point: Point
    status: str
    reason: str
    metrics: dict[str, Any]  # app.report.writer.result_summary (empty if it could not run)
    study: StudyPoint | None
    digest: str  # app.config.loader.config_digest of the run's config
    twin: bool = False  # the robustness check's repetition of run ``index``, its start perturbed


@dataclass(frozen=True)
class Study:
    """What a study asks: the scenario, the ranges its points are drawn from, how many and with what
    seed, and whether each run is repeated with its start perturbed; ``command`` is the line that
    asked for it and ``run_args`` the ``uuv run`` arguments that make ``base`` (for study.md)."""

    base: RunConfig
    ranges: tuple[Range, ...]
    samples: int
    seed: int
    command: str = ""
    robustness: bool = True
    run_args: tuple[str, ...] = ()


def point_config(base: RunConfig, point: Point, integer: dict[str, bool]) -> RunConfig:
    """The validated config of one point of a study."""
    return apply_overrides(base, point_overrides(base, point, integer))


def perturbed(cfg: RunConfig) -> RunConfig:
    """``cfg`` with its start moved by :data:`PERTURBATION_M` more on x, y and z (less, for a config
    already at ``initial.perturbation``'s upper bound)."""
    moved = cfg.initial.perturbation + PERTURBATION_M
    try:
        return apply_overrides(cfg, {"initial.perturbation": moved})
    except ConfigError:
        return apply_overrides(cfg, {"initial.perturbation": cfg.initial.perturbation - PERTURBATION_M})


def study_configs(base: RunConfig, ranges: Sequence[Range], samples: int, seed: int) -> list[tuple[Point, RunConfig]]:
    """The study's points and their validated configs; :class:`ConfigError` naming the field (and the
    point, for a value its config refuses) otherwise."""
    integer = field_kinds(base, [r.field for r in ranges])
    check_ranges(ranges, integer)
    out = []
    for i, point in enumerate(monte_carlo_points(ranges, integer, samples, seed)):
        try:
            out.append((point, point_config(base, point, integer)))
        except ConfigError as exc:
            at = ", ".join(f"{k}={v:.4g}" for k, v in point.items())
            raise ConfigError([(f"point {i} ({at}): {field}", msg) for field, msg in exc.errors]) from None
    return out


def run_point(index: int, point: Point, cfg: RunConfig, twin: bool = False) -> StudyRun:
    """One run of the study, in a worker: simulated, measured, nothing written."""
    prepare(cfg)
    result = simulate(cfg)
    summary = result_summary(result)
    return StudyRun(index, point, result.status, result.reason, summary, study_point(result), config_digest(cfg), twin)


@contextlib.contextmanager
def workers(count: int, scheduler: str | None, log: Path) -> Iterator[Executor]:
    """Local worker processes (their native output to ``log``), or a Dask cluster's at ``scheduler``."""
    if scheduler is None:
        with ProcessPoolExecutor(max_workers=max(1, count), initializer=quiet_worker, initargs=(str(log),)) as pool:
            yield pool
        return
    from distributed import Client

    try:
        client = Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        raise ConfigError([("--scheduler", f"cannot reach the Dask scheduler at {scheduler}: {exc}")]) from None
    with client:
        yield client.get_executor(pure=False)


def run_study(
    study: Study,
    out_dir: Path,
    workers_count: int = 2,
    scheduler: str | None = None,
    on_done: Callable[[StudyRun], None] | None = None,
) -> list[StudyRun]:
    """Run the study (and its robustness check's twins) and write its files into ``out_dir``;
    ``on_done`` is told of each run as it ends. Returns the study's runs, not their twins."""
    planned = study_configs(study.base, study.ranges, study.samples, study.seed)
    jobs = []
    for i, (point, cfg) in enumerate(planned):
        jobs.append((i, point, cfg, False))
        if study.robustness:  # each twin beside its run: the flips are counted as the study goes
            jobs.append((i, point, perturbed(cfg), True))
    ended: list[StudyRun] = []
    with workers(workers_count, scheduler, out_dir / NATIVE_LOG) as pool:  # a scheduler out of reach: nothing written
        out_dir.mkdir(parents=True, exist_ok=True)
        with native_output_to(out_dir / NATIVE_LOG):  # compile the libraries once, before the workers start
            prepare(planned[0][1])
        futures: dict[Future[StudyRun], int] = {pool.submit(run_point, *job): k for k, job in enumerate(jobs)}
        for future in as_completed(futures):
            i, point, cfg, twin = jobs[futures[future]]
            try:
                run = future.result()
            except Exception as exc:  # noqa: BLE001 - a run that raised is a failed run of the study
                run = StudyRun(i, point, "failed", f"{type(exc).__name__}: {exc}", {}, None, config_digest(cfg), twin)
            ended.append(run)
            if on_done:
                on_done(run)
    ended.sort(key=lambda r: r.index)
    runs = [r for r in ended if not r.twin]
    write_study(study, runs, out_dir, [r for r in ended if r.twin])
    return runs


def verdicts(runs: Sequence[StudyRun]) -> list[bool | None]:
    """Each run's verdict as the service counts it (app.report.study.judged)."""
    return [r.metrics.get("docked") if judged(r.status, r.metrics or None) else None for r in runs]


def write_study(study: Study, runs: Sequence[StudyRun], out_dir: Path, twins: Sequence[StudyRun] = ()) -> None:
    """study.csv, study.json, study.md and the two figures; ``twins`` are the robustness check's
    repetitions of ``runs`` (none when it was not made)."""
    rate = success(verdicts(runs))
    flips = sensitivity(verdicts(runs), verdicts(twins)) if twins else [None] * len(runs)
    points = [r.study for r in runs if r.study is not None and judged(r.status, r.metrics or None)]
    band = envelope([t for p in points if (t := trace_of(p)) is not None])
    crossed = [(p["offset"], bool(p["docked"])) for p in points if p["offset"] is not None and p["docked"] is not None]
    radius = common_funnel_radius(p["funnel_radius"] for p in points)
    title = f"{study.base.name}: {len(runs)} runs"
    figures = []
    if band is not None:
        envelope_figure(band, f"Position error across runs ({title})", out_dir / ENVELOPE_PNG)
        figures.append(ENVELOPE_PNG)
    if crossed:
        offsets = [(offset[0], offset[1]) for offset, _ in crossed]
        crossings_figure(
            offsets, [d for _, d in crossed], radius, f"Entry-plane crossings ({title})", out_dir / CROSSINGS_PNG
        )
        figures.append(CROSSINGS_PNG)
    measures = measure_spreads(runs)
    write_table(runs, flips, [r.field for r in study.ranges], out_dir / "study.csv")
    write_json(out_dir / "study.json", study_record(study, runs, flips, rate, measures, band, radius))
    markdown = study_markdown(study, runs, flips, rate, measures, radius, figures)
    atomic_write(out_dir / "study.md", lambda tmp: tmp.write_text(markdown))


TABLE_TAIL = ("dock_reason", "reason", "sensitive", "config_digest")  # study.csv's columns after the measures


def measure_cells(status: str, metrics: dict[str, Any]) -> dict[str, str]:
    """A run's headline measures as study.csv writes them (``repr``, exact; empty where missing or
    the run did not succeed)."""
    values = measure_values(metrics, HEADLINE_METRICS) if status == "succeeded" else {}
    return {m: "" if values.get(m) is None else repr(values[m]) for m in HEADLINE_METRICS}


def write_table(runs: Sequence[StudyRun], flips: Sequence[bool | None], fields: Sequence[str], path: Path) -> None:
    """One row per run, as the service's sweep table: its values, status, the headline measures (and
    why it did not dock), whether its verdict is sensitive (1, 0; empty: no verdict or not checked)
    and its config digest."""

    def write(tmp: Path) -> None:
        with tmp.open("w", newline="") as f:
            out = csv.writer(f)
            out.writerow(["run", *fields, "status", *HEADLINE_METRICS, *TABLE_TAIL])
            for r, flip in zip(runs, flips, strict=True):
                cells = measure_cells(r.status, r.metrics)
                sensitive = "" if flip is None else str(int(flip))
                tail = [r.metrics.get("dock_reason") or "", r.reason, sensitive, r.digest]
                out.writerow([r.index, *(r.point[f] for f in fields), r.status, *cells.values(), *tail])

    atomic_write(path, write)


def measure_spreads(runs: Sequence[StudyRun]) -> dict[str, Spread]:
    """Each headline measure's count, mean, std, min and max over the succeeded runs."""
    succeeded = [measure_values(r.metrics, HEADLINE_METRICS) for r in runs if r.status == "succeeded"]
    return {m: spread_of(values[m] for values in succeeded) for m in HEADLINE_METRICS}


def study_record(
    study: Study,
    runs: Sequence[StudyRun],
    flips: Sequence[bool | None],
    rate: Success | None,
    measures: dict[str, Spread],
    band: Envelope | None,
    radius: float | None,
) -> dict[str, Any]:
    """study.json: what was asked, the success rate, how many verdicts are robust, the measures, the
    envelope and every run's point."""
    return {
        "version": code_version(),
        "scenario": study.base.name,
        "command": study.command,
        "vary": [asdict(r) for r in study.ranges],
        "samples": study.samples,
        "seed": study.seed,
        "success": None if rate is None else asdict(rate),
        "robustness": robustness_record(flips) if study.robustness else None,
        "funnel_radius": radius,
        "measures": {m: asdict(spread) for m, spread in measures.items()},
        "envelope": None if band is None else {k: getattr(band, k).tolist() for k in ("t", "p5", "p50", "p95", "runs")},
        "runs": [
            {
                "run": r.index,
                "point": r.point,
                "status": r.status,
                "reason": r.reason,
                "sensitive": flip,
                "config_digest": r.digest,
                "study": r.study,
            }
            for r, flip in zip(runs, flips, strict=True)
        ],
    }


def robustness_record(flips: Sequence[bool | None]) -> dict[str, Any]:
    """The robustness check: the perturbation, how many verdicts held of how many, which runs flipped."""
    checked = [i for i, flip in enumerate(flips) if flip is not None]
    sensitive = [i for i in checked if flips[i]]
    return {
        "perturbation_m": PERTURBATION_M,
        "verdicts": len(checked),
        "robust": len(checked) - len(sensitive),
        "sensitive": sensitive,
    }


_WHAT_FAILED = re.compile(r"^([a-z ]+?) [-+0-9.]")


def miss_reasons(runs: Sequence[StudyRun]) -> Counter[str]:
    """How often each tolerance failed over the runs that did not dock ("heading error", "lateral
    miss", ..., or that the run never reached the entry plane)."""
    counts: Counter[str] = Counter()
    for r in runs:
        for part in (r.metrics.get("dock_reason") or "").split("; "):
            if part:
                match = _WHAT_FAILED.match(part)
                counts[match[1] if match else part] += 1
    return counts


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def study_markdown(
    study: Study,
    runs: Sequence[StudyRun],
    flips: Sequence[bool | None],
    rate: Success | None,
    measures: dict[str, Spread],
    radius: float | None,
    figures: Sequence[str],
) -> str:
    """study.md: the success rate and its interval first, how many verdicts are robust, why runs
    missed, the measures, the figures, how to repeat a run."""
    base, command = study.base, study.command
    varied = ", ".join(f"`{r.field}` in [{r.low:g}, {r.high:g}]" for r in study.ranges)
    lines = [
        f"# Docking study: {base.name} ({len(runs)} runs)",
        "",
        (
            f"Monte Carlo over {varied} (uniform; an integer field over its integers), {study.samples} samples, "
            f"seed {study.seed}; controller {base.controller}, solver {base.solver.name}; code {code_version()}."
        ),
        "",
        *([MADE_BY.format(command), ""] if command else []),
    ]
    if rate is None:
        lines += ["No run has a docking verdict (the runs end on no docking line, or none ran).", ""]
    else:
        lines += [
            (
                f"**Docked: {rate.docked} of {rate.runs} runs, {_pct(rate.rate)} "
                f"(95 % Wilson score interval {_pct(rate.low)} to {_pct(rate.high)}).**"
            ),
            "",
        ]
        without = len(runs) - rate.runs
        if without:
            lines += [f"{without} runs have no verdict (they ended before measuring, or at no station).", ""]
    lines += [robustness_line(flips, verdicts(runs)) if study.robustness else ROBUSTNESS_OFF, ""]
    reasons = miss_reasons(runs)
    if reasons:
        lines += ["| why a run did not dock | runs |", "|---|---|"]
        lines += [f"| {what} | {count} |" for what, count in reasons.most_common()]
        lines += [""]
    lines += ["| measure | mean | std | min | max | runs |", "|---|---|---|---|---|---|"]
    for m, s in measures.items():
        if s.count:
            lines.append(f"| {m} | {s.mean:.4g} | {s.std:.4g} | {s.min:.4g} | {s.max:.4g} | {s.count} |")
    lines += [""]
    funnel = f"the funnel's mouth (radius {radius:g} m)" if radius is not None else "the funnel (radius varies)"
    captions = {
        ENVELOPE_PNG: "Position error over time across runs: median and p5 to p95.",
        CROSSINGS_PNG: f"Where each run crossed the station's entry plane, against {funnel}; green docked, red not.",
    }
    for name in figures:
        lines += [f"![{captions[name]}]({name})", "", captions[name], ""]
    lines += [
        (
            "`study.csv` has one row per run (its values, status, measures, whether its verdict is sensitive and "
            "its config digest); `study.json` the envelope and each run's crossing. `uuv rerun FOLDER ROW` repeats "
            "a row of the study in FOLDER and prints its verdict and measures beside these; by hand, run 0 is "
            f"`{row_command(study, runs[0].point)}`."
        ),
    ]
    return "\n".join(lines) + "\n"


ROBUSTNESS_OFF = "Robustness not checked (`--no-robustness`): no run was repeated with its start perturbed."


def robustness_line(flips: Sequence[bool | None], docked: Sequence[bool | None]) -> str:
    """study.md's count of the verdicts that held when each run was repeated with its start moved by
    :data:`PERTURBATION_M`, which runs flipped, and how many of the docked runs are among them."""
    record = robustness_record(flips)
    line = (
        f"**{record['robust']} of {record['verdicts']} verdicts robust to a {PERTURBATION} perturbation of the "
        "start** (each run repeated with `initial.perturbation` raised by as much)"
    )
    sensitive = record["sensitive"]
    if not sensitive:
        return line + "."
    among = sum(bool(docked[i]) for i in sensitive)
    return (
        line + f"; {len(sensitive)} sensitive (their verdict flips): runs {', '.join(map(str, sensitive))}; "
        f"{among} of the {sum(map(bool, docked))} docked runs are among them."
    )


def row_command(study: Study, point: Point) -> str:
    """The ``uuv run`` command that repeats the study's run at ``point``."""
    sets = [f"--set {shlex.quote(f'{field}={value!r}')}" for field, value in point.items()]
    return " ".join(["uuv run", *map(shlex.quote, study.run_args), *sets])
