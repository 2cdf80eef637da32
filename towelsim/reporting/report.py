"""Writing a reproduction's results beside the paper's: tables, summary, figures.

``table_N.csv`` / ``table_N.md`` have the paper's columns (Experiment No., GN = 0, 1, 2,
GN = 0,1,2 = tries, success_rate) with a total row, the Wilson 95 % interval of every
success rate, the paper's numbers in the same rows, refills and why each experiment
stopped. ``summary.md`` puts all tables together: the overall rate of Tables 1–4 against
the paper's 692/868, the paired comparison of Tables 5 and 6, failure classes, timings and
how the run was made (command, date, git revision, machine, wall time, physics preset).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from towelsim.reporting import figures
from towelsim.reporting.stats import Interval, paired_difference, unpaired_difference, wilson
from towelsim.reporting.tally import (
    GNCounts,
    failure_counts,
    gn_counts,
    replan_counts,
    replans_text,
    total,
    warning_counts,
    warnings_text,
)
from towelsim.runs.experiment import ExperimentResult

CSV_FIELDS = (
    "experiment",
    "gn0",
    "gn1",
    "gn2",
    "tries",
    "success_rate",
    "ci_low",
    "ci_high",
    "refills",
    "stopped",
    "paper_gn0",
    "paper_gn1",
    "paper_gn2",
    "paper_tries",
    "paper_success_rate",
)


def arm_results(results: dict[str, ExperimentResult], arm: str) -> list[ExperimentResult]:
    """The results of one arm, by experiment number."""
    mine = [r for r in results.values() if r.spec.arm == arm]
    return sorted(mine, key=lambda r: r.spec.experiment)


def rate(counts: GNCounts) -> Interval:
    return wilson(counts.gn1, counts.tries)


# -- one table ------------------------------------------------------------------------------
def table_rows(results: list[ExperimentResult], paper) -> list[dict]:
    """One row per experiment (and a ``total`` row); paper columns where the paper has one."""
    rows = []
    papers = list(paper.experiments) if paper is not None else []
    for result in results:  # the paper's row by experiment number (some may have failed)
        paper_row = _at(papers, result.spec.experiment - 1)
        rows.append(_row(result.spec.experiment, gn_counts(result.records), result, paper_row))
    sim_total = total(gn_counts(r.records) for r in results)
    paper_total = paper.total if paper is not None else None
    rows.append(
        _row("total", sim_total, None, paper_total, refills=sum(r.refills for r in results))
    )
    return rows


def _at(items, k):
    return items[k] if k < len(items) else None


def _row(label, counts: GNCounts, result, paper: GNCounts | None, refills=None) -> dict:
    ci = rate(counts)
    row = {
        "experiment": label,
        "gn0": counts.gn0,
        "gn1": counts.gn1,
        "gn2": counts.gn2,
        "tries": counts.tries,
        "success_rate": _round(ci.estimate),
        "ci_low": _round(ci.low),
        "ci_high": _round(ci.high),
        "refills": result.refills if result is not None else refills,
        "stopped": result.stopped if result is not None else "",
    }
    for name, value in zip(("gn0", "gn1", "gn2"), paper.as_tuple() if paper else (), strict=False):
        row[f"paper_{name}"] = value
    if paper is not None:
        row["paper_tries"] = paper.tries
        row["paper_success_rate"] = _round(paper.success_rate)
    return row


def _round(value: float) -> float:
    return round(value, 4) if value == value else value


def table_csv(rows: list[dict]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, CSV_FIELDS, restval="", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


def table_markdown(number: int, results: list[ExperimentResult], paper, notes: list[str]) -> str:
    """The paper's table layout, towelsim's counts first and the paper's beside them."""
    spec = results[0].spec if results else None
    lines = [f"# Table {number}: {setting_text(spec, paper)}", ""]
    if spec is not None:
        from towelsim.reporting.mesh import heading_lines, mesh_record

        lines += heading_lines(mesh_record(spec.physics))
        lines += [_protocol_line(spec), ""]
    header = (
        "| Experiment No. | GN = 0 | GN = 1 | GN = 2 | GN = 0,1,2 | success_rate [95% CI] "
        "| refills | stopped | paper GN = 0/1/2 | paper tries | paper success_rate |"
    )
    lines += [header, "|" + "---|" * 11]
    for row in table_rows(results, paper):
        lines.append(_markdown_row(row))
    lines += [""] + [f"* {n}" for n in notes]
    if results:
        records = [r for res in results for r in res.records]
        lines.append(f"* failure classes: {classes_text(failure_counts(records))}")
        lines.append(f"* {replans_text(replan_counts(records))}")
        lines.append(f"* {warnings_text(warning_counts(records))}")
    return "\n".join(lines).rstrip() + "\n"


def setting_text(spec, paper) -> str:
    if spec is None:
        return "no experiment finished"
    from towelsim.sim.layouts import LAYOUTS
    from towelsim.sim.towels import TOWEL_KINDS

    kind, layout = TOWEL_KINDS.get(spec.towel), LAYOUTS.get(spec.scene)
    towel = (kind.label if kind else "") or f"{spec.towel} towels"
    where = (layout.wording if layout else "") or f"in the {spec.scene} scene"
    return f"picking the {towel} {where} with {spec.planner}"


def _protocol_line(spec) -> str:
    if spec.protocol == "fixed_tries":
        what = f"{spec.tries} tries per pile of {spec.towels} towels, refilled when empty"
    else:
        what = f"piles of {spec.towels} towels picked until empty (at most {spec.tries} tries)"
    model = getattr(spec, "grasp_model", "pinch")
    return f"Protocol: {what}; physics preset `{spec.physics}`; grasp model `{model}`."


def _markdown_row(row: dict) -> str:
    ci = Interval(row["success_rate"], row["ci_low"], row["ci_high"])
    rate_text = ci.percent() if row["tries"] else "–"
    paper = "–"
    if "paper_tries" in row:
        paper = f"{row['paper_gn0']}/{row['paper_gn1']}/{row['paper_gn2']}"
    paper_rate = "–"
    if "paper_tries" in row:
        paper_rate = wilson(row["paper_gn1"], row["paper_tries"]).percent()
    cells = [
        row["experiment"],
        row["gn0"],
        row["gn1"],
        row["gn2"],
        row["tries"],
        rate_text,
        row["refills"],
        row["stopped"] or "",
        paper,
        row.get("paper_tries", "–"),
        paper_rate,
    ]
    bold = row["experiment"] == "total"
    return "| " + " | ".join(f"**{c}**" if bold and c != "" else str(c) for c in cells) + " |"


def classes_text(failures: dict[str, int]) -> str:
    return ", ".join(f"{k} {v}" for k, v in failures.items()) or "–"


def table_notes(results: list[ExperimentResult], missing: list[str]) -> list[str]:
    """Refills, caps and experiments that did not finish, said in words."""
    notes = []
    refilled = [r for r in results if r.refills]
    if refilled:
        which = ", ".join(f"{r.spec.experiment} ({r.refills}×)" for r in refilled)
        notes.append(
            f"the pile emptied before all tries were made and was refilled by dropping "
            f"the lifted towels again in experiment(s) {which}"
        )
    capped = [r.spec.experiment for r in results if r.stopped == "cap"]
    if capped:
        notes.append(f"experiment(s) {capped} reached the try cap before the pile was empty")
    unsettled = [r.spec.experiment for r in results if r.pile.get("settled") is False]
    if unsettled:
        notes.append(f"the initial pile of experiment(s) {unsettled} did not come to rest")
    if missing:
        notes.append(f"not finished (see summary.md): {', '.join(missing)}")
    return notes


# -- Tables 5 vs 6 -------------------------------------------------------------------------
def paired_comparison(a: list[ExperimentResult], b: list[ExperimentResult]) -> Interval:
    """Rate of ``b`` minus rate of ``a``, paired by experiment number (the same pile)."""
    by_a = {r.spec.experiment: gn_counts(r.records) for r in a}
    by_b = {r.spec.experiment: gn_counts(r.records) for r in b}
    common = sorted(set(by_a) & set(by_b))
    return paired_difference(
        [by_a[e].gn1 for e in common],
        [by_a[e].tries for e in common],
        [by_b[e].gn1 for e in common],
        [by_b[e].tries for e in common],
    )


def paper_comparison(a, b) -> tuple[Interval, Interval]:
    """The paper's Table 6 minus 5: unpaired (totals only) and paired by setting."""
    unpaired = unpaired_difference(a.total.gn1, a.total.tries, b.total.gn1, b.total.tries)
    paired = paired_difference(
        [c.gn1 for c in a.experiments],
        [c.tries for c in a.experiments],
        [c.gn1 for c in b.experiments],
        [c.tries for c in b.experiments],
    )
    return unpaired, paired


# -- figures ---------------------------------------------------------------------------------
def write_figures(results, papers: dict, arms: dict[str, int], run_dir: Path) -> list[str]:
    """GN distribution, success per experiment and the grasp gallery; file names."""
    run_dir = Path(run_dir)
    sim_gn, paper_gn, sim_rates, paper_rates = {}, {}, {}, {}
    for arm, number in arms.items():
        label = f"Table {number}"
        mine = arm_results(results, arm)
        counts = [gn_counts(r.records) for r in mine]
        sim_gn[label] = total(counts).as_tuple()
        sim_rates[label] = [(c.gn1, c.tries) for c in counts]
        if number in papers:
            paper_gn[label] = papers[number].total.as_tuple()
            paper_rates[label] = [(c.gn1, c.tries) for c in papers[number].experiments]
    written = [
        figures.gn_distribution(sim_gn, paper_gn, run_dir / "gn_distribution.png").name,
        figures.success_per_experiment(
            sim_rates, paper_rates, run_dir / "success_per_experiment.png"
        ).name,
    ]
    entries = [
        {**g, "label": f"Table {arms[r.spec.arm]} exp. {r.spec.experiment}", "group": r.spec.arm}
        for r in results.values()
        if r.spec.arm in arms
        for g in r.gallery
    ]
    per_outcome = max(3, len({e["group"] for e in entries}))  # every table shown
    path = figures.gallery(entries, run_dir, run_dir / "gallery.png", per_outcome)
    if path is not None:
        written.append(path.name)
    return written


def totals_of(results, arms) -> GNCounts:
    return total(gn_counts(r.records) for r in results.values() if r.spec.arm in arms)


def write_text(path: Path, text: str) -> None:
    from towelsim.runs.checkpoint import write_atomic

    write_atomic(Path(path), text)
