"""``towelsim bench planner``: per-step latency of the planners on one core.

Frames: by default a synthetic pile (:func:`towelsim.planners.synthetic.random_pile`, 0.5 x 0.4
m, seen from 0.8 m with D435 noise) at 848x480 and 640x480, with the ROI the pile's box; or
``--cloud`` files (camera frame, e.g. simulated piles saved as PLY). The process is pinned to
one core, numba to one thread and OpenMP (Open3D) to one thread. The first call of each planner
(numba's JIT compile, or loading its on-disk cache) is timed apart and excluded from the
statistics. Prints median and p95 per step, in ms, and whether the median total is within
:data:`TARGET_MS` (a verdict for this machine at this moment, never asserted).

    towelsim bench planner --repeats 50
    towelsim bench planner --resolution 1280x720
    towelsim bench planner --cloud pile_000.ply --roi -0.25 -0.2 0.5 0.25 0.2 1.0
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

#: issue 24's latency target: the median total of a frame, one frame of a 30 fps stream
TARGET_MS = 33.0
PILE_EXTENT = (0.5, 0.4)
CAMERA_HEIGHT = 0.8
RESOLUTIONS = ((848, 480), (640, 480))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cloud", type=Path, nargs="*", default=[], help="PLY/PCD files")
    parser.add_argument("--repeats", type=int, default=30, help="timed calls per frame")
    parser.add_argument(
        "--planner", nargs="*", default=["convex_wrinkle", "highest_point"], help="planners"
    )
    parser.add_argument("--normals", choices=("numba", "open3d"), default="numba")
    parser.add_argument("--roi", type=float, nargs=6, default=None, help="ROI for --cloud files")
    parser.add_argument("--seed", type=int, default=0, help="seed of the synthetic pile")
    parser.add_argument(
        "--resolution",
        nargs="+",
        default=[f"{w}x{h}" for w, h in RESOLUTIONS],
        help="frames of the synthetic pile, WxH (default: 848x480 640x480)",
    )


def pin_one_core() -> int:
    """Pin this process, numba and OpenMP to one core; returns the core."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    core = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core})
    import warnings

    import numba

    with warnings.catch_warnings():  # an older system TBB is tried, refused, and said so:
        warnings.filterwarnings("ignore", "The TBB threading layer requires")  # serial here
        numba.set_num_threads(1)
    return core


def frames(args: argparse.Namespace):
    """``(label, cloud, camera, roi)`` for each frame to time."""
    from towelsim.planners import RoiConfig, synthetic
    from towelsim.planners.base import Intrinsics
    from towelsim.planners.io import read_cloud

    if args.cloud:
        roi = (
            RoiConfig() if args.roi is None else RoiConfig(tuple(args.roi[:3]), tuple(args.roi[3:]))
        )
        for path in args.cloud:
            yield path.name, read_cloud(path), None, roi
        return
    surface = synthetic.random_pile(np.random.default_rng(args.seed), PILE_EXTENT)
    hx, hy = PILE_EXTENT[0] / 2, PILE_EXTENT[1] / 2
    roi = RoiConfig((-hx, -hy, -0.05), (hx, hy, 0.5))
    for width, height in (_resolution(text) for text in args.resolution):
        frame = synthetic.render(
            surface, CAMERA_HEIGHT, Intrinsics.d435(width, height), np.random.default_rng(1), True
        )
        yield f"pile {width}x{height}", frame.cloud, frame.camera, roi


def _resolution(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        msg = f"bench planner: --resolution takes WxH, e.g. 848x480, got {text!r}"
        raise SystemExit(msg) from None
    if width < 1 or height < 1:
        raise SystemExit(f"bench planner: --resolution must be positive, got {text!r}")
    return width, height


def time_planner(
    planner, cloud, camera, repeats: int
) -> tuple[float, dict[str, list[float]], object]:
    """First-call ms, per-step ms lists over ``repeats`` calls, and the last result."""
    t0 = time.perf_counter()
    result = planner.plan(cloud, camera)
    first = 1e3 * (time.perf_counter() - t0)
    steps: dict[str, list[float]] = {}
    for _ in range(repeats):
        result = planner.plan(cloud, camera)
        for step, ms in result.debug["timings_ms"].items():
            steps.setdefault(step, []).append(ms)
    return first, steps, result


def table(label: str, name: str, first: float, steps: dict[str, list[float]], result) -> str:
    lines = [
        f"\n{label} | {name} | {_points(result)} | first call {first:.0f} ms | {_outcome(result)}"
    ]
    lines.append(f"  {'step':<14}{'median ms':>10}{'p95 ms':>10}")
    for step, values in steps.items():
        lines.append(f"  {step:<14}{np.median(values):>10.2f}{np.percentile(values, 95):>10.2f}")
    if "total" in steps:
        total = float(np.median(steps["total"]))
        verdict = "within" if total <= TARGET_MS else "over"
        lines.append(f"  median total {total:.2f} ms: {verdict} the {TARGET_MS:.0f} ms target")
    return "\n".join(lines)


def _points(result) -> str:
    analysis = result.debug.get("analysis")
    frame = analysis.frame if analysis is not None else result.debug.get("frame")
    if frame is None:
        return "no frame"
    return f"{frame.num_valid} valid px, {frame.num_roi} in ROI, {len(frame.points)} points"


def _outcome(result) -> str:
    if result.ok:
        return f"grasp at {np.round(result.position, 3).tolist()}, w {result.w:+.2f}"
    return f"no grasp ({result.code})"


def run(args: argparse.Namespace) -> int:
    core = pin_one_core()
    from towelsim import planners

    print(f"towelsim bench planner: core {core}, repeats {args.repeats}, normals {args.normals}")
    for label, cloud, camera, roi in frames(args):
        for name in args.planner:
            overrides = {"roi": roi}
            if name.startswith("convex_wrinkle"):
                overrides["normal_backend"] = args.normals
            planner = planners.get(name, **overrides)
            first, steps, result = time_planner(planner, cloud, camera, args.repeats)
            print(table(label, name, first, steps, result), flush=True)
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run(parser.parse_args())


if __name__ == "__main__":
    raise SystemExit(main())
