"""The k sweep of the paper's Figure 6: segments of one cloud for k = 0.5, 0.9, 0.99, 1, 3, 1000.

    python -m towelsim.experiments.studies.k_sweep CLOUD.ply --out DIR     # a cloud, camera frame
    python -m towelsim.experiments.studies.k_sweep --synthetic 0 --out DIR  # a synthetic pile

Steps 1-2 and the edge weights are computed once; FH runs once per k. Convex wrinkles
(``N_convex / N_total >= 0.5`` and at least ``min_size`` points) get a colour each, the rest is
grey. Writes ``DIR/k_sweep.png`` and prints a table of segment counts per k.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

K_VALUES = (0.5, 0.9, 0.99, 1.0, 3.0, 1000.0)


def load(args: argparse.Namespace):
    """``(cloud, camera, roi)`` from the file or the synthetic pile."""
    from towelsim.planners import RoiConfig, synthetic
    from towelsim.planners.io import read_cloud

    if args.cloud is not None:
        return read_cloud(args.cloud), None, RoiConfig()
    surface = synthetic.random_pile(np.random.default_rng(args.synthetic))
    frame = synthetic.render(surface, 0.8, rng=np.random.default_rng(1), noise=True)
    return frame.cloud, frame.camera, RoiConfig((-0.25, -0.2, -0.05), (0.25, 0.2, 0.5))


def sweep(cloud, camera, roi, k_values=K_VALUES):
    """``[(k, analysis, sizes, ratios)]``, one per k."""
    from towelsim.planners import convex_wrinkle as cw
    from towelsim.planners.timing import StepTimer

    base = cw.ConvexWrinkleConfig(roi=roi)
    analysis = cw.analyze(np.asarray(cloud), camera, base, StepTimer())
    if isinstance(analysis, str):
        raise SystemExit(f"k_sweep: no points to segment ({analysis})")
    results = []
    for k in k_values:
        cfg = dataclasses.replace(base, k=k)
        labels = cw.segment(
            analysis.frame.points,
            analysis.neighbors,
            analysis.normals,
            analysis.convex,
            analysis.concave,
            cfg,
            analysis.frame.point_area,
        )
        run = dataclasses.replace(analysis, labels=labels)
        sizes = np.bincount(labels)
        ratios = np.bincount(labels, weights=run.convex_point, minlength=len(sizes)) / sizes
        results.append((k, run, sizes, ratios))
    return results


def figure(results, path: Path, min_size: int = 350) -> Path:
    from towelsim.planners import viz

    plt, fig, _ = viz._figure()
    plt.close(fig)
    fig, axes = plt.subplots(2, 3, figsize=(13.5, 8))
    for ax, (k, run, sizes, ratios), letter in zip(axes.ravel(), results, "abcdef", strict=False):
        n_wrinkles = int(((ratios >= viz.CONVEX_RATIO) & (sizes >= min_size)).sum())
        title = f"({letter}) k = {k:g}: {len(sizes)} segments, {n_wrinkles} convex"
        viz.plot_segments(ax, run, ratios, sizes, min_size, title)
    return viz._save(plt, fig, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cloud", type=Path, nargs="?", default=None, help="PLY/PCD, camera frame")
    parser.add_argument("--synthetic", type=int, default=0, help="seed of the synthetic pile")
    parser.add_argument("--out", type=Path, default=Path("k_sweep_out"))
    args = parser.parse_args(argv)
    cloud, camera, roi = load(args)
    results = sweep(cloud, camera, roi)
    for k, _, sizes, ratios in results:
        print(f"k = {k:>7g}: {len(sizes):5d} segments, {int((ratios >= 0.5).sum()):4d} convex")
    print(f"wrote {figure(results, args.out / 'k_sweep.png')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
