"""Is the spot check's verdict settled before its last piles are in?

``towelsim bench convergence`` names a reference only from the spot check (the finest uniform
mesh) against the next coarser mesh. The spot check is the dearest condition by far: at 1 cm
a pile took up to 2 hours to drop and try on this machine. Often its verdict stops depending on
the piles still to come long before they are tried. This module says when.

The spot check's remaining piles are those the coarser condition ran and the spot check has
not. Each rule of :func:`~towelsim.experiments.bench.bench_convergence.agreement` is tried
against every outcome those piles could have, one rule at a time:

* a planner's caught share, or its GN = 1 share: each remaining pile's try under that planner
  hits, misses, or is never made (the pile cannot be dropped under the spot check and is
  replaced by a seed the coarser condition never ran, so it is not paired);
* a towel kind's or scene's caught share: each remaining pile of that kind has 0, 1 or 2
  tries that catch cloth, or is never made.

The verdict is **settled** "does not agree" when one rule fails under every outcome of its
piles, and "agrees" when every rule holds under every outcome of its piles. Otherwise it is
open. Both answers are sound: the real outcome is one of the outcomes tried for each rule.
The answer can be too cautious, though. Different outcomes could each break a different rule,
and then it says "open" where the verdict is in fact settled. It never says settled wrongly.

A rule's value depends on the piles only through how many of them take each outcome, among
piles that are alike for it (their try under the coarser condition the same: a hit or a
miss for a share, the count of catches for a kind), because a paired difference is a sum
over piles. So a rule is tried once per such count, not once per assignment of outcomes to
piles: some thousands of outcomes for twenty piles left, where the assignments number 3^20.
A rule with more than :data:`MAX_OUTCOMES` counts is left open.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator

#: the most outcomes (counts per group of alike piles) tried for one rule
MAX_OUTCOMES = 20_000
#: what a remaining pile's try can be, for a rule of one share (None: never made)
_TRY = (None, False, True)
#: what a remaining pile can give a kind's rule: its catches of 2 tries (None: never made)
_PILE = (None, 0, 1, 2)


def remaining(spot_rows: list[dict], coarser_rows: list[dict]) -> list[int]:
    """The piles (seeds) the coarser condition ran that the spot check has not."""
    done = {r["seed"] for r in spot_rows}
    return sorted({r["seed"] for r in coarser_rows} - done)


def settled(spot_rows: list[dict], coarser_rows: list[dict]) -> dict | None:
    """The spot check's verdict on ``coarser_rows`` whatever its remaining piles give.

    Returns None when no pile is left: the agreement itself is then the verdict. Otherwise
    returns ``{"left": [seeds], "verdict": "agrees" | "does not agree" | None, "because":
    [rules]}``. ``because`` lists the rules that fail under every outcome (for "does not
    agree"). The verdict is None while it is open.
    """
    left = remaining(spot_rows, coarser_rows)
    if not left:
        return None
    out: dict = {"left": left, "verdict": None, "because": []}
    verdicts = rule_outcomes(spot_rows, coarser_rows)
    fails = [rule for rule, holds in verdicts.items() if holds == {False}]
    if fails:
        out["verdict"], out["because"] = "does not agree", fails
    elif all(holds == {True} for holds in verdicts.values()):
        out["verdict"] = "agrees"
    return out


def rule_outcomes(spot_rows: list[dict], coarser_rows: list[dict]) -> dict[str, set[bool]]:
    """Per rule of the agreement ("highest_point caught", …, "towel=towel", …), whether it
    holds under each outcome of the spot check's remaining piles: {True}, {False}, both, or
    none (an empty set: more than :data:`MAX_OUTCOMES` outcomes, left open). Every outcome
    is tried, not only the extreme ones: a rule need not be monotone in the outcome (one
    more catch can widen an interval enough to include 0 again)."""
    from towelsim.experiments.bench import bench_convergence as bc

    left = remaining(spot_rows, coarser_rows)
    out: dict[str, set[bool]] = {}
    for p in bc.PLANNERS:
        for share in ("caught", "gn1"):
            out[f"{p} {share}"] = _share_rule(spot_rows, coarser_rows, left, p, share)
    for key, values in (("towel", bc.KINDS), ("scene", bc.SCENES)):
        for value in values:
            out[f"{key}={value}"] = _kind_rule(spot_rows, coarser_rows, left, key, value)
    return out


def _share_rule(spot_rows, coarser_rows, left, planner: str, share: str, value=None) -> set:
    """:func:`rule_outcomes` for one planner's share: the piles alike when the coarser
    condition's try under ``planner`` hit (or missed) alike; the others are not paired.
    ``value`` reads the check (default: whether it agrees; the tests read its interval)."""
    from towelsim.experiments.bench.bench_convergence import share_check

    tried = {r["seed"]: r for r in coarser_rows if r["planner"] == planner}
    hit = {s: bool(r["caught"]) if share == "caught" else r["gn"] == 1 for s, r in tried.items()}

    def rule(outcome) -> bool:
        extra = [_row(tried[s], planner, state) for s, state in outcome if state is not None]
        return (value or _agrees)(share_check(spot_rows + extra, coarser_rows, planner, share))

    return _holds(_groups([s for s in left if s in tried], hit.get), _TRY, rule)


def _kind_rule(spot_rows, coarser_rows, left, key: str, kind_value: str, value=None) -> set:
    """:func:`rule_outcomes` for one towel kind's or scene's caught share: the piles of that
    kind alike when the coarser condition caught cloth as often on them."""
    from towelsim.experiments.bench.bench_convergence import caught_per_pile, kind_check

    pile_of = {r["seed"]: r for r in coarser_rows}
    caught = caught_per_pile(coarser_rows)
    kind = [s for s in left if str(pile_of[s][key]) == kind_value]

    def rule(outcome) -> bool:
        rows = spot_rows + _kind_rows(pile_of, outcome)
        return (value or _agrees)(kind_check(rows, coarser_rows, key, kind_value))

    return _holds(_groups(kind, caught.get), _PILE, rule)


def _agrees(check: dict) -> bool:
    return check["agrees"]


def _groups(seeds: list[int], alike) -> list[list[int]]:
    """``seeds`` in groups of piles that are alike for a rule (``alike(seed)`` the same)."""
    by: dict = {}
    for s in seeds:
        by.setdefault(alike(s), []).append(s)
    return list(by.values())


def _holds(groups: list[list[int]], states: tuple, rule) -> set:
    """The values ``rule(outcome)`` takes over every count of ``states`` in each group
    (``outcome``: (seed, state) pairs); empty if there are more than :data:`MAX_OUTCOMES`."""
    counts = math.prod(math.comb(len(g) + len(states) - 1, len(states) - 1) for g in groups)
    if counts > MAX_OUTCOMES:
        return set()
    return {rule(outcome) for outcome in _outcomes(groups, states)}


def _outcomes(groups: list[list[int]], states: tuple) -> Iterator[list[tuple[int, object]]]:
    """One assignment of ``states`` to the piles per count of each state in each group."""
    for split in itertools.product(*(_compositions(len(g), len(states)) for g in groups)):
        outcome = []
        for group, counts in zip(groups, split, strict=True):
            seeds = iter(group)
            for state, k in zip(states, counts, strict=True):
                outcome += [(next(seeds), state) for _ in range(k)]
        yield outcome


def _compositions(n: int, parts: int) -> list[tuple[int, ...]]:
    """Every way of writing ``n`` as ``parts`` counts (non-negative, in order)."""
    if parts == 1:
        return [(n,)]
    return [(k, *rest) for k in range(n + 1) for rest in _compositions(n - k, parts - 1)]


def _row(pile: dict, planner: str, caught: bool) -> dict:
    """A hypothetical try of the spot check on ``pile`` (a coarser condition's row of it)."""
    return {
        "seed": pile["seed"],
        "towel": pile["towel"],
        "scene": pile["scene"],
        "towels": pile["towels"],
        "planner": planner,
        "caught": caught,
        "gn": int(caught),
    }


def _kind_rows(pile_of: dict, outcome: list[tuple[int, int | None]]) -> list[dict]:
    """The remaining piles' tries for one outcome of a kind's rule: per pile the tries that
    catch cloth (0 to 2, both planners), None for a pile never tried."""
    from towelsim.experiments.bench.bench_convergence import PLANNERS

    return [
        _row(pile_of[s], p, i < caught)
        for s, caught in outcome
        if caught is not None
        for i, p in enumerate(PLANNERS)
    ]
