"""The mesh-resolution study's bookkeeping: resume keys and the summary table."""

import json

from towelsim.experiments.studies.mesh_study import done_piles, summary


def _row(spacing, seed, gn, opening=0.7):
    return {
        "spacing": spacing,
        "seed": seed,
        "try": 0,
        "gn": gn,
        "failure": "none" if gn == 1 else "slipped",
        "opening_after_close_mm": opening,
        "wall_s": 10.0,
    }


def test_done_piles_are_read_back_for_resume(tmp_path):
    path = tmp_path / "tries.jsonl"
    assert done_piles(path) == set()
    path.write_text("".join(json.dumps(_row(s, k, 0)) + "\n" for s, k in [(0.03, 0), (0.02, 1)]))
    assert done_piles(path) == {(0.03, 0), (0.02, 1)}


def test_summary_counts_gn_columns_per_spacing():
    rows = [_row(0.03, 0, 1, 3.0), _row(0.03, 1, 0), _row(0.03, 2, 4), _row(0.015, 0, 0)]
    rows[1]["failure"] = "empty_grasp"
    table = summary(rows).splitlines()
    assert table[2].startswith("| 30 mm | 3 | 1/1/1 | 1 | 33.3%")
    assert "| 1/3 |" in table[2]  # one try with more than 2 mm between the pads
    assert table[3].startswith("| 15 mm | 1 | 1/0/0 | 0 | 0.0%")


def test_under_the_pinch_model_cloth_caught_is_read_from_the_bound_towels_not_the_opening():
    rows = [_row(0.03, k, gn, opening=-0.8) for k, gn in enumerate([1, 0, 2])]
    for row, captured in zip(rows, [[3], [], [1, 2]], strict=True):
        row.update(grasp_model="pinch", captured=captured)
    rows[1]["failure"] = "empty_grasp"
    line = summary(rows).splitlines()[2]
    assert line.startswith("| 30 mm | 3 | 1/1/1 | 1 | 33.3%")
    assert "| – | 2/3 |" in line  # no contact rows for the opening; two tries caught cloth
