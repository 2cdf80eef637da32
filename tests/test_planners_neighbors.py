"""The exact kNN and the highest-point bound, against slow obvious implementations."""

from __future__ import annotations

import numpy as np
import pytest
from towelsim.planners import (
    CameraPose,
    highest_point,
    neighbors,
    preprocess,
    segmentation,
    synthetic,
)


def brute_knn(points, k, max_radius):
    """Every pair's squared distance; nearest first, ties by the smaller index."""
    d2 = ((points[:, None] - points[None]) ** 2).sum(axis=2)
    np.fill_diagonal(d2, np.inf)
    index = np.full((len(points), k), -1)
    dist2 = np.full((len(points), k), np.inf)
    for p in range(len(points)):
        order = [
            q for q in np.lexsort((np.arange(len(points)), d2[p])) if d2[p, q] <= max_radius**2
        ]
        index[p, : len(order[:k])] = order[:k]
        dist2[p, : len(order[:k])] = d2[p, order[:k]]
    return index, dist2


@pytest.mark.parametrize("snap", [False, True], ids=["continuous", "ties"])
def test_knn_matches_brute_force(snap):
    rng = np.random.default_rng(7)
    for _ in range(40):
        points = rng.uniform(0, 0.05, (int(rng.integers(1, 300)), 3))
        if snap:  # a lattice: many exactly equal distances
            points = np.round(points, 3)
        k = int(rng.integers(1, 30))
        cell = float(rng.choice([0.001, 0.003, 0.01]))
        radius = float(rng.choice([0.004, 0.02, 0.1]))
        index, dist2 = neighbors.knn(points, k, cell, radius)
        ref_index, ref_dist2 = brute_knn(points, k, radius)
        assert np.array_equal(index, ref_index)
        assert np.array_equal(dist2, ref_dist2)
        # the planner's path: indices alone, distances recomputed to the bit
        assert np.array_equal(neighbors.knn_index(points, k, cell, radius), index)
        assert np.array_equal(neighbors.pair_dist2(points, index), dist2)


def pile_frame(noise=True):
    surface = synthetic.random_pile(np.random.default_rng(3), (0.16, 0.12))
    frame = synthetic.render(
        surface, 0.7, rng=np.random.default_rng(0), noise=noise, half_extent=0.08
    )
    roi = preprocess.RoiConfig((-0.08, -0.06, -0.05), (0.08, 0.06, 0.5))
    return preprocess.preprocess(frame.cloud, frame.camera, roi, preprocess.PreprocessConfig())


def test_knn_on_a_column_grid_matches_brute_force_and_knn_of():
    points = pile_frame().points[:1500]  # a band of rows: an outline where the window fails
    index, dist2 = neighbors.knn(points, 20, 0.003, 0.02)
    ref_index, ref_dist2 = brute_knn(points, 20, 0.02)
    assert np.array_equal(index, ref_index) and np.array_equal(dist2, ref_dist2)
    queries = np.array([0, 7, 700, 1499])
    some_index, some_dist2 = neighbors.knn_of(points, queries, 20, 0.003, 0.02)
    assert np.array_equal(some_index, index[queries])
    assert np.array_equal(some_dist2, dist2[queries])


@pytest.mark.parametrize("noise", [False, True], ids=["clean", "noisy"])
def test_highest_smoothed_is_the_argmax_of_every_mean(noise):
    frame = pile_frame(noise)
    cfg = highest_point.HighestPointConfig()
    heights = highest_point.smoothed_heights(frame, cfg)
    point, height = highest_point.highest_smoothed(frame, cfg)
    assert point == int(np.argmax(heights)) and height == heights[point]


def test_highest_smoothed_on_a_flat_table_takes_the_first_of_equal_means():
    cloud = synthetic.render(synthetic.Plane(0.0), 0.7, half_extent=0.05).cloud
    frame = preprocess.preprocess(
        cloud, CameraPose.looking_down(0.7), preprocess.RoiConfig(), preprocess.PreprocessConfig()
    )
    cfg = highest_point.HighestPointConfig()
    heights = highest_point.smoothed_heights(frame, cfg)
    assert highest_point.highest_smoothed(frame, cfg)[0] == int(np.argmax(heights))


def test_packed_fh_gives_the_labels_of_the_argsort_fh():
    rng = np.random.default_rng(11)
    for _ in range(50):
        n = int(rng.integers(1, 200))
        edges = rng.integers(0, n, size=(int(rng.integers(0, 6 * n)), 2))
        weights = np.round(rng.uniform(-1, 1, len(edges)), 2).astype(np.float32)  # ties
        weights[rng.random(len(weights)) < 0.05] = -0.0
        k, min_size = float(rng.choice([0.5, 3.0])), int(rng.choice([0, 5]))
        order = np.argsort(weights, kind="stable")
        slow = segmentation._segment(n, edges, weights, order, k, min_size)
        fast = segmentation.segment_trusted(n, edges, weights, k, min_size)
        assert np.array_equal(fast, slow)


def test_narrow_and_wide_packed_forms_give_the_same_labels():
    rng = np.random.default_rng(12)
    for _ in range(30):
        n = int(rng.integers(1, 300))
        edges = rng.integers(0, n, size=(int(rng.integers(0, 6 * n)), 2))
        weights = np.round(rng.uniform(-1, 1, len(edges)), 2).astype(np.float32)
        ends = edges[:, 0] | (edges[:, 1] << 32)
        wide = segmentation.segment_packed(n, ends, segmentation.packed_keys(weights), 3.0, 4)
        narrow = segmentation.segment_packed(
            n, segmentation.NO_ENDS, segmentation.narrow_keys(weights, edges), 3.0, 4
        )
        assert np.array_equal(wide, narrow)


def test_graphs_beyond_the_narrow_form_take_the_wide_one():
    rng = np.random.default_rng(13)
    n = segmentation.NARROW_NODES + 5000
    edges = rng.integers(0, n, size=(3 * n, 2))
    edges[:100] = [n - 1, n - 2]  # nodes that do not fit in 16 bits, with tied weights
    weights = np.round(rng.uniform(-1, 1, len(edges)), 2).astype(np.float32)
    order = np.argsort(weights, kind="stable")
    slow = segmentation._segment(n, edges, weights, order, 3.0, 10)
    assert np.array_equal(segmentation.segment_trusted(n, edges, weights, 3.0, 10), slow)


def test_graph_edges_are_the_undirected_knn_pairs_weighted_by_eq2():
    from towelsim.planners import convexity, normals

    rng = np.random.default_rng(14)
    xy = np.stack(np.meshgrid(np.arange(20), np.arange(15)), axis=-1).reshape(-1, 2) * 0.003
    ridge = 0.01 * np.exp(-(((xy[:, 0] - 0.03) / 0.008) ** 2))
    points = np.column_stack([xy, ridge + rng.normal(0, 3e-4, len(xy))])
    nbr = neighbors.knn_index(points, 8, 0.003, 0.02)
    nrm = normals.estimate_normals(points, nbr, 8, np.array([0.03, 0.02, 1.0]))
    convex, concave, _ = convexity.neighborhood_convexity(points, nrm, nbr, np.radians(15), 8)
    edges, weights = convexity.graph_edges(points, nbr, nrm, convex, concave, 8)
    pairs = {tuple(sorted(e)) for e in edges.tolist()}
    listed = {tuple(sorted((p, int(q)))) for p in range(len(points)) for q in nbr[p] if q >= 0}
    assert len(pairs) == len(edges) and pairs == listed
    sign = {
        (p, int(q)): -1.0 if convex[p, t] else 1.0
        for p in range(len(points))
        for t, q in enumerate(nbr[p])
    }
    for (a, b), w in zip(edges.tolist(), weights, strict=True):
        dot = float(nrm[a] @ nrm[b])
        assert w == np.float32(sign[(a, b)] * dot)


def test_smallest_eigenvector_matches_lapack():
    """Newton's smallest root (and the closed form where it gives up: near-double roots)
    against numpy's eigh, on covariances from planar to isotropic."""
    from towelsim.planners.normals import smallest_eigenvector

    rng = np.random.default_rng(5)
    for _ in range(3000):
        rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        values = np.sort(rng.uniform(0, 1, 3) ** rng.uniform(0.5, 8)) * 10.0 ** rng.uniform(-9, 0)
        a = rotation @ np.diag(values) @ rotation.T
        ours = np.array(smallest_eigenvector(a[0, 0], a[0, 1], a[0, 2], a[1, 1], a[1, 2], a[2, 2]))
        assert abs(np.linalg.norm(ours) - 1.0) < 1e-12
        if values[1] - values[0] > 1e-3 * values[2]:  # the eigenvector is well defined
            assert abs(ours @ np.linalg.eigh(a)[1][:, 0]) > np.cos(1e-6)


def multi_point_cloud(rng, cell):
    """A column grid of ``cell`` with holes, and layers: some cells hold two or three points."""
    xy = np.stack(np.meshgrid(np.arange(40), np.arange(30)), axis=-1).reshape(-1, 2)
    xy = (xy + rng.uniform(0, 1, xy.shape)) * cell
    z = 0.01 * np.sin(xy[:, 0] / 0.02) + rng.normal(0, 5e-4, len(xy))
    keep = rng.random(len(xy)) > 0.05
    layers = rng.random(len(xy)) < 0.1
    points = np.column_stack([xy, z])[keep]
    second = np.column_stack([xy[layers], z[layers] + 0.012])
    third = np.column_stack([xy[layers][:20], z[layers][:20] - 0.015])
    return np.concatenate([points, second, third])


@pytest.mark.parametrize("k", [20, 31])
def test_window_search_equals_the_ring_search(k):
    """The planner's window search against the plain ring search (brute-force checked above),
    row for row: on a pile frame and on clouds whose cells hold more than one point."""
    rng = np.random.default_rng(21)
    clouds = [pile_frame().points] + [multi_point_cloud(rng, 0.003) for _ in range(3)]
    for points in clouds:
        index, dist2 = neighbors.knn(points, k, 0.003, 0.02)
        ring_index, ring_dist2 = neighbors.knn_of(points, np.arange(len(points)), k, 0.003, 0.02)
        assert np.array_equal(index, ring_index) and np.array_equal(dist2, ring_dist2)
        assert np.array_equal(neighbors.knn_index(points, k, 0.003, 0.02), index)


def assert_grouped(grouped, index, ranks):
    """``grouped`` holds, for each rank r, the r nearest of ``index`` (sorted rows) as a set
    in its first r columns, with the r-th (or the last found) in column r - 1."""
    found = (index >= 0).sum(axis=1)
    assert np.array_equal(grouped >= 0, index >= 0)
    for r in ranks:
        head, ref = np.sort(grouped[:, :r], axis=1), np.sort(index[:, :r], axis=1)
        assert np.array_equal(head, ref), r
        last = np.minimum(found, r) - 1
        rows = np.flatnonzero(last >= 0)
        assert np.array_equal(grouped[rows, last[rows]], index[rows, last[rows]]), r


@pytest.mark.parametrize("snap", [False, True], ids=["continuous", "ties"])
def test_grouped_rows_hold_the_exact_nearest_sets(snap):
    rng = np.random.default_rng(8)
    for _ in range(40):
        points = rng.uniform(0, 0.05, (int(rng.integers(1, 300)), 3))
        if snap:
            points = np.round(points, 3)
        k = int(rng.integers(1, 32))
        groups = sorted({int(g) for g in rng.integers(1, k + 1, size=2)})
        cell = float(rng.choice([0.001, 0.003, 0.01]))
        radius = float(rng.choice([0.004, 0.02, 0.1]))
        index = neighbors.knn(points, k, cell, radius)[0]
        grouped = neighbors.knn_index(points, k, cell, radius, groups=groups)
        assert_grouped(grouped, index, [*groups, k])


def test_grouped_search_on_a_pile_and_on_multi_point_cells():
    """The planner's groups (20 and 31 of 31) on the frame and on stacked layers, where the
    window fails and the fallback merges a ring; the frame's own grid origin changes only
    the order inside a group, and puts the points in cell order (the search's direct path)."""
    rng = np.random.default_rng(22)
    frame = pile_frame()
    clouds = [(frame.points, frame.grid_origin)]
    clouds += [(multi_point_cloud(rng, 0.003), None) for _ in range(2)]
    for points, origin in clouds:
        index = neighbors.knn(points, 31, 0.003, 0.02)[0]
        for at in (None, origin):
            grouped = neighbors.knn_index(points, 31, 0.003, 0.02, groups=(20,), origin=at)
            assert_grouped(grouped, index, [20, 31])
        if origin is not None:
            members = neighbors._grid(points, 0.003, origin)[1]
            assert neighbors._in_cell_order(members)
            sorted_rows = neighbors.knn_index(points, 31, 0.003, 0.02, origin=origin)
            assert np.array_equal(sorted_rows, index)


def test_bad_groups_and_origins_are_refused():
    points = pile_frame().points[:200]
    with pytest.raises(ValueError, match="groups"):
        neighbors.knn_index(points, 20, 0.003, 0.02, groups=(0,))
    with pytest.raises(ValueError, match="groups"):
        neighbors.knn_index(points, 20, 0.003, 0.02, groups=(21,))
    with pytest.raises(ValueError, match="origin"):
        neighbors.knn_index(points, 20, 0.003, 0.02, origin=points[:, :2].max(axis=0))
