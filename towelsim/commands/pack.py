"""``towelsim pack RUN_DIR ...``: make a finished run light enough to commit.

Gzips the run's ``tries.jsonl`` and every ``experiments/KEY/result.json``, drops the
per-grasp pictures of ``gallery/`` once ``gallery.png`` is drawn from them (unless
``--keep-gallery``), and re-encodes ``gallery.png`` with a palette where that is faithful
(``towelsim.runs.runfiles``). A packed run still reports (``--report``), merges and resumes.
Refused (exit status 2) for a run in use by a running process, and for a run not finished
unless ``--unfinished``: then the log and the finished results are gzipped and the
checkpoints and pictures stay, to commit a long run's progress. ``--unpack`` makes a packed
run plain again (what a resume does by itself), for towelsim versions before packing: a run
begun under an older revision resumes only under that revision.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dirs", metavar="RUN_DIR", type=Path, nargs="+")
    parser.add_argument(
        "--keep-gallery",
        action="store_true",
        help="keep the per-grasp pictures in gallery/ (gallery.png is drawn from them)",
    )
    parser.add_argument(
        "--unpack",
        action="store_true",
        help="make packed runs plain again (the log and results un-gzipped), e.g. to resume "
        "one with the older towelsim revision it began under",
    )
    parser.add_argument(
        "--unfinished",
        action="store_true",
        help="also pack a run stopped before it finished (not one running): its log and "
        "finished results; its checkpoints and pictures stay, and a resume unpacks it",
    )


def run(args: argparse.Namespace) -> int:
    from towelsim.runs.runfiles import pack_run, unpack_run

    if args.unpack:
        for run_dir in args.run_dirs:
            print(f"{run_dir}: {len(unpack_run(run_dir))} files unpacked")
        return 0
    for run_dir in args.run_dirs:
        report = pack_run(run_dir, keep_gallery=args.keep_gallery, unfinished=args.unfinished)
        print(report.text())
    return 0
