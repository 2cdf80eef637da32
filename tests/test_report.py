"""Tables and summary from synthetic results (no physics): totals, notes, paired 6 − 5."""

from __future__ import annotations

import csv
import io
import types

import pytest

from towelsim.paper.protocols import ReproduceConfig, table_specs
from towelsim.paper.tables import paper_tables
from towelsim.reporting import report
from towelsim.reporting.summary import summary_data, summary_markdown
from towelsim.runs.experiment import ExperimentResult

CFG = ReproduceConfig(tables=(2, 5, 6), experiments=2, towels=3, tries=4)


def _record(k: int, gn: int) -> dict:
    failure = {0: "empty_grasp", 1: "none", 2: "double_grasp"}[min(gn, 2)]
    return {"try_index": k, "gn": gn, "failure": failure, "wall_s": 2.0, "plan_ms": 50.0}


def _results(gns: dict) -> dict:
    results = {}
    for spec in table_specs(CFG):
        records = [_record(k, g) for k, g in enumerate(gns[(spec.arm, spec.experiment)])]
        stopped = "tries" if spec.arm != "table_2" else "empty"
        refills = 1 if (spec.arm, spec.experiment) == ("table_6", 1) else 0
        results[spec.key] = ExperimentResult(spec, records, refills=refills, stopped=stopped)
    return results


GNS = {
    ("table_2", 1): [1, 0, 1, 1],
    ("table_2", 2): [2, 1],
    ("table_5", 1): [0, 0, 1, 1],
    ("table_5", 2): [1, 0, 0, 0],
    ("table_6", 1): [1, 1, 1, 0],
    ("table_6", 2): [1, 1, 0, 0],
}


def test_table_rows_count_gn_columns_and_total():
    rows = report.table_rows(report.arm_results(_results(GNS), "table_2"), paper_tables()[2])
    assert [(r["gn0"], r["gn1"], r["gn2"], r["tries"]) for r in rows] == [
        (1, 3, 0, 4),
        (0, 1, 1, 2),
        (1, 4, 1, 6),
    ]
    assert rows[-1]["paper_gn1"] == 176 and rows[-1]["paper_tries"] == 223
    parsed = list(csv.DictReader(io.StringIO(report.table_csv(rows))))
    assert parsed[-1]["experiment"] == "total" and parsed[-1]["success_rate"] == "0.6667"


def test_paired_comparison_pairs_experiments_by_number():
    results = _results(GNS)
    diff = report.paired_comparison(
        report.arm_results(results, "table_5"), report.arm_results(results, "table_6")
    )
    assert diff.estimate == pytest.approx((5 - 3) / 8)


def test_markdown_table_and_summary_say_what_happened():
    results = _results(GNS)
    mine = report.arm_results(results, "table_6")
    notes = report.table_notes(mine, missing=[])
    md = report.table_markdown(6, mine, paper_tables()[6], notes)
    assert "refilled" in md and "| 1 | 1 | 3 | 0 | 4 |" in md
    outcome = types.SimpleNamespace(
        results=results, errors={}, wall_s=60.0, resumed_tries=0, dropped_log_lines=0
    )
    arms = {"table_2": 2, "table_5": 5, "table_6": 6}
    meta = {"command": "towelsim reproduce", "config": {"physics": "reference"}}
    data = summary_data(CFG, outcome, arms, paper_tables(), meta, [])
    assert data["overall"]["successes"] == 4 and data["overall"]["paper_tries"] == 223
    assert data["table_6_minus_5"]["towelsim_paired_by_pile"]["estimate"] == pytest.approx(0.25)
    text = summary_markdown(data)
    assert "Table 6 (convex wrinkle) minus Table 5" in text
    assert "22 tries made in 60.0 s this session: 22.0 tries/minute (all workers)\n" in text
    outcome.errors = {"table_2_e02": "SimulationUnstableError: ..."}
    text = summary_markdown(summary_data(CFG, outcome, arms, paper_tables(), meta, []))
    assert "includes 1 failed experiment(s), whose tries are not counted" in text


def test_missing_experiments_are_noted():
    notes = report.table_notes([], missing=["table_2_e02"])
    assert notes == ["not finished (see summary.md): table_2_e02"]


def test_paper_numbers_stay_with_their_experiment_when_one_is_missing():
    """Experiment 1 failed: experiment 2's row shows the paper's experiment 2, not 1."""
    only_second = [
        r for r in report.arm_results(_results(GNS), "table_2") if r.spec.experiment == 2
    ]
    rows = report.table_rows(only_second, paper_tables()[2])
    paper = paper_tables()[2].experiments
    assert rows[0]["experiment"] == 2
    assert (rows[0]["paper_gn1"], rows[0]["paper_tries"]) == (paper[1].gn1, paper[1].tries)
