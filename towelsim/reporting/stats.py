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


def paired_difference(a_successes, a_tries, b_successes, b_tries, level: float = 0.95) -> Interval:
    """Rate of B minus rate of A, both pooled over the same piles, paired by pile.

    Args:
        a_successes: one entry per pile.
        a_tries: one entry per pile.
        b_successes: one entry per pile.
        b_tries: one entry per pile.
        level: confidence level of the interval.
    """
    sa, na, sb, nb = (
        np.asarray(v, dtype=float) for v in (a_successes, a_tries, b_successes, b_tries)
    )
    if not sa.shape == na.shape == sb.shape == nb.shape or sa.ndim != 1:
        raise ConfigError("paired_difference needs four equally long per-pile sequences")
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
