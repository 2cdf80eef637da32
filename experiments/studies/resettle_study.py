"""Does re-settling with the deep towels still frozen change the pile? (issue: throughput)

From one settled pile, each try is run twice from the same state, with the same camera noise
and hence the same grasp: under the ``fast`` preset as it is (the frozen towels thaw before
the re-settle, which then runs with every towel awake) and with
``PickConfig.resettle_frozen`` (they thaw only once the pile above is at rest). Printed per
try: both GNs, both re-settle and try wall times, and how far apart the two re-settled piles
are (per-vertex distance over the towels still in the pile: median, 95th percentile, max,
and the pile heights). The chain of tries continues from the ``fast`` outcome.

    MUJOCO_GL=egl taskset -c 1 python -m towelsim.experiments.studies.resettle_study \\
        --scene basket --towel towel --towels 20 --tries 3 --pile-dir PILES \\
        --out experiments/results/physics/resettle_basket20.jsonl
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--towels", type=int, default=20)
    parser.add_argument("--tries", type=int, default=3)
    parser.add_argument("--scene", default="basket")
    parser.add_argument("--towel", default="towel")
    parser.add_argument("--planner", default="convex_wrinkle")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--pile-dir", type=Path, default=None, help="reuse/save settled piles")
    parser.add_argument("--out", type=Path, default=None, help="JSON lines, one per try")


def pile_distance(scene, state_a, state_b) -> dict:
    """Per-vertex distances between two states of ``scene`` over the towels in the pile."""
    common = sorted(set(state_a[2]) & set(state_b[2]))  # snapshot: (state, gravcomp, in_pile, ..)
    points = []
    for state in (state_a, state_b):
        scene.restore(state)
        points.append(np.concatenate([scene.vertices(i) for i in common]))
    dist = np.linalg.norm(points[0] - points[1], axis=1)
    return {
        "median_mm": round(1e3 * float(np.median(dist)), 3),
        "p95_mm": round(1e3 * float(np.percentile(dist, 95)), 3),
        "max_mm": round(1e3 * float(dist.max()), 3),
        "height_fast_mm": round(1e3 * float(points[0][:, 2].max()), 1),
        "height_frozen_mm": round(1e3 * float(points[1][:, 2].max()), 1),
    }


def run(args: argparse.Namespace) -> int:
    from towelsim.experiments.bench.bench_agreement import paired_try
    from towelsim.experiments.bench.bench_physics import pin_one_core
    from towelsim.experiments.bench.bench_pick import _pile

    from towelsim import presets

    pin_one_core()
    fast = presets.FAST
    frozen = dataclasses.replace(fast, pick=dataclasses.replace(fast.pick, resettle_frozen=True))
    scene, _, info, _ = _pile(args, args.towels, fast)
    scene.settle_info = dict(info)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
    print("try | GN fast / frozen | resettle s fast / frozen | try s fast / frozen | pile apart")
    for k in range(args.tries):
        if not scene.in_pile:
            break
        start, settle_info = scene.snapshot(), dict(scene.settle_info)
        # from the restored state both times: a pile just built has its positions one step
        # ahead of the kinematics it was rendered with, which is enough to move a grasp
        scene.restore(start)
        b = paired_try(scene, frozen, args.planner, args.seed, k)
        state_b = scene.snapshot()
        scene.restore(start)
        scene.settle_info = dict(settle_info)
        a = paired_try(scene, fast, args.planner, args.seed, k)
        state_a, info_a = scene.snapshot(), dict(scene.settle_info)
        apart = pile_distance(scene, state_a, state_b) if a.gn == b.gn else {}
        scene.restore(state_a)  # the chain continues from the fast outcome
        scene.settle_info = info_a
        row = {
            "try": k,
            "gn": [a.gn, b.gn],
            "failure": [str(a.failure), str(b.failure)],
            "resettle_s": [a.phase_wall_s.get("resettle"), b.phase_wall_s.get("resettle")],
            "try_s": [round(a.wall_s, 2), round(b.wall_s, 2)],
            "apart": apart,
        }
        print(
            f"{k} | {a.gn} / {b.gn} | {row['resettle_s'][0]} / {row['resettle_s'][1]} | "
            f"{row['try_s'][0]} / {row['try_s'][1]} | {apart}",
            flush=True,
        )
        if args.out is not None:
            with args.out.open("a") as f:
                f.write(json.dumps(row) + "\n")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run(parser.parse_args())


if __name__ == "__main__":
    raise SystemExit(main())
