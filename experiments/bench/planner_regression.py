"""Is a planner speed-up exact? Save every intermediate of the planners on fixed frames, then
compare a later version against the file, array by array.

The frames are synthetic piles (:func:`towelsim.planners.synthetic.random_pile`, 0.5 x 0.4 m,
seen from 0.8 m with the D435 noise model) at 848x480 and 640x480, seeded; for each, every
registered convex-wrinkle variant and the highest-point baseline. Saved per frame and planner:
the grasp ``(x, y, z, w, width)`` and, for the convex-wrinkle planners, the kNN indices and
distances, normals, convex/concave flags, Algorithm-2 scores, FH labels and eligible points
(the per-pair arrays with each row nearest first, :func:`nearest_first`)::

    python -m towelsim.experiments.bench.planner_regression save /tmp/before.npz   # old code
    python -m towelsim.experiments.bench.planner_regression compare /tmp/before.npz  # new code

``compare`` prints the arrays that differ (with the largest difference) and exits 1 if any.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

PLANNERS = (
    "convex_wrinkle",
    "convex_wrinkle_2019grid",
    "convex_wrinkle_axis",
    "convex_wrinkle_width",
    "highest_point",
)
FIELDS = (
    "neighbors",
    "neighbor_dist2",
    "normals",
    "convex",
    "concave",
    "scores",
    "labels",
    "eligible",
)
EXTENT = (0.5, 0.4)
RESOLUTIONS = ((848, 480), (640, 480))


def intermediates(piles: int) -> dict[str, np.ndarray]:
    """Every saved array, keyed ``{pile}_{width}_{planner}_{field}``."""
    from towelsim.planners import RoiConfig, synthetic
    from towelsim.planners.base import Intrinsics

    from towelsim import planners

    roi = RoiConfig((-EXTENT[0] / 2, -EXTENT[1] / 2, -0.05), (EXTENT[0] / 2, EXTENT[1] / 2, 0.5))
    arrays: dict[str, np.ndarray] = {}
    for pile in range(piles):
        surface = synthetic.random_pile(np.random.default_rng(pile), EXTENT)
        for width, height in RESOLUTIONS:
            noise = np.random.default_rng(1000 + pile)
            frame = synthetic.render(surface, 0.8, Intrinsics.d435(width, height), noise, True)
            for name in PLANNERS:
                result = planners.get(name, roi=roi).plan(frame.cloud, frame.camera)
                key = f"{pile}_{width}_{name}"
                grasp = [*result.position, result.w, result.width] if result.ok else [np.nan]
                arrays[f"{key}_grasp"] = np.asarray(grasp, dtype=float)
                analysis = result.debug.get("analysis")
                if analysis is not None:
                    fields = {field: np.asarray(getattr(analysis, field)) for field in FIELDS}
                    for field, array in nearest_first(fields).items():
                        arrays[f"{key}_{field}"] = array
    return arrays


def nearest_first(fields: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The per-pair arrays with every row nearest first (ties: the smaller index): the
    planner's kNN rows are sets in groups (:func:`towelsim.planners.neighbors.knn_index`),
    whose order inside a group is the search's, not a result."""
    order = np.lexsort((fields["neighbors"], fields["neighbor_dist2"]), axis=1)
    pairs = ("neighbors", "neighbor_dist2", "convex", "concave")
    return {k: np.take_along_axis(v, order, axis=1) if k in pairs else v for k, v in fields.items()}


def differences(saved: dict[str, np.ndarray], now: dict[str, np.ndarray]) -> list[str]:
    """One line per array that is missing, reshaped or not bit-identical."""
    lines = []
    for key in sorted(set(saved) | set(now)):
        if key not in saved or key not in now:
            lines.append(f"{key}: only in {'the file' if key in saved else 'this run'}")
            continue
        a, b = saved[key], now[key]
        if a.shape != b.shape:
            lines.append(f"{key}: shape {a.shape} vs {b.shape}")
        elif not np.array_equal(a, b, equal_nan=True):
            with np.errstate(invalid="ignore"):  # inf - inf where both pad
                gap = np.nanmax(np.abs(a.astype(float) - b.astype(float)))
            lines.append(f"{key}: {np.count_nonzero(a != b)} values differ, max {gap:.3g}")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=("save", "compare"))
    parser.add_argument("path", type=Path)
    parser.add_argument("--piles", type=int, default=8, help="synthetic piles (2 frames each)")
    args = parser.parse_args(argv)
    now = intermediates(args.piles)
    if args.mode == "save":
        np.savez_compressed(args.path, **now)
        print(f"saved {len(now)} arrays to {args.path}")
        return 0
    with np.load(args.path) as data:
        saved = {key: data[key] for key in data.files}
    lines = differences(saved, now)
    print("\n".join(lines) if lines else f"{len(now)} arrays, all bit-identical")
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main())
