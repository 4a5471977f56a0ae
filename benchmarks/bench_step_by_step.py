"""CPU time per sample of the step-by-step path, this tree against another, in one run.

Usage: ``python benchmarks/bench_step_by_step.py [--against DIR ...] [--rounds N] [--repeats N] [CASE ...]``.
``--against`` names another source tree, as often as wanted (e.g. an older commit:
``git archive 3754e95 | tar -x -C DIR``);
each round runs every case in a fresh process of each tree in turn (so load on a shared machine
falls on both alike); the figure of a case is its least CPU time of the closed loop (the build
excluded) per sample, over every round. ``--repeats`` adds runs in the same process after the
first, 0 by default: a later run is not the same run, as qpOASES (and osqp) start it from the
memory the last solve of the run before left (hot start), and it may take another course. Prints the
machine (app.workflows.bench.machine) and a table of microseconds per sample, as JSON with ``--json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parents[1]

# label -> dotted overrides of the preset (case2 but for the ipopt and mpc rows, shortened where slow)
CASES: dict[str, tuple[str, dict[str, Any]]] = {
    "pmpc-fttsmc daqp off": ("case2", {"solver.fused": "off"}),
    "pmpc-fttsmc qpoases": ("case2", {"solver.name": "qpoases", "duration": 20.0}),
    "pmpc-fttsmc osqp": ("case2", {"solver.name": "osqp", "duration": 3.0}),
    "pmpc-fttsmc ipopt": ("case2", {"solver.name": "ipopt", "duration": 5.0}),
    "mpc-smc daqp": ("case2", {"controller": "mpc-smc", "duration": 40.0}),
    "mpc-smc ipopt": ("case2", {"controller": "mpc-smc", "solver.name": "ipopt", "duration": 5.0}),
    "mpc ipopt": ("case1", {"controller": "mpc", "duration": 0.2}),
}


def worker(labels: list[str], repeats: int) -> dict[str, float]:
    """In this process (whose ``app`` is the tree under test): the least loop CPU time per sample
    (us) of each case's first run and ``repeats`` more."""
    import app.simulate as simulate_module
    from app.config.loader import load_config

    loop = simulate_module.run_closed_loop
    cpu: list[float] = []

    def timed(*args: Any, **kwargs: Any) -> Any:
        start = time.process_time()
        outcome = loop(*args, **kwargs)
        cpu.append((time.process_time() - start) / outcome.log.n)
        return outcome

    simulate_module.run_closed_loop = timed
    out = {}
    for label in labels:
        preset, overrides = CASES[label]
        for _ in range(repeats + 1):
            run = simulate_module.simulate(load_config(preset, overrides))
            if run.status != "succeeded":
                raise SystemExit(f"{label}: {run.status} {run.reason}")
        out[label] = min(cpu[-(repeats + 1) :]) * 1e6
    return out


def run_tree(tree: Path, labels: list[str], repeats: int) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    args = [sys.executable, __file__, "--worker", "--repeats", str(repeats), *labels]
    done = subprocess.run(args, env=env, cwd=tree, check=True, capture_output=True, text=True)
    return json.loads(done.stdout.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("labels", nargs="*", help=f"cases (default all): {', '.join(CASES)}")
    parser.add_argument("--against", type=Path, action="append", default=[], help="another source tree")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    labels = args.labels or list(CASES)
    if unknown := [label for label in labels if label not in CASES]:
        parser.error(f"unknown case(s) {unknown}; choose from {list(CASES)}")
    if args.worker:
        print(json.dumps(worker(labels, args.repeats)))
        return
    sys.path.insert(0, str(HERE))
    from app.workflows.bench import machine

    trees = {"this": HERE, **{str(tree): tree.resolve() for tree in args.against}}
    best: dict[str, dict[str, float]] = {name: {} for name in trees}
    about = machine()
    for _ in range(args.rounds):
        for name, tree in trees.items():
            for label, us in run_tree(tree, labels, args.repeats).items():
                best[name][label] = min(us, best[name].get(label, float("inf")))
    if args.json:
        print(json.dumps({"machine": about, "us_per_sample": best}, indent=2))
        return
    print("; ".join(f"{k}: {v}" for k, v in about.items()))
    others = [name for name in trees if name != "this"]
    print(f"{'us per sample':24}" + "".join(f"{name:>16}" for name in trees) + "".join(f"  this/{n}" for n in others))
    for label in labels:
        row = f"{label:24}" + "".join(f"{best[name][label]:16.1f}" for name in trees)
        print(row + "".join(f"  {best['this'][label] / best[n][label]:>{len(n) + 5}.3f}" for n in others))


if __name__ == "__main__":
    main()
