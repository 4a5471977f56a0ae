"""Regenerate the committed docking studies (docs/docking-study/*/) with the commands they record:
each folder's study.md names the ``uuv study`` command that made it, which is run again. Every
study is written to a scratch folder first and the folders are replaced only once all have run, so
that each records the code version of the tree as it was (not ``.dirty`` from the studies before
it), and a study that fails leaves every folder as it was.

    .venv/bin/python -m scripts.regenerate_studies [--only case2] [--workers 2]   (from the repository root)

Prints each study's wall time and its verdicts' robustness line. On a 2-core machine about 6
minutes for the three 200-run studies with their robustness check (each run made twice): 350 s at
604cb3e, under load.
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import subprocess
import sys
import tempfile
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


def regenerate(folder: Path, out: Path, workers: int) -> float:
    """Run the study recorded in ``folder`` again, into ``out``; its wall time (s)."""
    words = shlex.split(recorded_command(folder))
    if words[:2] != ["uuv", "study"]:
        raise SystemExit(f"{folder}/study.md records {words!r}, not a uuv study command")
    start = time.perf_counter()
    command = [*uuv_command(), *words[1:], "--out", str(out), "--workers", str(workers)]
    print(shlex.join(command), file=sys.stderr, flush=True)
    done = subprocess.run(command, stdout=subprocess.DEVNULL, check=False)
    if done.returncode != 0:
        raise SystemExit(f"{folder.name}: uuv study exited with {done.returncode}; no study folder was changed")
    return time.perf_counter() - start


def replace_files(folder: Path, new: Path) -> None:
    """``folder``'s study files replaced by those in ``new`` (none left over from the old study)."""
    for name in WRITTEN:
        (folder / name).unlink(missing_ok=True)
    for path in new.iterdir():
        shutil.move(path, folder / path.name)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", action="append", default=[], metavar="NAME", help="only this study (repeatable)")
    parser.add_argument("--workers", type=int, default=2, help="parallel processes of each study")
    args = parser.parse_args()
    folders = sorted(p.parent for p in STUDIES.glob("*/study.md"))
    unknown = set(args.only) - {f.name for f in folders}
    if unknown:
        raise SystemExit(f"no study {sorted(unknown)} in {STUDIES}; there are {[f.name for f in folders]}")
    if tree_is_dirty():
        print("the tree has uncommitted changes: the studies will record a .dirty code version", file=sys.stderr)
    chosen = [f for f in folders if not args.only or f.name in args.only]
    with tempfile.TemporaryDirectory(prefix="studies-") as scratch:
        for folder in chosen:
            out = Path(scratch) / folder.name
            seconds = regenerate(folder, out, args.workers)
            headline = [line for line in (out / "study.md").read_text().splitlines() if line.startswith("**")]
            print(f"{folder.name}: {seconds:.0f} s; " + " ".join(headline), flush=True)
        for folder in chosen:
            replace_files(folder, Path(scratch) / folder.name)


def tree_is_dirty() -> bool:
    """Whether the checkout has uncommitted changes to tracked files (what app.version calls dirty)."""
    status = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=no"],
        cwd=STUDIES,
        capture_output=True,
        text=True,
        check=False,
    )
    return bool(status.stdout.strip())


if __name__ == "__main__":
    main()
