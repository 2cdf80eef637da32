"""``experiments/studies/agreement_power.py``: the agreement rule's size and power, on
rates read from a try log (synthetic rows, no simulation)."""

from __future__ import annotations

import gzip
import json

import pytest
from towelsim.experiments.studies import agreement_power as ap


def _log(tmp_path, caught: dict) -> object:
    """A gzipped try log: per (planner, towel kind) ``caught`` of 10 tries (all GN = 1)."""
    rows = []
    for (planner, towel), k in caught.items():
        rows += [
            {"planner": planner, "towel": towel, "caught": i < k, "gn": int(i < k)}
            for i in range(10)
        ]
    path = tmp_path / "log.jsonl.gz"
    with gzip.open(path, "wt") as f:
        f.writelines(json.dumps(r) + "\n" for r in rows)
    return path


def test_rates_are_read_per_planner_and_towel_kind(tmp_path):
    path = _log(tmp_path, {("convex_wrinkle", "towel"): 3, ("highest_point", "towel"): 0})
    rates = ap.read_rates(path)
    assert rates[("convex_wrinkle", "towel")] == (0.3, 1.0)
    assert rates[("highest_point", "towel")] == (0.0, 1.0)  # no catch: GN = 1 share moot
    (tmp_path / "empty.jsonl").write_text("")
    with pytest.raises(SystemExit, match="no tries"):
        ap.read_rates(tmp_path / "empty.jsonl")


def test_identical_conditions_that_never_catch_agree_and_a_sure_catch_is_seen(tmp_path, capsys):
    nothing = {
        (p, t): (0.0, 1.0)
        for p in ("highest_point", "convex_wrinkle")
        for t in ("square_towel", "towel")
    }
    size = ap.study(nothing, 8, 5, None, 0, "towel")
    assert size["rule_does_not_agree"] == 0.0 and size["towel=towel_t"] == 0.0
    sure = ap.study(nothing, 8, 5, ("convex_wrinkle", "towel", 100.0), 0, "towel")
    assert sure["rule_does_not_agree"] == 1.0 and sure["a_share_past_the_cap"] == 1.0
    assert sure["towel=towel_t"] == 1.0
    # 4 towel piles all one way: the exact test's p is 2/16, not below 0.05
    assert sure["towel=towel_exact"] == 0.0
    path = _log(tmp_path, {("convex_wrinkle", "towel"): 2})
    assert (
        ap.main(
            [
                "--rates",
                str(path),
                "--piles",
                "8",
                "--draws",
                "3",
                "--shift",
                "20",
                "--json",
                str(tmp_path / "out.json"),
            ]
        )
        == 0
    )
    out = json.loads((tmp_path / "out.json").read_text())
    assert [r["shift"] for r in out["results"]] == [None, ["convex_wrinkle", "towel", 20.0]]
    assert "| none (size) |" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="--piles"):
        ap.main(["--rates", str(path), "--piles", "1"])
