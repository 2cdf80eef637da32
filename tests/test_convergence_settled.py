"""The spot check's verdict, settled before its last piles are in
(``towelsim.experiments.bench.convergence_settled``; synthetic rows, no simulation)."""

from __future__ import annotations

import itertools

import numpy as np
from test_bench_convergence import CONVERGED, REF, SPOT, _rows, _write
from towelsim.experiments.bench import bench_convergence as bc
from towelsim.experiments.bench import convergence_settled as cs


def _complete(spot: list[dict], candidate: list[dict], outcome: dict) -> list[dict]:
    """The spot check's rows once its remaining piles have ``outcome``: per (seed, planner)
    a GN (absent: the pile was never tried)."""
    extra = []
    for r in candidate:
        gn = outcome.get((r["seed"], r["planner"]))
        if gn is not None:
            extra.append({**r, "condition": spot[0]["condition"], "gn": gn, "caught": gn > 0})
    return spot + extra


def test_a_verdict_that_no_remaining_pile_can_change_is_settled_and_decides(tmp_path):
    # the towels (every odd pile) caught by the spot check and never by the candidate
    spot = _rows(SPOT, CONVERGED, 26, 300, seed=2)
    for r in spot:
        r["caught"], r["gn"] = r["towel"] == "towel", int(r["towel"] == "towel")
    candidate = _rows(REF, {"highest_point": 0.0, "convex_wrinkle": 0.0}, 30, 40)
    verdict = cs.settled(spot, candidate)
    assert verdict["left"] == [bc.SEED0 + j for j in range(26, 30)]
    assert verdict["verdict"] == "does not agree" and "towel=towel" in verdict["because"]
    _write(tmp_path, spot, candidate)
    s = bc.write_report(tmp_path, None, None)
    assert s["reference"] is None and s["default"] is None
    check = s["agreements"][f"{REF} vs {SPOT}"]
    assert not check["agrees"] and check["settled"]["tries"] == 52
    text = (tmp_path / "summary.md").read_text()
    assert "**settled**: it does not agree whatever its 4 remaining piles" in text
    assert f"**Reference:** none: `{REF}` does not agree with the spot check" in text
    assert "**Default:** none." in text


def test_a_spot_check_that_agrees_whatever_comes_names_the_reference_early(tmp_path):
    same = _rows(REF, CONVERGED, 30, 40, seed=2)
    spot = [r for r in _rows(SPOT, CONVERGED, 30, 300, seed=2) if r["seed"] < 5029]
    verdict = cs.settled(spot, same)
    assert verdict == {"left": [5029], "verdict": "agrees", "because": []}
    _write(tmp_path, spot, same)
    s = bc.summary(tmp_path)
    assert s["reference"] == REF
    assert s["agreements"][f"{REF} vs {SPOT}"]["settled"]["verdict"] == "agrees"


def test_an_open_verdict_or_a_rule_with_too_many_outcomes_decides_nothing(tmp_path, monkeypatch):
    same = _rows(REF, CONVERGED, 30, 40, seed=2)
    spot = _rows(SPOT, CONVERGED, 30, 300, seed=2)
    assert cs.settled(spot[:44], same)["verdict"] is None  # 8 piles left: still open
    assert cs.settled(spot[:52], same)["verdict"] == "agrees"  # 4 left: settled
    monkeypatch.setattr(cs, "MAX_OUTCOMES", 1)  # every rule left open
    assert cs.settled(spot[:52], same)["verdict"] is None
    assert all(holds == set() for holds in cs.rule_outcomes(spot[:52], same).values())
    assert cs.settled(same, same) is None  # nothing left: the agreement is the verdict
    # too few tries for the spot check (20): not settled, whatever it says
    monkeypatch.undo()
    _write(tmp_path, same, spot[:18])
    assert bc.summary(tmp_path)["reference"] is None


def _interval(check: dict) -> tuple:
    return tuple(check["difference"].values())


def test_counting_outcomes_per_group_of_alike_piles_is_trying_every_assignment():
    """A rule's value depends on how many of the alike piles take each outcome, not on
    which: the counts give every difference (and interval) that every assignment of
    outcomes to the piles gives."""
    rng = np.random.default_rng(11)
    for trial in range(4):
        shares = {p: float(rng.uniform(0.2, 0.7)) for p in bc.PLANNERS}
        candidate = _rows(REF, shares, 16, 40, seed=trial)
        spot = _rows(SPOT, shares, 16, 300, seed=50 + trial)[: 2 * 13]  # 3 piles left
        left = cs.remaining(spot, candidate)
        pile_of = {r["seed"]: r for r in candidate}
        for p in bc.PLANNERS:
            for share in ("caught", "gn1"):
                every = set()
                for o in itertools.product((None, False, True), repeat=len(left)):
                    tried = [(s, h) for s, h in zip(left, o, strict=True) if h is not None]
                    extra = [cs._row(pile_of[s], p, h) for s, h in tried]
                    every.add(_interval(bc.share_check(spot + extra, candidate, p, share)))
                counted = cs._share_rule(spot, candidate, left, p, share, value=_interval)
                assert counted == every, (trial, p, share)
        for key, values in (("towel", bc.KINDS), ("scene", bc.SCENES)):
            for value in values:
                kind = [s for s in left if str(pile_of[s][key]) == value]
                every = set()
                for o in itertools.product((None, 0, 1, 2), repeat=len(kind)):
                    extra = cs._kind_rows(pile_of, list(zip(kind, o, strict=True)))
                    every.add(_interval(bc.kind_check(spot + extra, candidate, key, value)))
                counted = cs._kind_rule(spot, candidate, left, key, value, value=_interval)
                assert counted == every, (trial, key, value)


def test_a_settled_verdict_is_the_verdict_of_every_completion():
    """Soundness, on random small campaigns: whenever the verdict is called settled, the
    agreement on the finished spot check says the same, for every outcome of the piles that
    were left (here 2 piles: each never tried, or any GN 0, 1 or 2+ for each planner's try)."""
    rng = np.random.default_rng(7)
    called = {"agrees": 0, "does not agree": 0, None: 0}
    for trial in range(12):
        shares = {p: float(rng.uniform(0.1, 0.6)) for p in bc.PLANNERS}
        candidate = _rows(REF, shares, 24, 40, seed=trial)
        flip = rng.uniform(0, 0.3)  # the spot check: the candidate's tries, some flipped
        spot = []
        for r in candidate:
            if r["seed"] < bc.SEED0 + 22:
                hit = r["caught"] != (rng.random() < flip)
                spot.append({**r, "condition": SPOT, "caught": hit, "gn": int(hit)})
        verdict = cs.settled(spot, candidate)
        called[verdict["verdict"]] += 1
        if verdict["verdict"] is None:
            continue
        per_pile = [None, *itertools.product((0, 1, 2), repeat=len(bc.PLANNERS))]
        for piles in itertools.product(per_pile, repeat=len(verdict["left"])):
            outcome = {
                (s, p): gn
                for s, gns in zip(verdict["left"], piles, strict=True)
                if gns is not None  # a pile is logged whole, or not at all
                for p, gn in zip(bc.PLANNERS, gns, strict=True)
            }
            full = bc.agreement(_complete(spot, candidate, outcome), candidate)
            assert full["agrees"] == (verdict["verdict"] == "agrees"), (trial, outcome)
    assert called["agrees"] and called["does not agree"]  # both kinds were put to the test


def test_every_outcome_is_tried_because_a_rule_need_not_be_monotone():
    """Three towel piles caught once by the spot check, none by the candidate, one towel
    pile left: its rule fails if that pile is caught once, and holds if it is caught never
    or twice (the second catch widens the interval back over 0). Only the extremes would
    call the rule settled."""
    candidate = _rows(REF, {"highest_point": 0.0, "convex_wrinkle": 0.0}, 30, 40)
    spot, caught = [], 0
    for r in candidate:
        if r["seed"] >= bc.SEED0 + 28:  # left: 5028 (square towels), 5029 (towels)
            continue
        hit = r["towel"] == "towel" and r["planner"] == "convex_wrinkle" and caught < 3
        caught += hit
        spot.append({**r, "condition": SPOT, "caught": hit, "gn": int(hit)})
    last = [(r["seed"], r["planner"]) for r in candidate if r["seed"] == bc.SEED0 + 29]

    def holds(catches: int) -> bool:
        outcome = {key: int(i < catches) for i, key in enumerate(last)}
        rows = _complete(spot, candidate, outcome)
        return bc.kind_check(rows, candidate, "towel", "towel")["agrees"]

    assert [holds(k) for k in (0, 1, 2)] == [True, False, True]
    assert cs.rule_outcomes(spot, candidate)["towel=towel"] == {True, False}
    assert cs.settled(spot, candidate)["verdict"] is None


def test_a_spot_check_run_until_settled_stops_once_nothing_left_could_change_it(
    tmp_path, monkeypatch, capsys
):
    candidate = _rows(REF, CONVERGED, 30, 40, seed=2)
    spot = _rows(SPOT, CONVERGED, 30, 300, seed=2)  # the same draws: it will agree
    first = bc.SEED0 + 22
    _write(tmp_path, candidate, spot[: 2 * 22])  # 22 of its 30 piles: still open
    settles = next(
        k for k in range(22, 31) if (cs.settled(spot[: 2 * k], candidate) or {}).get("verdict")
    )
    assert 22 < settles < 30
    ran = []

    def pile_rows(c, seed, *args, checkpoint):
        ran.append(seed)
        return [r for r in spot if r["seed"] == seed]

    monkeypatch.setattr(bc, "pile_rows", pile_rows)
    condition = bc.CONDITIONS[SPOT]
    assert bc.run_condition(tmp_path, condition, 30, None, until_settled=True)
    assert ran == list(range(first, bc.SEED0 + settles))  # no pile once it settled
    assert f"settled: `{REF}` agrees with it" in capsys.readouterr().out
    assert bc.summary(tmp_path)["reference"] == REF
    assert bc.run_condition(tmp_path, condition, 30, None) and len(ran) == 30 - 22  # without
