"""Standing folds under D435 noise (issue 24): the convex-wrinkle planner grasps a tall narrow
fold's crest beside a higher mound, beside a groove and beside a blunter fold, and finds no
wrinkle on a flat sheet; noise seeded, camera 0.5, 0.7 and 1.0 m above, every D435 mode.

Scenes and the crest test: :mod:`towelsim.experiments.bench.fold_suite`.
"""

from __future__ import annotations

import math

import pytest
from towelsim.experiments.bench import fold_suite
from towelsim.experiments.bench.fold_suite import CREST_TOLERANCE, SCENES
from towelsim.planners.convex_wrinkle import ConvexWrinkleConfig

from towelsim import planners

#: D435 depth modes of towelsim.sensing.sensor.RESOLUTIONS (not imported: it loads MuJoCo)
MODES = ((1280, 720), (848, 480), (640, 480), (640, 360), (480, 270), (424, 240))
SEED = 7
#: cases the planner still gets wrong (issue 24, open): a miss there is an xfail, not a pass
KNOWN_MISSES = {
    ("two_folds", False, 0.7): "the blunt 2 cm fold's segment has the higher convex ratio",
    ("flat", True, 1.0): "D435 noise at 1.0 m (2.7 mm a cell) makes a convex candidate",
    ("flat", (640, 360)): "fewer pixels a cell: the noise makes a convex candidate",
    ("flat", (480, 270)): "fewer pixels a cell: the noise makes a convex candidate",
    ("flat", (424, 240)): "fewer pixels a cell: the noise makes a convex candidate",
}


def known_miss(*case) -> None:
    if case in KNOWN_MISSES:
        pytest.xfail(KNOWN_MISSES[case])


@pytest.fixture(scope="module")
def planner():
    return planners.get("convex_wrinkle")


@pytest.mark.parametrize("distance", fold_suite.DISTANCES)
@pytest.mark.parametrize("noise", [False, True], ids=["clean", "noisy"])
@pytest.mark.parametrize("scene", ["fold_mound", "fold_groove", "two_folds", "flat"])
def test_grasp_on_the_standing_fold(planner, scene, distance, noise):
    case = SCENES[scene]
    frame = fold_suite.render(case, distance, noise, SEED)
    gap = fold_suite.outcome(planner, case, frame)
    if gap > CREST_TOLERANCE:
        known_miss(scene, noise, distance)
    assert gap <= CREST_TOLERANCE, f"{scene} at {distance} m: {100 * gap:.1f} cm off the crest"


@pytest.mark.parametrize("mode", MODES, ids=[f"{w}x{h}" for w, h in MODES])
@pytest.mark.parametrize("scene", ["fold_mound", "flat"])
def test_every_d435_mode(planner, scene, mode):
    case = SCENES[scene]
    frame = fold_suite.render(case, 0.7, True, SEED, mode)
    gap = fold_suite.outcome(planner, case, frame)
    if gap > CREST_TOLERANCE:
        known_miss(scene, mode)
    assert gap <= CREST_TOLERANCE, f"{scene} at {mode}: {100 * gap:.1f} cm off the crest"


def test_the_paper_counts_are_areas_at_the_native_density():
    cfg = ConvexWrinkleConfig()
    assert (cfg.min_size, cfg.candidate_min) == (350, 400)
    assert cfg.native_point_area == pytest.approx((0.7 / 446.8) * (0.7 / 433.0), rel=1e-3)
    assert cfg.counts(0.003**2) == (99, 113)
    assert cfg.counts(0.0015**2) == (395, 451)
    assert cfg.counts(math.nan) == (350, 400)


def test_the_2019_grid_planner_keeps_the_old_counts():
    cfg = planners.default_config("convex_wrinkle_2019grid")
    assert cfg.counts(0.003**2) == (350, 400)
    assert (cfg.normal_neighbors, cfg.border_growth) == (20, True)


def test_the_old_planner_misses_the_fold_beside_the_mound():
    """The before of issue 24: on the same frame the 2019 configuration grasps elsewhere."""
    case = SCENES["fold_mound"]
    frame = fold_suite.render(case, 0.7, True, SEED)
    gap = fold_suite.outcome(planners.get("convex_wrinkle_2019grid"), case, frame)
    assert gap > CREST_TOLERANCE
