"""A/B latency of the convex-wrinkle planner between two source trees, alternating.

Single runs of ``towelsim bench planner`` on a shared machine move by ±20 % between minutes,
so a speed-up is measured against the old code in the same minutes: each run is a fresh
process that imports ``planners/`` from one tree (e.g. a ``git worktree`` of the old commit)
and times the synthetic pile of ``bench planner`` (40 calls after a warm-up call), and the
trees alternate::

    git worktree add /tmp/before 9271020
    python -m towelsim.experiments.bench.bench_planner_ab /tmp/before . --runs 3

Prints the median total (ms) per run, tree and resolution. Pinned to one core like the
bench; only the planner package comes from the given tree, the rest from the installed one.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

_CHILD = """
import importlib.util, os, sys
import numpy as np
root = sys.argv[1]
os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
import numba, warnings
with warnings.catch_warnings():  # an older system TBB is tried and refused with a warning
    warnings.filterwarnings("ignore", "The TBB threading layer requires")
    numba.set_num_threads(1)
import towelsim
pkg = os.path.join(root, "planners")
spec = importlib.util.spec_from_file_location(
    "towelsim.planners", os.path.join(pkg, "__init__.py"), submodule_search_locations=[pkg]
)
planners = importlib.util.module_from_spec(spec)
sys.modules["towelsim.planners"] = planners
spec.loader.exec_module(planners)
from towelsim.planners import RoiConfig, synthetic
from towelsim.planners.base import Intrinsics
surface = synthetic.random_pile(np.random.default_rng(0), (0.5, 0.4))
roi = RoiConfig((-0.25, -0.2, -0.05), (0.25, 0.2, 0.5))
for w, h in ((848, 480), (640, 480)):
    frame = synthetic.render(surface, 0.8, Intrinsics.d435(w, h), np.random.default_rng(1), True)
    planner = planners.get("convex_wrinkle", roi=roi)
    planner.plan(frame.cloud, frame.camera)
    ms = [planner.plan(frame.cloud, frame.camera).debug["timings_ms"]["total"] for _ in range(40)]
    print(f"{w}x{h} {np.median(ms):.2f}")
"""


def time_tree(root: Path) -> dict[str, float]:
    """Median total ms per resolution, planners imported from ``root``."""
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, str(root.resolve())],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return {line.split()[0]: float(line.split()[1]) for line in out.splitlines() if line}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path, help="source tree A (holds planners/)")
    parser.add_argument("after", type=Path, help="source tree B")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args(argv)
    for tree in (args.before, args.after):
        if not (tree / "planners" / "__init__.py").exists():
            parser.error(f"{tree} has no planners/ package")
    print(f"{'run':<5}{'tree':<40}{'848x480':>10}{'640x480':>10}")
    for run in range(1, args.runs + 1):
        for tree in (args.before, args.after):
            ms = time_tree(tree)
            print(
                f"{run:<5}{str(tree):<40}{ms['848x480']:>10.2f}{ms['640x480']:>10.2f}", flush=True
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
