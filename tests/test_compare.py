"""``towelsim compare``: planners on the same piles, rates and paired differences."""

from __future__ import annotations

import json

from towelsim.cli import main
from towelsim.reporting import mesh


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
    md = (tmp_path / "compare.md").read_text()
    assert "convex_wrinkle − highest_point" in md
    # the default cloth's record, and the note exactly when that cloth is not converged
    assert data["mesh"] == mesh.mesh_record(None)
    assert ("**Mesh-dependent, not a result:**" in md) is not data["mesh"]["converged"]
    assert data["figure"] == "compare.png" and "![compare.png](compare.png)" in md
    assert (tmp_path / "compare.png").stat().st_size > 0
    assert data["gallery"] == "gallery.png" and "![gallery.png](gallery.png)" in md


def test_compare_needs_two_known_planners(tmp_path, capsys):
    assert main(["compare", "--planners", "highest_point", "--out", str(tmp_path)]) == 2
    assert main(["compare", "--planners", "highest_point,nope", "--out", str(tmp_path)]) == 2


def _compare(out, *extra):
    argv = ["compare", "--planners", "highest_point,convex_wrinkle", "--tries", "2"]
    argv += ["--tries-per-pile", "1", "--towels", "1", "--workers", "1", "--quiet"]
    return main([*argv, *extra, "--out", str(out)])


def test_compare_runs_pile_by_pile_and_reports_the_finished_pairs(tmp_path):
    from towelsim.paper.protocols import CompareConfig, compare_specs

    specs = compare_specs(CompareConfig(tries=2, tries_per_pile=1, towels=1))
    assert [(s.experiment, s.planner) for s in specs] == [
        (1, "highest_point"),
        (1, "convex_wrinkle"),
        (2, "highest_point"),
        (2, "convex_wrinkle"),
    ]
    assert _compare(tmp_path) == 0
    assert _compare(tmp_path, "--report") == 0  # of the whole run
    assert "**report:** all 4 experiments finished" in (tmp_path / "compare.md").read_text()
    (tmp_path / "experiments" / "convex_wrinkle_e02" / "result.json").unlink()  # still running
    log = (tmp_path / "tries.jsonl").read_text()
    assert _compare(tmp_path, "--report") == 0
    assert (tmp_path / "tries.jsonl").read_text() == log  # nothing ran
    md = (tmp_path / "compare.md").read_text()
    assert "**partial report:** 3 of 4 experiments finished" in md
    assert "Not finished (1 experiments): `convex_wrinkle_e02`" in md
    data = json.loads((tmp_path / "compare.json").read_text())
    rows = {r["planner"]: r for r in data["planners"]}
    assert (rows["highest_point"]["piles"], rows["convex_wrinkle"]["piles"]) == (2, 1)
    assert data["not_finished"] == ["convex_wrinkle_e02"]


def test_compare_report_needs_a_run_with_the_same_arguments(tmp_path):
    assert _compare(tmp_path / "none", "--report") == 2


def test_compare_stopped_by_its_time_limit_exits_3_with_a_partial_report(tmp_path):
    argv = ["compare", "--planners", "highest_point,convex_wrinkle", "--tries", "1"]
    argv += ["--tries-per-pile", "1", "--towels", "1", "--workers", "2", "--quiet"]
    assert main([*argv, "--stop-after", "0", "--out", str(tmp_path)]) == 3
    md = (tmp_path / "compare.md").read_text()
    assert "stopped by --stop-after 0 s: 0 of 2 experiments finished" in md
