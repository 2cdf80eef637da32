"""Wilson intervals, Newcombe's difference and the pile-paired difference against known values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as scipy_stats

from towelsim.errors import ConfigError
from towelsim.reporting.stats import (
    paired_difference,
    paired_permutation_p,
    unpaired_difference,
    wilson,
)


@pytest.mark.parametrize(
    ("successes", "tries", "low", "high"),
    [
        (81, 263, 0.2553, 0.3662),  # Newcombe (1998), Stat. Med. 17:857, Table II
        (0, 10, 0.0, 0.2775),
        (10, 10, 0.7225, 1.0),
        (5, 10, 0.2366, 0.7634),
    ],
)
def test_wilson_matches_published_values(successes, tries, low, high):
    ci = wilson(successes, tries)
    assert ci.estimate == pytest.approx(successes / tries)
    assert ci.low == pytest.approx(low, abs=1e-4)
    assert ci.high == pytest.approx(high, abs=1e-4)


def test_wilson_of_the_papers_headline_rate():
    ci = wilson(692, 868)
    assert ci.percent() == "79.7% [76.9, 82.3]"


def test_wilson_rejects_impossible_counts_and_is_nan_without_tries():
    with pytest.raises(ConfigError):
        wilson(3, 2)
    assert math.isnan(wilson(0, 0).estimate)
    assert wilson(0, 0).percent() == "– (no tries)"  # not "nan%"
    assert wilson(0, 0).points() == "– (no paired piles)"


def test_newcombe_difference_matches_the_published_example():
    # Newcombe (1998), Stat. Med. 17:873, example (a): 56/70 - 48/80, method 10
    ci = unpaired_difference(48, 80, 56, 70)
    assert ci.estimate == pytest.approx(0.2)
    assert (ci.low, ci.high) == pytest.approx((0.0524, 0.3339), abs=1e-4)


def test_papers_table_6_minus_5_does_not_exclude_zero():
    ci = unpaired_difference(64, 100, 75, 100)
    assert ci.estimate == pytest.approx(0.11)
    assert not ci.excludes_zero()


def test_paired_difference_with_equal_tries_is_the_paired_t_interval():
    a = np.array([8, 13, 17, 15, 11])
    b = np.array([17, 15, 17, 11, 15])
    n = np.full(5, 20)
    ci = paired_difference(a, n, b, n)
    d = (b - a) / 20
    half = scipy_stats.t.ppf(0.975, 4) * d.std(ddof=1) / math.sqrt(5)
    assert ci.estimate == pytest.approx(d.mean())
    assert (ci.low, ci.high) == pytest.approx((d.mean() - half, d.mean() + half))


def test_paired_difference_by_hand_with_unequal_tries():
    # piles: A 1/2, 3/4; B 2/2, 2/4 -> pA = pB = 4/6, mean tries 3 for both
    ci = paired_difference([1, 3], [2, 4], [2, 2], [2, 4])
    pa = pb = 4 / 6
    r = [((2 - pb * 2) - (1 - pa * 2)) / 3, ((2 - pb * 4) - (3 - pa * 4)) / 3]
    se = math.sqrt((r[0] ** 2 + r[1] ** 2) / 2)
    q = scipy_stats.t.ppf(0.975, 1)
    assert ci.estimate == pytest.approx(0.0)
    assert (ci.low, ci.high) == pytest.approx((-q * se, q * se))


def test_pairing_removes_shared_pile_variation():
    # piles differ a lot, B is always 2 of 20 better: paired interval is tight
    a = np.array([2, 18, 10, 6, 14])
    n = np.full(5, 20)
    paired = paired_difference(a, n, a + 2, n)
    unpaired = unpaired_difference(a.sum(), n.sum(), (a + 2).sum(), n.sum())
    assert paired.excludes_zero() and not unpaired.excludes_zero()


def test_paired_difference_needs_matching_piles():
    with pytest.raises(ConfigError):
        paired_difference([1, 2], [2, 2], [1], [2])
    assert math.isnan(paired_difference([1], [2], [2], [2]).low)


def test_the_randomization_test_counts_every_swap_of_the_piles_that_differ():
    # four piles caught once by B and never by A, seven alike: 2 of the 2^4 swaps are as
    # far from 0 as the observed difference (all four one way, or all the other)
    a, b, n = [0] * 11, [1] * 4 + [0] * 7, [2] * 11
    assert paired_permutation_p(a, n, b, n) == pytest.approx(2 / 16)
    assert paired_permutation_p(b, n, a, n) == pytest.approx(2 / 16)  # two-sided
    assert paired_permutation_p(a, n, a, n) == 1.0  # no pile differs
    assert math.isnan(paired_permutation_p([0], [0], [0], [0]))
    with pytest.raises(ConfigError):
        paired_permutation_p([0, 1], [1, 1], [0], [1])


def test_the_randomization_test_past_the_exact_limit_is_sampled_from_a_fixed_seed():
    rng = np.random.default_rng(3)
    a, b = (rng.random(40) < 0.3).astype(int), (rng.random(40) < 0.6).astype(int)
    ones = [1] * 40
    p = paired_permutation_p(a, ones, b, ones)
    assert p == paired_permutation_p(a, ones, b, ones)  # deterministic
    # one try a pile: the randomization test is the exact sign test on the discordant piles
    up, down = int(((b == 1) & (a == 0)).sum()), int(((a == 1) & (b == 0)).sum())
    assert up + down > 16  # past the exact limit
    assert p == pytest.approx(scipy_stats.binomtest(up, up + down).pvalue, abs=0.01)
