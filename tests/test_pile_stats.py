"""Pile statistics (``towelsim.sim.pile_stats``) and ``towelsim bench piles``."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from towelsim.sim import pile_stats


def _sheet(n=6, spacing=0.05):
    """An n x n grid sheet, consistently oriented triangles."""
    xs, ys = np.meshgrid(np.arange(n) * spacing, np.arange(n) * spacing, indexing="ij")
    v = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(n * n)])
    tri = []
    for i in range(n - 1):
        for j in range(n - 1):
            a, b, c, d = i * n + j, (i + 1) * n + j, (i + 1) * n + j + 1, i * n + j + 1
            tri += [(a, b, c), (a, c, d)]
    return v, np.array(tri)


def test_a_flat_sheet_has_no_fold_and_a_sheet_folded_over_has_one_line():
    v, tri = _sheet()
    assert len(pile_stats.bent_edges(v, tri)) == 0
    folded = v.copy()
    x0 = 0.10
    far = folded[:, 0] > x0  # folded back over the line x = x0, 5 mm above
    folded[far, 0] = 2 * x0 - folded[far, 0]
    folded[far, 2] = 0.005
    edges = pile_stats.bent_edges(folded, tri)
    assert len(edges) >= 5
    lines = pile_stats.fold_lines(edges)
    assert len(lines) == 1 and len(lines[0]) == len(edges)


def test_a_gentle_bend_is_not_a_fold():
    v, tri = _sheet()
    v[:, 2] = 0.1 * np.sin(v[:, 0] * 4)  # a long wave: a few degrees per edge
    assert len(pile_stats.bent_edges(v, tri)) == 0


def test_separate_bends_are_separate_lines_and_single_kinks_do_not_count():
    edges = np.array([[0, 1], [1, 2], [10, 11], [11, 12], [20, 21]])
    lines = pile_stats.fold_lines(edges)
    assert sorted(len(line) for line in lines) == [2, 2]


def test_points_behind_the_surface_are_not_visible():
    depth = np.full((10, 10), 0.7)

    def project(p):  # one pixel per 1 cm at the camera's x-y
        return np.column_stack([p[:, 0] * 100 + 5, p[:, 1] * 100 + 5])

    pts = np.array([[0.0, 0.0, 0.705], [0.0, 0.0, 0.8], [1.0, 0.0, 0.7]])
    np.testing.assert_array_equal(
        pile_stats.visible(pts, depth, project, 0.015), [True, False, False]
    )


@pytest.mark.parametrize("generator", ["predeform", "hang"])
def test_bench_piles_measures_one_small_pile(tmp_path, generator):
    from towelsim.experiments.bench import bench_piles

    parser = argparse.ArgumentParser()
    bench_piles.add_arguments(parser)
    args = parser.parse_args(["--out", str(tmp_path)])
    args.scenes, args.towel = "table", "square_towel"
    row = bench_piles.pile_row(
        {"generator": generator, "scene": "table", "towels": 2, "seed": 3}, args
    )
    assert 1 <= row["visible_towels"] <= 2 and 0 < row["top_towel_roi_share"] <= 1
    assert row["height_per_towel_mm"] > 0 and row["folds"] >= 0 and row["wall_s"] > 0
    summary = bench_piles.summarise([dict(row, picture=None)], [generator])
    cell = summary["generators"][generator]["table/2"]
    assert set(cell) >= {
        "visible_towels_median",
        "top_towel_roi_share_median",
        "height_per_towel_mm",
        "folds_per_frame",
        "candidates_per_frame",
        "wall_s_median",
    }
    json.dumps(summary)


def test_a_pile_that_goes_unstable_is_counted_and_the_bench_goes_on(tmp_path, monkeypatch):
    from towelsim.envs.pile_cache import PileSource
    from towelsim.experiments.bench import bench_piles

    from towelsim.errors import SimulationUnstableError

    def unstable(self, cfg):
        raise SimulationUnstableError("towel vertices escaped the scene bounds")

    monkeypatch.setattr(PileSource, "get", unstable)
    parser = argparse.ArgumentParser()
    bench_piles.add_arguments(parser)
    args = parser.parse_args(["--out", str(tmp_path)])
    pile = {"generator": "hang", "scene": "table", "towels": 2, "seed": 3}
    row = bench_piles.pile_row(pile, args)
    assert "escaped" in row["unstable"] and row["picture"] is None
    good = {**pile, "seed": 4, "visible_towels": 2, "top_towel_roi_share": 0.5}
    good.update(height_per_towel_mm=20.0, folds=3, candidates=2, wall_s=1.0)
    cell = bench_piles.summarise([row, good], ["hang"])["generators"]["hang"]["table/2"]
    assert (cell["piles"], cell["unstable"], cell["folds_per_frame"]) == (1, 1, 3.0)
    alone = bench_piles.summarise([row], ["hang"])["generators"]["hang"]["table/2"]
    assert alone == {"piles": 0, "unstable": 1}
