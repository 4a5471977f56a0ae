"""Regenerate the committed docking studies (docs/docking-study/*/) with the commands they record:
each folder's study.md names the ``uuv study`` command that made it, which is run again into the
same folder (its previous files removed first, so that nothing stale stays).

    .venv/bin/python -m scripts.regenerate_studies [--only case2] [--workers 2]   (from the repository root)

Prints each study's wall time and its verdicts' robustness line. On a 2-core machine about 20
minutes for the three 200-run studies with their robustness check (each run made twice).
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
import time
from pathlib import Path

from app.command import uuv_command
from app.workflows.rerun import recorded_command

STUDIES = Path(__file__).resolve().parent.parent / "docs" / "docking-study"
WRITTEN = (
    "study.md",
    "study.csv",
    "study.json",
    "envelope.png",
    "crossings.png",
    "native.log",
)  # what uuv study writes


def regenerate(folder: Path, workers: int) -> float:
    """Run the study recorded in ``folder`` again into it; its wall time (s)."""
    words = shlex.split(recorded_command(folder))
    if words[:2] != ["uuv", "study"]:
        raise SystemExit(f"{folder}/study.md records {words!r}, not a uuv study command")
    for name in WRITTEN:
        (folder / name).unlink(missing_ok=True)
    start = time.perf_counter()
    command = [*uuv_command(), *words[1:], "--out", str(folder), "--workers", str(workers)]
    print(shlex.join(command), file=sys.stderr, flush=True)
    done = subprocess.run(command, stdout=subprocess.DEVNULL, check=False)
    if done.returncode != 0:
        raise SystemExit(f"{folder.name}: uuv study exited with {done.returncode}")
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", action="append", default=[], metavar="NAME", help="only this study (repeatable)")
    parser.add_argument("--workers", type=int, default=2, help="parallel processes of each study")
    args = parser.parse_args()
    folders = sorted(p.parent for p in STUDIES.glob("*/study.md"))
    unknown = set(args.only) - {f.name for f in folders}
    if unknown:
        raise SystemExit(f"no study {sorted(unknown)} in {STUDIES}; there are {[f.name for f in folders]}")
    for folder in folders:
        if args.only and folder.name not in args.only:
            continue
        seconds = regenerate(folder, args.workers)
        lines = (folder / "study.md").read_text().splitlines()
        headline = [line for line in lines if line.startswith("**")]
        print(f"{folder.name}: {seconds:.0f} s; " + " ".join(headline), flush=True)


if __name__ == "__main__":
    main()
