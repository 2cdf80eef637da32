"""The exactness check used for planner speed-ups reports every kind of difference."""

import numpy as np
from towelsim.experiments.bench.planner_regression import differences, nearest_first


def test_identical_arrays_give_no_lines():
    saved = {"a": np.arange(3.0), "b": np.array([np.nan])}
    assert differences(saved, {k: v.copy() for k, v in saved.items()}) == []


def test_value_shape_and_missing_arrays_are_reported():
    saved = {"a": np.arange(3.0), "b": np.zeros(2), "c": np.ones(1)}
    now = {"a": np.array([0.0, 1.0, 2.5]), "b": np.zeros(3), "d": np.ones(1)}
    lines = differences(saved, now)
    assert lines == [
        "a: 1 values differ, max 0.5",
        "b: shape (2,) vs (3,)",
        "c: only in the file",
        "d: only in this run",
    ]


def test_rows_in_another_order_inside_a_group_compare_equal():
    rng = np.random.default_rng(0)
    d2 = np.sort(rng.random((50, 6)), axis=1)
    d2[:, -1] = np.inf  # padding
    index = rng.integers(0, 50, (50, 6))
    index[:, -1] = -1
    flags = rng.random((50, 6)) < 0.5
    fields = {"neighbors": index, "neighbor_dist2": d2, "convex": flags, "concave": ~flags}
    fields["labels"] = np.arange(50)
    shuffled = {k: v.copy() for k, v in fields.items()}
    for row in range(50):  # the first 3 and the next 2 shuffled, as groups (3, 5) allow
        order = np.r_[rng.permutation(3), 3 + rng.permutation(2), 5]
        for key in ("neighbors", "neighbor_dist2", "convex", "concave"):
            shuffled[key][row] = fields[key][row, order]
    assert differences(nearest_first(fields), nearest_first(shuffled)) == []
    assert differences(fields, shuffled) != []
