"""Figure helpers: what they plot, without looking at pixels."""

import numpy as np

from towelsim import figures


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
