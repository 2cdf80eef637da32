"""Figure helpers: what they plot, without looking at pixels."""

import numpy as np

from towelsim.reporting import figures


class _Axes:
    def __init__(self):
        self.calls = []

    def errorbar(self, x, y, **kwargs):
        self.calls.append((np.asarray(x), np.asarray(y)))


def test_an_experiment_without_tries_keeps_the_numbers_of_the_others():
    ax = _Axes()
    figures._rates(ax, [(3, 4), (0, 0), (1, 2)], "k", "sim", 0.0)
    ((x, y),) = ax.calls
    np.testing.assert_array_equal(x, [1.0, 3.0])
    np.testing.assert_allclose(y, [0.75, 0.5])


def test_no_experiment_with_tries_plots_nothing():
    ax = _Axes()
    figures._rates(ax, [(0, 0)], "k", "sim", 0.0)
    assert ax.calls == []


def _interval(e, lo, hi):
    return {"estimate": e, "low": lo, "high": hi}


def test_comparison_figure_plots_each_planner_and_each_pair(tmp_path):
    rows = [
        {
            "planner": "a",
            "tries": 40,
            "gn_shares": [0.5, 0.4, 0.1],
            "success": _interval(0.4, 0.26, 0.56),
        },
        {
            "planner": "b",
            "tries": 0,
            "gn_shares": [None, None, None],
            "success": _interval(None, None, None),
        },
    ]
    pairs = [{"a": "a", "b": "b", "paired_by_pile": _interval(0.1, None, None)}]
    cfg = {"towels": 5, "towel": "square_towel", "scene": "table", "tries_per_pile": 20}
    data = {"planners": rows, "differences": pairs, "config": {**cfg, "physics": "coarse"}}
    path = figures.comparison(data, tmp_path / "compare.png")
    assert path.exists() and path.stat().st_size > 0


def test_an_interval_without_bounds_is_a_dot_and_without_estimate_nothing():
    ax = _Axes()
    figures._interval(ax, 1.0, _interval(0.25, None, None), "k")
    figures._interval(ax, 2.0, _interval(None, None, None), "k")
    ((x, y),) = ax.calls
    np.testing.assert_allclose((x, y), ([0.25], [1.0]))


def test_the_gallery_shows_every_table_before_any_twice():
    from towelsim.reporting.figures import _spread

    entries = [
        {"outcome": outcome, "group": f"table_{t}", "n": k}
        for t in range(1, 7)
        for k in range(3)
        for outcome in ("failure",)
    ]
    chosen = _spread(entries, "failure", 6)
    assert [e["group"] for e in chosen] == [f"table_{t}" for t in range(1, 7)]
    assert [e["group"] for e in _spread(entries, "failure", 8)][6:] == ["table_1", "table_2"]
    assert _spread(entries, "success", 3) == []
