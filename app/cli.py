"""The ``uuv`` command line: presets, run, compare, study, rerun, reproduce, bench (and the job service's serve)."""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import json
import os
import shlex
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from app.config.loader import ConfigError, load_config, parse_value
from app.config.presets import PRESETS


def _parse_sets(pairs: Sequence[str]) -> dict[str, Any]:
    overrides = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ConfigError([(pair, "expected KEY=VALUE, for instance pmpc.Np=20")])
        overrides[key.strip()] = parse_value(value)
    return overrides


def run_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The dotted overrides of ``--controller``, ``--solver`` and every ``--set``."""
    overrides = _parse_sets(args.set)
    if args.controller:
        overrides["controller"] = args.controller
    if args.solver:
        overrides["solver.name"] = args.solver
    return overrides


def cmd_presets(args: argparse.Namespace) -> int:
    for name, cfg in PRESETS.items():
        print(f"{name}\n  {cfg.description}\n")
    return 0


FIGURE_WORKERS = 2  # processes rendering a run's figures


def cmd_run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from app.prepare import prepare
    from app.report.files import FIGURES_DIR
    from app.report.render import FigurePool
    from app.report.writer import write_run
    from app.simulate import simulate

    cfg = load_config(args.source, run_overrides(args))
    out = Path(args.out or f"runs/{cfg.name}-{cfg.controller}")
    with contextlib.ExitStack() as stack:
        stack.enter_context(native_stdout_to_stderr())
        pool = None if args.no_figures else stack.enter_context(FigurePool(FIGURE_WORKERS))
        if pool and not args.quiet:
            print(
                f"figures: rendered in {FIGURE_WORKERS} processes beside the run (--no-figures skips them)",
                file=sys.stderr,
            )
        prepare(cfg)  # native libraries the run needs, compiled in parallel when missing
        with tqdm(
            total=cfg.steps, unit="step", desc=f"{cfg.name} {cfg.controller} ({cfg.solver.name})", disable=args.quiet
        ) as bar:

            def progress(log) -> bool:
                bar.update(log.n - bar.n)
                return True

            result = simulate(cfg, callback=progress, callback_every=25)
        shares = pool.submit(result, out / FIGURES_DIR) if pool else []
        write_run(result, out, figures=False)
        for share in shares:
            share.result()
    m = result.metrics
    summary = {
        k: m.get(k)
        for k in (
            "status",
            "settling_time_s",
            "rms_error_after_settling_m",
            "max_error_after_settling_m",
            "infeasible_events",
            "wall_time_s",
            "real_time_factor",
        )
    }
    print(json.dumps(summary, indent=2))
    print(f"results in {out}/", file=sys.stderr)
    if result.status != "succeeded":
        print(f"error: run {result.status}: {result.reason}", file=sys.stderr)
        return 1
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from app.control.registry import CONTROLLERS
    from app.workflows.compare import by_speed, run_comparison

    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    unknown = [c for c in controllers if c not in CONTROLLERS]
    if unknown or not controllers:
        raise ConfigError([("--controllers", f"unknown {unknown}; available: {sorted(CONTROLLERS)}")])
    overrides = _parse_sets(args.set)
    if args.solver:
        overrides["solver.name"] = args.solver
    cfg = load_config(args.source, overrides)
    out = Path(args.out or f"runs/compare-{cfg.name}")
    with contextlib.ExitStack() as stack:
        bars = {
            name: stack.enter_context(
                tqdm(total=cfg.steps, unit="step", desc=f"{cfg.name} {name}", position=i, disable=args.quiet)
            )
            for i, name in enumerate(by_speed(controllers))
        }

        def progress(name: str, done: int, total: int) -> None:
            bars[name].update(done - bars[name].n)

        def written(name: str) -> None:
            bars[name].set_postfix_str(f"written to {out / name}")

        report = run_comparison(cfg, controllers, out, workers=args.workers, on_done=written, on_progress=progress)
    print((out / "comparison.md").read_text())
    print(f"results in {out}/", file=sys.stderr)
    return 0 if all(row["status"] == "succeeded" for row in report["controllers"].values()) else 1


def _parse_ranges(pairs: Sequence[str]) -> list[Any]:
    """``--vary FIELD=LOW:HIGH`` as ranges (a bound may be an angle in degrees, ``-30deg``)."""
    from app.config.points import Range
    from app.config.units import angle

    ranges, errors = [], []
    for pair in pairs:
        field, sep, bounds = pair.partition("=")
        low, colon, high = bounds.partition(":")
        try:
            if not (sep and colon and field.strip()):
                raise ValueError("expected FIELD=LOW:HIGH, for instance navigation.seed=0:1000")
            ranges.append(Range(field.strip(), float(angle(low.strip())), float(angle(high.strip()))))
        except ValueError as exc:
            errors.append((f"--vary {pair}", str(exc)))
    if errors:
        raise ConfigError(errors)
    return ranges


def study_line(args: argparse.Namespace) -> str:
    """The ``uuv study`` command that asked for this study (for its study.md, which ``uuv rerun``
    reads; no folder or workers: they do not shape the runs)."""
    words = ["uuv", "study", args.source, "--samples", str(args.samples), "--seed", str(args.seed)]
    words += [w for v in args.vary for w in ("--vary", v)]
    words += run_options(args) + (["--no-robustness"] if args.no_robustness else [])
    return " ".join(map(shlex.quote, words))


def run_options(args: argparse.Namespace) -> list[str]:
    """The options that ``uuv run`` takes as they are (``--set``, ``--controller``, ``--solver``)."""
    words = [w for v in args.set for w in ("--set", v)]
    return words + [
        w for name in ("controller", "solver") if getattr(args, name) for w in (f"--{name}", getattr(args, name))
    ]


PERTURBATION = "initial.perturbation"  # a study's command records it when it is not 0 (see study_of)


def study_of(args: argparse.Namespace) -> Any:
    """The :class:`~app.workflows.study.Study` that ``uuv study``'s arguments ask for; its command
    records the start perturbation when it is not 0 (from UUV_PERTURB or a config file), so that the
    study reruns as it ran in any environment (:func:`recorded_study`)."""
    from app.workflows.study import Study

    if args.samples < 1:
        raise ConfigError([("--samples", f"must be at least 1, got {args.samples}")])
    if args.seed < 0:
        raise ConfigError([("--seed", f"must be 0 or more, got {args.seed}")])
    ranges = _parse_ranges(args.vary)
    cfg = load_config(args.source, run_overrides(args))
    if cfg.initial.perturbation and PERTURBATION not in run_overrides(args):  # UUV_PERTURB's, or the file's
        args.set = [*args.set, f"{PERTURBATION}={cfg.initial.perturbation!r}"]  # recorded in the study's command
    robustness = not args.no_robustness
    return Study(
        cfg, tuple(ranges), args.samples, args.seed, study_line(args), robustness, (args.source, *run_options(args))
    )


def cmd_study(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from app.workflows.study import StudyRun, run_study

    study = study_of(args)
    out = Path(args.out)
    verdicts: dict[tuple[int, bool], bool | None] = {}
    total = args.samples * (2 if study.robustness else 1)
    desc = f"study {study.base.name}" + (" (each run twice: robustness)" if study.robustness else "")
    with tqdm(total=total, unit="run", desc=desc, disable=args.quiet) as bar:

        def done(run: StudyRun) -> None:
            verdicts[run.index, run.twin] = run.metrics.get("docked")
            mains = [v for (_, twin), v in verdicts.items() if not twin and v is not None]
            status = f"docked {sum(mains)} of {len(mains)}"
            if study.robustness:
                pairs = [
                    (v, verdicts[i, True]) for (i, twin), v in verdicts.items() if not twin and (i, True) in verdicts
                ]
                status += f", sensitive {sum(v is not None and v != w for v, w in pairs)} of {len(pairs)}"
            bar.set_postfix_str(status)
            bar.update(1)

        run_study(study, out, args.workers, args.scheduler, on_done=done)
    print((out / "study.md").read_text())
    print(f"results in {out}/", file=sys.stderr)
    return 0


def recorded_study(folder: Path) -> Any:
    """The :class:`~app.workflows.study.Study` that the study in ``folder`` was made by (the
    ``uuv study`` command its study.md records, read as ``uuv study`` reads it)."""
    from app.workflows.rerun import recorded_command

    command = recorded_command(folder)
    words = shlex.split(command)
    if words[:2] != ["uuv", "study"]:
        raise ConfigError([(str(folder / "study.md"), f"records {command!r}, not a uuv study command")])
    recorded = build_parser().parse_args([*words[1:], "--out", str(folder)])
    if PERTURBATION not in run_overrides(recorded):  # a study records a non-zero start perturbation: it had none
        recorded.set.append(f"{PERTURBATION}=0")  # (whatever this process's UUV_PERTURB)
    return study_of(recorded)


def cmd_rerun(args: argparse.Namespace) -> int:
    from app.workflows.rerun import check_lines, rerun_row

    folder = Path(args.folder)
    study = recorded_study(folder)
    with native_stdout_to_stderr():
        check = rerun_row(study, folder, args.row, Path(args.out) if args.out else None)
    print(f"run {args.row} of the study in {folder}/ ({study.command})")
    print("\n".join(check_lines(check)))
    return 0 if check.same_config else 1


def cmd_reproduce(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from app.workflows.reproduce import EXPERIMENTS, reproduce

    overrides = _parse_sets(args.set)
    out = Path(args.out)
    with tqdm(total=len(EXPERIMENTS), unit="experiment", desc="reproducing section 4", disable=args.quiet) as bar:

        def done(name: str) -> None:
            bar.set_postfix_str(name)
            bar.update(1)

        reproduce(out, solver=args.solver, workers=args.workers, overrides=overrides, on_step=done)
    print(f"report in {out / 'report.md'} and {out / 'report.html'}", file=sys.stderr)
    return 0


@contextlib.contextmanager
def native_stdout_to_stderr() -> Iterator[None]:
    """Send what native libraries print to file descriptor 1 (qpOASES' banner) to stderr, so that
    stdout carries only our JSON (C's buffered output is flushed before stdout is given back)."""
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        ctypes.CDLL(None).fflush(None)
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def cmd_bench(args: argparse.Namespace) -> int:
    from app.report.performance import performance_page
    from app.workflows.bench import machine, run_benchmarks, workflow

    on = machine()
    with native_stdout_to_stderr():
        figures = (
            {"workflow": workflow(quick=args.quick, compare=args.compare)}
            if args.workflow
            else run_benchmarks(quick=args.quick)
        )
    print(json.dumps({"machine": on, **figures}, indent=2))
    if args.markdown:
        command = " ".join(["uuv bench", *sys.argv[2:]]) if sys.argv[1:2] == ["bench"] else "uuv bench"
        Path(args.markdown).write_text(performance_page(figures, on, command))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="uuv", description="UUV trajectory tracking and docking control (PMPC-FTTSMC)"
    )
    sub = parser.add_subparsers(dest="command", required=True)

    sub.add_parser("presets", help="list the scenario presets").set_defaults(func=cmd_presets)

    run = sub.add_parser("run", help="run one scenario and write its results")
    run.add_argument("source", help="a preset name (see `uuv presets`) or a JSON/YAML config file")
    run.add_argument("--controller", help="pmpc-fttsmc (default), mpc or mpc-smc")
    run.add_argument("--solver", help="daqp (default), qpoases, osqp or ipopt")
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config field, e.g. --set pmpc.Np=20 --set constraints.docking.roll_max=3deg",
    )
    run.add_argument("--out", help="output folder (default runs/<scenario>-<controller>)")
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures (rendered in parallel otherwise)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=cmd_run)

    compare = sub.add_parser("compare", help="run several controllers on one scenario, side by side")
    compare.add_argument("source", help="a preset name or a JSON/YAML config file")
    compare.add_argument("--controllers", default="pmpc-fttsmc,mpc-smc,mpc", help="comma-separated controller names")
    compare.add_argument(
        "--solver", help="solver for every controller's MPC (ipopt: iterations comparable with the paper)"
    )
    compare.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config field")
    compare.add_argument("--out", help="output folder (default runs/compare-<scenario>)")
    compare.add_argument("--workers", type=int, default=2, help="parallel processes")
    compare.add_argument("--quiet", action="store_true", help="no progress bar")
    compare.set_defaults(func=cmd_compare)

    study = sub.add_parser(
        "study", help="a docking study: a seeded Monte Carlo over config fields, its success rate and figures"
    )
    study.add_argument("source", help="a preset name or a JSON/YAML config file")
    study.add_argument("--samples", type=int, required=True, help="number of runs")
    study.add_argument(
        "--vary",
        action="append",
        required=True,
        metavar="FIELD=LOW:HIGH",
        help="draw FIELD uniformly from [LOW, HIGH] (an integer field from its integers; a vector entry as "
        "disturbance.phases[2]; angles may be given as -30deg); repeat for more fields",
    )
    study.add_argument("--seed", type=int, default=0, help="random seed of the points (same seed, same points)")
    study.add_argument("--workers", type=int, default=2, help="parallel processes")
    study.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask scheduler's workers instead")
    study.add_argument("--controller", help="pmpc-fttsmc (default), mpc or mpc-smc")
    study.add_argument("--solver", help="daqp (default), qpoases, osqp or ipopt")
    study.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config field")
    study.add_argument("--out", required=True, help="output folder")
    study.add_argument(
        "--no-robustness",
        action="store_true",
        help="do not repeat each run with its start moved 1e-9 m (the check that counts the verdicts that hold)",
    )
    study.add_argument("--quiet", action="store_true", help="no progress bar")
    study.set_defaults(func=cmd_study)

    rerun = sub.add_parser(
        "rerun", help="repeat a row of a study and set its verdict and measures beside the published ones"
    )
    rerun.add_argument("folder", help="the study's folder (its study.md and study.csv)")
    rerun.add_argument("row", type=int, help="the row's run number (study.csv's run column)")
    rerun.add_argument("--out", help="also write the run's files (config.json, metrics.json, ...) here")
    rerun.set_defaults(func=cmd_rerun)

    repro = sub.add_parser("reproduce", help="the paper's section 4: every experiment, report.md and report.html")
    repro.add_argument("--out", required=True, help="output folder")
    repro.add_argument("--solver", default="ipopt", help="solver for every MPC (default ipopt, as the paper)")
    repro.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override every scenario")
    repro.add_argument("--workers", type=int, default=2, help="parallel processes for the comparison")
    repro.add_argument("--quiet", action="store_true", help="no progress bar")
    repro.set_defaults(func=cmd_reproduce)

    from app.api.cli import add_serve_arguments, serve_command

    serve = sub.add_parser("serve", help="start the job service (REST API, websockets, dashboard, 3D scene)")
    add_serve_arguments(serve)
    serve.set_defaults(func=serve_command)

    bench = sub.add_parser("bench", help="print speed figures as JSON, with the machine they were measured on")
    bench.add_argument("--quick", action="store_true", help="fewer repetitions")
    bench.add_argument(
        "--workflow",
        action="store_true",
        help="only what a user waits for: the fast path, cold/warm uuv run, figures, mpc per step",
    )
    bench.add_argument("--markdown", metavar="PATH", help="also write the figures as a page (docs/performance.md)")
    bench.add_argument("--compare", action="store_true", help="with --workflow: also time uuv compare case1 and case2")
    bench.set_defaults(func=cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as exc:
        for field, message in exc.errors:
            print(f"error: {field}: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
