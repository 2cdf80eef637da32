"""The exactness check used for planner speed-ups reports every kind of difference."""

import numpy as np
from towelsim.experiments.planner_regression import differences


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
