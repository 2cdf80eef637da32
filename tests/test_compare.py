"""``towelsim compare``: planners on the same piles, rates and paired differences."""

from __future__ import annotations

import json

from towelsim.cli import main


def test_compare_two_planners_on_paired_piles(tmp_path):
    argv = ["compare", "--planners", "highest_point,convex_wrinkle", "--tries", "1"]
    argv += ["--tries-per-pile", "1", "--towels", "1", "--workers", "1", "--quiet"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "compare.json").read_text())
    rows = {r["planner"]: r for r in data["planners"]}
    assert set(rows) == {"highest_point", "convex_wrinkle"}
    for row in rows.values():
        assert row["tries"] == 1 and row["piles"] == 1
        assert sum(row["gn"]) == 1
        assert row["success"]["low"] <= row["success"]["estimate"] <= row["success"]["high"]
    (pair,) = data["differences"]
    assert (pair["a"], pair["b"]) == ("highest_point", "convex_wrinkle")
    expected = rows["convex_wrinkle"]["successes"] - rows["highest_point"]["successes"]
    assert abs(pair["paired_by_pile"]["estimate"] - expected) < 1e-9
    assert pair["paired_by_pile"]["low"] is None  # one pile: no interval, said so
    lines = [json.loads(x) for x in (tmp_path / "tries.jsonl").read_text().splitlines()]
    seeds = {(r["planner"], r["experiment"]): r["seed"] for r in lines}
    assert seeds[("highest_point", 1)] == seeds[("convex_wrinkle", 1)]  # the same pile
    assert "convex_wrinkle − highest_point" in (tmp_path / "compare.md").read_text()


def test_compare_needs_two_known_planners(tmp_path, capsys):
    assert main(["compare", "--planners", "highest_point", "--out", str(tmp_path)]) == 2
    assert main(["compare", "--planners", "highest_point,nope", "--out", str(tmp_path)]) == 2
