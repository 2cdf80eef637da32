"""The committed results stay light: ``experiments/results`` holds at most 10 MB.

Counted as ``git ls-files experiments/results | xargs du -cb`` counts them: the files git
tracks there, at their size in the checkout. Outside a git checkout (an sdist) every file
under the folder counts. A finished run is made light with ``towelsim pack RUN_DIR``.
"""

from __future__ import annotations

import collections
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = "experiments/results"
#: bytes (10 MB, as ``du -b`` counts)
BUDGET = 10_000_000


def in_checkout() -> bool:
    return (ROOT / ".git").exists()


def committed_files() -> list[Path]:
    """The files under ``experiments/results`` that git tracks (every file there outside
    a checkout). A git that fails in a checkout fails the test rather than skipping it."""
    if in_checkout():
        listed = subprocess.run(
            ["git", "ls-files", "-z", "--", RESULTS],
            cwd=ROOT,
            capture_output=True,
            check=True,
        ).stdout.decode()
        return [ROOT / name for name in listed.split("\0") if name]
    return [p for p in (ROOT / RESULTS).rglob("*") if p.is_file()]


def _size(path: Path) -> int:
    return path.stat().st_size if path.is_file() else 0  # a tracked file deleted here: gone


def _largest_runs(files: list[Path], count: int = 5) -> str:
    by_run = collections.Counter()
    for path in files:
        parts = path.relative_to(ROOT / RESULTS).parts
        by_run[parts[0] if len(parts) > 1 else "."] += _size(path)
    return ", ".join(f"{name} {size / 1e6:.1f} MB" for name, size in by_run.most_common(count))


def test_committed_results_stay_within_budget():
    files = committed_files()
    if in_checkout():  # the results are committed: none found means nothing was measured
        assert files, f"git lists no files under {RESULTS}: the budget would pass unmeasured"
    total = sum(_size(p) for p in files)
    assert total <= BUDGET, (
        f"{RESULTS} holds {total / 1e6:.1f} MB, over its {BUDGET / 1e6:.0f} MB budget "
        f"(largest: {_largest_runs(files)}); pack finished runs (towelsim pack RUN_DIR) and "
        "commit summaries, tables and figures rather than every intermediate file"
    )
