"""Is the spot check's verdict settled before its last piles are in?

``towelsim bench convergence`` names a reference only from the spot check (the finest uniform
mesh) against the next coarser mesh. The spot check is the dearest condition by far: at 1 cm
a pile took up to 1.6 hours to drop on this machine. Often its verdict stops depending on the
piles still to come long before they are tried. This module says when.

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
The enumeration grows as 4 to the power of the remaining piles, so past :data:`MAX_LEFT`
piles the verdict is open without looking.
"""

from __future__ import annotations

import itertools

#: the most remaining piles whose outcomes are enumerated (4^6 = 4,096 outcomes per rule)
MAX_LEFT = 6
#: what a remaining pile's try can be, for a rule of one share (None: never made)
_TRY = (None, False, True)


def remaining(spot_rows: list[dict], coarser_rows: list[dict]) -> list[int]:
    """The piles (seeds) the coarser condition ran that the spot check has not."""
    done = {r["seed"] for r in spot_rows}
    return sorted({r["seed"] for r in coarser_rows} - done)


def settled(spot_rows: list[dict], coarser_rows: list[dict]) -> dict | None:
    """The spot check's verdict on ``coarser_rows`` whatever its remaining piles give.

    Returns None when no pile is left: the agreement itself is then the verdict. Otherwise
    returns ``{"left": [seeds], "verdict": "agrees" | "does not agree" | None, "because":
    [rules]}``. ``because`` lists the rules that fail under every outcome (for "does not
    agree"). The verdict is None when it is still open, or when more than :data:`MAX_LEFT`
    piles are left.
    """
    left = remaining(spot_rows, coarser_rows)
    if not left:
        return None
    out: dict = {"left": left, "verdict": None, "because": []}
    if len(left) > MAX_LEFT:
        return out
    verdicts = rule_outcomes(spot_rows, coarser_rows)
    fails = [rule for rule, holds in verdicts.items() if holds == {False}]
    if fails:
        out["verdict"], out["because"] = "does not agree", fails
    elif all(holds == {True} for holds in verdicts.values()):
        out["verdict"] = "agrees"
    return out


def rule_outcomes(spot_rows: list[dict], coarser_rows: list[dict]) -> dict[str, set[bool]]:
    """Per rule of the agreement ("highest_point caught", …, "towel=towel", …), whether it
    holds under each outcome of the spot check's remaining piles: {True}, {False} or both.
    Every outcome is tried, not only the extreme ones: a rule need not be monotone in the
    outcome (one more catch can widen an interval enough to include 0 again)."""
    from towelsim.experiments.bench import bench_convergence as bc

    left = remaining(spot_rows, coarser_rows)
    pile_of = {r["seed"]: r for r in coarser_rows}
    out: dict[str, set[bool]] = {}
    for p in bc.PLANNERS:
        for share in ("caught", "gn1"):
            out[f"{p} {share}"] = {
                bc.share_check(
                    spot_rows + _share_rows(pile_of, left, p, o), coarser_rows, p, share
                )["agrees"]
                for o in itertools.product(_TRY, repeat=len(left))
            }
    for key, values in (("towel", bc.KINDS), ("scene", bc.SCENES)):
        for value in values:
            kind = [s for s in left if str(pile_of[s][key]) == value]
            out[f"{key}={value}"] = {
                bc.kind_check(spot_rows + _kind_rows(pile_of, kind, o), coarser_rows, key, value)[
                    "agrees"
                ]
                for o in itertools.product((None, 0, 1, 2), repeat=len(kind))
            }
    return out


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


def _share_rows(pile_of: dict, left: list[int], planner: str, outcome: tuple) -> list[dict]:
    """The remaining piles' tries under ``planner`` for one outcome (a hit or a miss per
    pile, None for a pile never tried): a hit is a catch with GN = 1, so the same outcome
    serves the caught share and the GN = 1 share."""
    return [
        _row(pile_of[s], planner, hit)
        for s, hit in zip(left, outcome, strict=True)
        if hit is not None
    ]


def _kind_rows(pile_of: dict, kind: list[int], outcome: tuple) -> list[dict]:
    """The remaining piles' tries for one outcome of a kind's rule: per pile the tries that
    catch cloth (0 to 2, both planners), None for a pile never tried."""
    from towelsim.experiments.bench.bench_convergence import PLANNERS

    return [
        _row(pile_of[s], p, i < caught)
        for s, caught in zip(kind, outcome, strict=True)
        if caught is not None
        for i, p in enumerate(PLANNERS)
    ]
