"""Standing folds under D435 noise: synthetic scenes with known answers, before and after.

Each scene is an analytic heightfield (:mod:`towelsim.planners.synthetic`) seen from straight
above by the D435 model, with the fold to grasp known: a grasp counts as on the crest when it
lies within 1 cm (3D) of the fold's full-height crest segment. The flat sheet's answer is a
NoGrasp. Used by ``tests/test_fold_suite.py`` and, for the before/after table, by::

    python -m towelsim.experiments.bench.fold_suite --seeds 5
    python -m towelsim.experiments.bench.fold_suite \\
        --planners convex_wrinkle_2019grid convex_wrinkle

which prints, per planner, scene, camera distance and noise, how many seeded frames put the
grasp on the crest and the median distance to it (cm).
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

#: a grasp within this distance (3D) of the fold's full-height crest is on the crest
CREST_TOLERANCE = 0.01
DISTANCES = (0.5, 0.7, 1.0)
HALF_EXTENT = 0.17


@dataclasses.dataclass(frozen=True)
class Scene:
    """A heightfield and the fold a grasp must land on (``None``: no grasp is right)."""

    name: str
    surface: object
    target: object | None


def _scenes() -> dict[str, Scene]:
    from towelsim.planners import synthetic as syn

    angle = math.radians(80)
    fold = syn.Ridge((-0.03, 0.0), angle, height=0.04, sigma=0.007, length=0.10, taper=0.03)
    mound = syn.Plateau((0.09, 0.0), size=(0.08, 0.12), height=0.055, edge=0.04)
    groove = syn.Ridge((-0.10, 0.0), angle, height=-0.006, sigma=0.008, length=0.3)
    blunt = syn.Ridge((0.07, 0.0), angle, height=0.02, sigma=0.015, length=0.12, taper=0.03)
    return {
        "fold_mound": Scene("fold_mound", syn.Sum((fold, mound, groove)), fold),
        "fold_groove": Scene("fold_groove", syn.Sum((fold, groove)), fold),
        "two_folds": Scene("two_folds", syn.Sum((fold, blunt)), fold),
        "flat": Scene("flat", syn.Plane(0.0), None),
    }


SCENES = _scenes()


def crest_distance(position: np.ndarray, ridge) -> float:
    """3D distance of ``position`` (world) to the ridge's full-height crest segment."""
    x, y, z = (float(v) for v in position)
    across = float(ridge.across_distance(x, y))
    beyond = max(abs(float(ridge.along_distance(x, y))) - ridge.length / 2, 0.0)
    return math.sqrt(across**2 + beyond**2 + (z - ridge.height) ** 2)


def render(scene: Scene, distance: float, noise: bool, seed: int, resolution=(848, 480)):
    """The scene from ``distance`` above the table at a D435 depth mode, seeded noise."""
    from towelsim.planners import synthetic
    from towelsim.planners.base import Intrinsics

    intrinsics = Intrinsics.d435(*resolution)
    if resolution == (640, 480):  # the 4:3 mode crops the imager: square pixels at fy
        fy = intrinsics.fy
        intrinsics = Intrinsics(640, 480, fy, fy, intrinsics.cx, intrinsics.cy)
    rng = np.random.default_rng(seed)
    return synthetic.render(
        scene.surface, distance, intrinsics, rng, noise, half_extent=HALF_EXTENT
    )


def outcome(planner, scene: Scene, frame) -> float:
    """Distance to the crest (m); ``inf`` for a grasp where none is right or for no grasp
    where one is; 0 for a NoGrasp on the flat sheet."""
    result = planner.plan(frame.cloud, frame.camera)
    if scene.target is None:
        return 0.0 if not result.ok else math.inf
    return crest_distance(result.position, scene.target) if result.ok else math.inf


def main(argv: list[str] | None = None) -> int:
    from towelsim import planners

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="noisy frames per case")
    parser.add_argument(
        "--planners", nargs="+", default=["convex_wrinkle_2019grid", "convex_wrinkle"]
    )
    args = parser.parse_args(argv)
    print(f"{'planner':<26}{'scene':<13}" + "".join(f"{d:>5} m clean  noisy " for d in DISTANCES))
    for name in args.planners:
        planner = planners.get(name)
        for scene in SCENES.values():
            cells = []
            for distance in DISTANCES:
                for noise in (False, True):
                    seeds = range(args.seeds) if noise else range(1)
                    gaps = [
                        outcome(planner, scene, render(scene, distance, noise, s)) for s in seeds
                    ]
                    hits = sum(g <= CREST_TOLERANCE for g in gaps)
                    cells.append(f"{hits}/{len(gaps)} {100 * np.median(gaps):4.1f}")
            print(f"{name:<26}{scene.name:<13}" + "".join(f"{c:>12}" for c in cells), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
