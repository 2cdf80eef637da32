"""The concave/convex criterion (§2.1) and the edge weights of Eqs. (1)-(2) (§2.2)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from towelsim.planners import convex_wrinkle, convexity, synthetic
from towelsim.planners.timing import StepTimer

BETA = math.radians(15.0)


def tilted(angle_deg: float) -> np.ndarray:
    """A unit normal in the x-z plane, tilted from +z (up, toward the camera) toward +x."""
    a = math.radians(angle_deg)
    return np.array([math.sin(a), 0.0, math.cos(a)])


# p_i left of p_j (x = -1 mm vs +1 mm); outward normals splaying apart is a ridge.
LEFT, RIGHT = np.array([-0.001, 0.0, 0.0]), np.array([0.001, 0.0, 0.0])


@pytest.mark.parametrize(
    "n_left, n_right, expected",
    [
        (-20, 20, "convex"),  # ridge: normals splay apart
        (20, -20, "concave"),  # valley: normals converge
        (0, 0, "flat"),
        (-5, 5, "flat"),  # convex but beta = 10 deg < 15 deg: not distinct
        (5, -5, "flat"),
        (10, 30, "convex"),  # both descend to the right, the right one more: curving down
    ],
)
def test_criterion_on_known_pairs(n_left, n_right, expected):
    convex, concave, beta = convexity.connection(LEFT, RIGHT, tilted(n_left), tilted(n_right), BETA)
    got = "convex" if convex else "concave" if concave else "flat"
    assert got == expected
    assert beta == pytest.approx(math.radians(abs(n_left - n_right)), abs=1e-9)
    # symmetric in (i, j)
    assert convexity.connection(RIGHT, LEFT, tilted(n_right), tilted(n_left), BETA)[:2] == (
        convex,
        concave,
    )


def test_equation_2_makes_convex_edges_lowest():
    ridge = convexity.edge_weight(LEFT, RIGHT, tilted(-30), tilted(30), BETA, equation=2)
    valley = convexity.edge_weight(LEFT, RIGHT, tilted(30), tilted(-30), BETA, equation=2)
    flat = convexity.edge_weight(LEFT, RIGHT, tilted(0), tilted(0), BETA, equation=2)
    assert ridge == pytest.approx(-math.cos(math.radians(60)))
    assert valley == pytest.approx(math.cos(math.radians(60)))
    assert flat == pytest.approx(1.0)
    assert ridge < 0 < valley < flat


def test_equation_1_makes_concave_edges_lowest():
    ridge = convexity.edge_weight(LEFT, RIGHT, tilted(-30), tilted(30), BETA, equation=1)
    valley = convexity.edge_weight(LEFT, RIGHT, tilted(30), tilted(-30), BETA, equation=1)
    assert valley < 0 < ridge


@pytest.mark.parametrize("beta_thresh", [BETA, math.radians(60), math.radians(120)])
def test_kernel_matches_literal_criterion(beta_thresh):
    rng = np.random.default_rng(7)
    m, k = 300, 8
    points = rng.normal(size=(m, 3)) * 0.01
    normals = rng.normal(size=(m, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    neighbors = (np.arange(m)[:, None] + rng.integers(1, m, size=(m, k))) % m  # never itself
    convex, concave, scores = convexity.neighborhood_convexity(
        points, normals, neighbors, beta_thresh, k
    )
    expected_scores = np.zeros(m)
    for p in range(m):
        for t in range(k):
            q = neighbors[p, t]
            c, v, beta = convexity.connection(
                points[p], points[q], normals[p], normals[q], beta_thresh
            )
            if abs(beta - beta_thresh) < 1e-9:
                continue  # on the threshold itself rounding may differ
            assert (convex[p, t], concave[p, t]) == (c, v)
            if c:
                expected_scores[p] += math.acos(np.clip(normals[p] @ normals[q], -1, 1)) / k
    assert np.allclose(scores, expected_scores)


def analysis_of(surface, equation: int, rng=None, noise=False):
    frame = synthetic.render(surface, 0.7, rng=rng, noise=noise, half_extent=0.12)
    cfg = convex_wrinkle.ConvexWrinkleConfig(equation=equation)
    return convex_wrinkle.analyze(frame.cloud, frame.camera, cfg, StepTimer())


def band_is_a_segment(analysis, surface) -> bool:
    """The Gaussian fold is convex (a valley: concave) exactly on ``|s| < sigma``. True when one
    segment holds 90 % of the core ``|s| < sigma/2`` and lies within ``|s| < 1.2 sigma``."""
    x, y = analysis.frame.points[:, 0], analysis.frame.points[:, 1]
    s = np.abs(surface.across_distance(x, y)) / surface.sigma
    core_labels = analysis.labels[s < 0.5]
    label = np.bincount(core_labels).argmax()
    segment = analysis.labels == label
    holds_core = (core_labels == label).mean() >= 0.9
    return bool(holds_core and (s[segment] < 1.2).mean() >= 0.95)


@pytest.mark.parametrize("noise", [False, True])
def test_equation_2_segments_a_ridge_and_equation_1_a_valley(noise):
    ridge = synthetic.Ridge((0.0, 0.0), 0.3, height=0.02, length=1.0)
    valley = synthetic.Ridge((0.0, 0.0), 0.3, height=-0.02, length=1.0)
    for surface, equation in [(ridge, 2), (valley, 1)]:
        a = analysis_of(surface, equation, np.random.default_rng(3), noise)
        assert band_is_a_segment(a, surface), (equation, surface.height)


def test_equation_2_candidate_is_the_convex_band_not_the_valley():
    ridge = synthetic.Ridge((0.04, 0.0), 1.2, height=0.02, length=1.0)
    valley = synthetic.Ridge((-0.04, 0.0), 1.2, height=-0.02, length=1.0)
    a = analysis_of(synthetic.Sum((ridge, valley)), 2)
    candidate = convex_wrinkle.candidate_wrinkle(a, 400)
    x, y = a.frame.points[:, 0], a.frame.points[:, 1]
    members = a.labels == candidate.label
    on_ridge = np.abs(ridge.across_distance(x[members], y[members])) < 1.2 * ridge.sigma
    in_valley = np.abs(valley.across_distance(x[members], y[members])) < valley.sigma
    assert on_ridge.mean() > 0.95 and not in_valley.any()


@pytest.mark.parametrize("size", [(40, 30), (300, 240)])  # narrow and wide (> 65,536) graphs
def test_the_pair_pass_equals_the_three_separate_kernels(size):
    from towelsim.planners import neighbors, normals

    rng = np.random.default_rng(size[0])
    xy = np.stack(np.meshgrid(np.arange(size[0]), np.arange(size[1])), axis=-1).reshape(-1, 2)
    xy = xy * 0.003 + rng.normal(0, 3e-4, xy.shape)
    keep = rng.random(len(xy)) > 0.05  # holes: border points and short neighbour lists
    z = 0.01 * np.sin(xy[keep, 0] / 0.01) + rng.normal(0, 5e-4, keep.sum())
    points = np.column_stack([xy[keep], z])
    nbr = neighbors.knn_index(points, 20, 0.003, 0.006)
    nrm = normals.estimate_normals(points, nbr, 20, np.array([0.0, 0.0, 1.0]))
    beta = np.radians(15.0)
    for equation in (1, 2):
        fused = convexity.pair_pass(points, nrm, nbr, beta, 20, 20, equation, 0.35)
        convex, concave, scores = convexity.neighborhood_convexity(points, nrm, nbr, beta, 20)
        ends, packed = convexity.graph_packed(points, nbr, nrm, convex, concave, 20, equation)
        border = convexity.border_points(points, nbr, 20, 0.35)
        expected = (convex, concave, scores, ends, packed)
        for a, b in zip(fused[:3] + fused[4:], expected, strict=True):
            assert np.array_equal(a, b)
        assert np.array_equal(convexity.grow_border(fused[3], nbr, 20), border)
    assert (len(ends) == 0) == (size[0] < 100)  # the wide form only for the large cloud
