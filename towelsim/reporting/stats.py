"""Interval estimates for success rates and their differences.

* :func:`wilson` — the Wilson score interval of a binomial proportion (Wilson 1927): good
  coverage at small counts and at rates near 0 or 1, where the Wald interval fails.
* :func:`paired_difference` — the difference of two pooled success rates measured on the
  same piles (Tables 5 vs 6, ``towelsim compare``), with an interval *paired by pile*: each
  pile is a cluster of tries, and the variance of the difference is the cluster (delta
  method) variance of a difference of ratio estimators, taken over the piles, with a
  Student-t quantile on ``piles - 1`` degrees of freedom. When every pile has the same
  number of tries for both planners this is exactly the paired t interval of the per-pile
  rate differences. Pairing removes the pile-to-pile variation both planners share.
* :func:`paired_permutation_p` — the exact two-sided p-value of the same difference by
  Fisher's randomization test for paired data: under "the two conditions do not differ"
  each pile's two sets of tries are exchangeable, so the difference is recomputed under
  every swap of the piles that differ. Its size is at most the level at any count, but on
  piles where few tries succeed it is far below it, and so has less power than the t
  interval (``experiments/studies/agreement_power.py`` measures both).
* :func:`unpaired_difference` — the difference of two independent proportions with
  Newcombe's hybrid score interval (Newcombe 1998, method 10, built from the two Wilson
  intervals; sound at small counts, unlike the Wald interval), e.g. towelsim against the
  paper, or the paper's Table 6 minus 5 from its totals alone.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from scipy import stats

from towelsim.errors import ConfigError

#: two-sided 95 %
Z95 = float(stats.norm.ppf(0.975))


@dataclasses.dataclass(frozen=True)
class Interval:
    """An estimate with a two-sided interval."""

    estimate: float
    low: float
    high: float

    def to_dict(self) -> dict:
        """JSON-ready: rounded to 6 digits, NaN (no interval) as ``None``."""
        return {k: (round(v, 6) if v == v else None) for k, v in dataclasses.asdict(self).items()}

    def percent(self, digits: int = 1) -> str:
        """``"79.7% [77.0, 82.2]"``."""
        e, lo, hi = (100 * v for v in (self.estimate, self.low, self.high))
        if math.isnan(e):
            return "– (no tries)"
        if math.isnan(lo):
            return f"{e:.{digits}f}% [no interval]"
        return f"{e:.{digits}f}% [{lo:.{digits}f}, {hi:.{digits}f}]"

    def points(self, digits: int = 1) -> str:
        """A difference in percentage points: ``"+11.0 pt [-1.7, 23.7]"``."""
        e, lo, hi = (100 * v for v in (self.estimate, self.low, self.high))
        if math.isnan(e):
            return "– (no paired piles)"
        if math.isnan(lo):
            return f"{e:+.{digits}f} pt [no interval: fewer than two piles]"
        return f"{e:+.{digits}f} pt [{lo:+.{digits}f}, {hi:+.{digits}f}]"

    def excludes_zero(self) -> bool:
        return bool(self.low > 0 or self.high < 0)


def wilson(successes: int, tries: int, z: float = Z95) -> Interval:
    """Wilson score interval of ``successes / tries`` (NaN for no tries)."""
    if tries < 0 or not 0 <= successes <= tries:
        raise ConfigError(f"need 0 <= successes <= tries, got {successes}/{tries}")
    if tries == 0:
        return Interval(math.nan, math.nan, math.nan)
    p = successes / tries
    z2 = z * z
    centre = (p + z2 / (2 * tries)) / (1 + z2 / tries)
    half = z * math.sqrt(p * (1 - p) / tries + z2 / (4 * tries * tries)) / (1 + z2 / tries)
    # clamped so that low <= p <= high holds exactly (rounding at p = 0 or 1)
    return Interval(p, min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half)))


def _per_pile(who: str, *counts) -> tuple[np.ndarray, ...]:
    """The four per-pile sequences of a paired comparison as float arrays, checked."""
    arrays = tuple(np.asarray(v, dtype=float) for v in counts)
    if len({a.shape for a in arrays}) != 1 or arrays[0].ndim != 1:
        raise ConfigError(f"{who} needs four equally long per-pile sequences")
    return arrays


def paired_difference(a_successes, a_tries, b_successes, b_tries, level: float = 0.95) -> Interval:
    """Rate of B minus rate of A, both pooled over the same piles, paired by pile.

    Args:
        a_successes: one entry per pile.
        a_tries: one entry per pile.
        b_successes: one entry per pile.
        b_tries: one entry per pile.
        level: confidence level of the interval.
    """
    sa, na, sb, nb = _per_pile("paired_difference", a_successes, a_tries, b_successes, b_tries)
    if na.sum() == 0 or nb.sum() == 0:
        return Interval(math.nan, math.nan, math.nan)
    pa, pb = sa.sum() / na.sum(), sb.sum() / nb.sum()
    piles = len(sa)
    if piles < 2:
        return Interval(pb - pa, math.nan, math.nan)
    residual = (sb - pb * nb) / nb.mean() - (sa - pa * na) / na.mean()
    se = math.sqrt(float(np.sum(residual**2)) / (piles * (piles - 1)))
    q = _t_quantile(0.5 + level / 2, piles - 1)
    return Interval(pb - pa, pb - pa - q * se, pb - pa + q * se)


#: the most piles that differ whose swaps are all enumerated (2^16 = 65,536); past it,
#: :data:`PERMUTATIONS` random swaps drawn from a fixed seed
EXACT_PILES = 16
PERMUTATIONS = 65_536


def paired_permutation_p(a_successes, a_tries, b_successes, b_tries) -> float:
    """Two-sided p-value of "rate of B minus rate of A" (pooled over the same piles, as in
    :func:`paired_difference`) by the paired randomization test (Fisher 1935, §21).

    Under the null hypothesis the two conditions' tries on a pile are exchangeable, so
    each pile may be swapped. The p-value is the share of the swaps whose difference is at
    least as far from 0 as the one observed. Piles whose two sides are alike change nothing
    when swapped and are left out. All swaps are enumerated up to :data:`EXACT_PILES`
    differing piles; past that, a fixed-seed sample of :data:`PERMUTATIONS` swaps is
    drawn, so the answer is deterministic. Returns 1.0 when no pile differs, and NaN when
    either side has no tries.
    """
    sa, na, sb, nb = _per_pile("paired_permutation_p", a_successes, a_tries, b_successes, b_tries)
    if na.sum() == 0 or nb.sum() == 0:
        return math.nan
    differ = (sa != sb) | (na != nb)
    if not differ.any():
        return 1.0
    k = int(differ.sum())
    if k <= EXACT_PILES:
        swap = ((np.arange(2**k)[:, None] >> np.arange(k)) & 1).astype(bool)
    else:
        swap = np.random.default_rng(0).random((PERMUTATIONS, k)) < 0.5
    da, db, ta, tb = sa[differ], sb[differ], na[differ], nb[differ]
    fixed_s, fixed_n = sa[~differ].sum(), na[~differ].sum()  # alike on both sides
    sum_a = fixed_s + np.where(swap, db, da).sum(axis=1)
    sum_b = fixed_s + np.where(swap, da, db).sum(axis=1)
    tries_a = fixed_n + np.where(swap, tb, ta).sum(axis=1)
    tries_b = fixed_n + np.where(swap, ta, tb).sum(axis=1)
    stat = np.abs(sum_b / tries_b - sum_a / tries_a)
    observed = abs(sb.sum() / nb.sum() - sa.sum() / na.sum())
    return float(np.mean(stat >= observed - 1e-12))


@functools.lru_cache(maxsize=256)
def _t_quantile(p: float, df: int) -> float:
    """Student-t quantile, cached: SciPy's takes a millisecond, and the convergence
    benchmark asks for the same few thousands of times."""
    return float(stats.t.ppf(p, df))


def unpaired_difference(
    a_successes: int, a_tries: int, b_successes: int, b_tries: int, z: float = Z95
) -> Interval:
    """``b/b_tries - a/a_tries`` for independent samples, Newcombe's hybrid score interval."""
    if a_tries == 0 or b_tries == 0:
        return Interval(math.nan, math.nan, math.nan)
    a, b = wilson(a_successes, a_tries, z), wilson(b_successes, b_tries, z)
    d = b.estimate - a.estimate
    low = d - math.sqrt((b.estimate - b.low) ** 2 + (a.high - a.estimate) ** 2)
    high = d + math.sqrt((b.high - b.estimate) ** 2 + (a.estimate - a.low) ** 2)
    return Interval(d, low, high)
