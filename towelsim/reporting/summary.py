"""``summary.md`` / ``summary.json`` of a reproduction: all tables against the paper's."""

from __future__ import annotations

from pathlib import Path

from towelsim.reporting import report
from towelsim.reporting.mesh import console_line, heading_lines, mesh_record
from towelsim.reporting.stats import Interval, unpaired_difference, wilson
from towelsim.reporting.tally import (
    failure_counts,
    gn_counts,
    replan_counts,
    replans_text,
    timings,
    total,
    warning_counts,
    warning_tries,
    warnings_line,
    warnings_text,
)
from towelsim.runs.run_info import now

UNTIL_EMPTY_TABLES = (1, 2, 3, 4)


def summary_data(cfg, outcome, arms: dict[str, int], papers: dict, meta: dict, figures) -> dict:
    """Everything ``summary.md`` says, as JSON-ready data."""
    tables = [_table_entry(outcome.results, arm, n, papers[n]) for arm, n in arms.items()]
    records = [r for res in outcome.results.values() for r in res.records]
    data = {
        "run": {
            **meta,
            "finished_utc": now(),
            "session_wall_s": round(outcome.wall_s, 1),
            "experiment_wall_s": round(sum(r.wall_s for r in outcome.results.values()), 1),
            "resumed_tries": outcome.resumed_tries,
            "dropped_log_lines": outcome.dropped_log_lines,
        },
        "mesh": mesh_record(cfg.physics),
        "tables": tables,
        "failures": failure_counts(records),
        "replans": replan_counts(records),
        "mujoco_warnings": {**warning_counts(records), "tries_by_name": warning_tries(records)},
        "timings": timings(records),
        "errors": outcome.errors,
        "figures": list(figures),
    }
    data["overall"] = _overall(outcome.results, arms, papers)
    if {"table_5", "table_6"} <= set(arms):
        data["table_6_minus_5"] = _five_six(outcome.results, papers)
    data["headline"] = _headline(data)
    return data


def _table_entry(results, arm: str, number: int, paper) -> dict:
    mine = report.arm_results(results, arm)
    counts = total(gn_counts(r.records) for r in mine)
    return {
        "table": number,
        "setting": report.setting_text(mine[0].spec if mine else None, paper),
        "experiments": len(mine),
        "gn": counts.as_tuple(),
        "tries": counts.tries,
        "success": wilson(counts.gn1, counts.tries).to_dict(),
        "refills": sum(r.refills for r in mine),
        "paper_gn": paper.total.as_tuple(),
        "paper_tries": paper.total.tries,
        "paper_success": wilson(paper.total.gn1, paper.total.tries).to_dict(),
    }


def _overall(results, arms: dict[str, int], papers: dict) -> dict | None:
    chosen = [a for a, n in arms.items() if n in UNTIL_EMPTY_TABLES]
    if not chosen:
        return None
    sim = report.totals_of(results, chosen)
    paper = total(papers[arms[a]].total for a in chosen)
    diff = unpaired_difference(paper.gn1, paper.tries, sim.gn1, sim.tries)
    return {
        "tables": [arms[a] for a in chosen],
        "successes": sim.gn1,
        "tries": sim.tries,
        "success": wilson(sim.gn1, sim.tries).to_dict(),
        "paper_successes": paper.gn1,
        "paper_tries": paper.tries,
        "paper_success": wilson(paper.gn1, paper.tries).to_dict(),
        "towelsim_minus_paper": diff.to_dict(),
    }


def _five_six(results, papers: dict) -> dict:
    sim = report.paired_comparison(
        report.arm_results(results, "table_5"), report.arm_results(results, "table_6")
    )
    unpaired, paired = report.paper_comparison(papers[5], papers[6])
    return {
        "towelsim_paired_by_pile": sim.to_dict(),
        "paper_unpaired": unpaired.to_dict(),
        "paper_paired_by_setting": paired.to_dict(),
    }


def _headline(data: dict) -> str:
    overall = data.get("overall")
    if not overall:
        parts = [f"Table {t['table']}: {t['tries']} tries" for t in data["tables"]]
        return "; ".join(parts)
    sim = _back(overall["success"])
    paper = _back(overall["paper_success"])
    return (
        f"Tables {', '.join(map(str, overall['tables']))}: {overall['successes']}/"
        f"{overall['tries']} = {sim.percent()} (paper {overall['paper_successes']}/"
        f"{overall['paper_tries']} = {paper.percent()})"
    )


def console_lines(data: dict, log: Path | None = None) -> list[str]:
    """What the end of ``towelsim reproduce`` prints: every table's GN counts and success
    beside the paper's, the Tables 1–4 headline, Table 6 minus Table 5, and how many tries
    raised which MuJoCo warning, whose text is in ``log`` (the run's log file, if any)."""
    lines = []
    for t in data["tables"]:
        gn = "/".join(str(g) for g in t["gn"])
        paper_gn = "/".join(str(g) for g in t["paper_gn"])
        ours = _back(t["success"]).percent() if t["tries"] else "– (no tries)"
        lines.append(
            f"Table {t['table']}: GN 0/1/2 = {gn} in {t['tries']} tries, success {ours}; "
            f"paper {paper_gn} in {t['paper_tries']}, {_back(t['paper_success']).percent()}"
        )
    if data.get("overall"):
        lines.append(data["headline"])
    five_six = data.get("table_6_minus_5")
    if five_six:
        lines.append(
            "Table 6 minus Table 5: towelsim "
            f"{_back(five_six['towelsim_paired_by_pile']).points()} (paired by pile); paper "
            f"{_back(five_six['paper_unpaired']).points()}"
        )
    lines.append(warnings_line(data["mujoco_warnings"], log))
    mesh = console_line(data.get("mesh"))
    return lines + ([mesh] if mesh else [])


def _back(d: dict) -> Interval:
    nan = float("nan")
    return Interval(*(nan if d[k] is None else d[k] for k in ("estimate", "low", "high")))


def summary_markdown(data: dict) -> str:
    """The summary as Markdown."""
    lines = ["# towelsim reproduction of Wang et al. (Sensors 2019), Tables 1–6", ""]
    lines += heading_lines(data.get("mesh"))
    lines += _run_lines(data["run"]) + [""]
    lines += ["## Success rates (GN = 1), Wilson 95 % intervals", ""]
    lines += [
        "| Table | setting | experiments | GN = 0/1/2 | tries | towelsim | refills "
        "| paper GN = 0/1/2 | paper tries | paper |",
        "|" + "---|" * 10,
    ]
    for t in data["tables"]:
        lines.append(
            f"| [{t['table']}](table_{t['table']}.md) | {t['setting']} | {t['experiments']} "
            f"| {'/'.join(map(str, t['gn']))} | {t['tries']} | {_back(t['success']).percent()} "
            f"| {t['refills']} | {'/'.join(map(str, t['paper_gn']))} | {t['paper_tries']} "
            f"| {_back(t['paper_success']).percent()} |"
        )
    lines += [""] + _overall_lines(data) + _five_six_lines(data)
    lines += ["## Failure classes and speed", ""]
    lines.append(f"* failure classes: {report.classes_text(data['failures'])}")
    lines.append(f"* {replans_text(data['replans'])}")
    lines.append(f"* {warnings_text(data['mujoco_warnings'])}")
    lines += _timing_lines(data)
    if data["errors"]:
        lines += ["", "## Experiments that failed", ""]
        lines += [f"* `{k}`: {v}" for k, v in data["errors"].items()]
    if data["figures"]:
        lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in data["figures"]]
    return "\n".join(lines).rstrip() + "\n"


def _run_lines(run: dict) -> list[str]:
    versions = ", ".join(f"{k} {v}" for k, v in run.get("versions", {}).items())
    physics = run.get("config", {}).get("physics")
    # runs made before the grasp models were named were all friction-only contact
    grasp_model = run.get("config", {}).get("grasp_model", "contact")
    partial = run.get("report_only")
    label = run.get("report_label", "partial report")
    lines = [f"* **{label}:** {partial}"] if partial else []
    ended = "report written" if partial else "finished"
    if partial:
        wall = f"* wall time: {run['experiment_wall_s']} s summed over the finished experiments"
    else:
        wall = (
            f"* wall time: {run['session_wall_s']} s this session; {run['experiment_wall_s']} "
            f"s summed over experiments (all workers, all sessions); {run['resumed_tries']} "
            "tries read back from an earlier session"
        )
    return lines + [
        f"* command: `{run.get('command', '')}`",
        f"* started {run.get('started_utc')}, {ended} {run.get('finished_utc')}",
        f"* git revision: `{run.get('git_revision')}`; physics preset: `{physics}`; "
        f"grasp model: `{grasp_model}`",
        f"* machine: {run.get('machine')}; {versions}",
        wall,
        *_merged_lines(run.get("merged_from", [])),
    ]


def _merged_lines(sources: list[dict]) -> list[str]:
    """Where the experiments copied by ``--merge-from`` were run, and by which code."""
    return [
        f"* merged from `{s['source']}` ({', '.join(s['experiments'])}): command "
        f"`{s.get('command')}`, started {s.get('started_utc')}, git revision "
        f"`{s.get('git_revision')}`, machine: {s.get('machine')}"
        for s in sources
    ]


def _overall_lines(data: dict) -> list[str]:
    o = data.get("overall")
    if not o:
        return []
    return [
        f"**Tables {', '.join(map(str, o['tables']))} together:** towelsim {o['successes']}/"
        f"{o['tries']} = {_back(o['success']).percent()}; the paper {o['paper_successes']}/"
        f"{o['paper_tries']} = {_back(o['paper_success']).percent()}; towelsim minus paper "
        f"{_back(o['towelsim_minus_paper']).points()} (unpaired).",
        "",
    ]


def _five_six_lines(data: dict) -> list[str]:
    d = data.get("table_6_minus_5")
    if not d:
        return []
    return [
        "**Table 6 (convex wrinkle) minus Table 5 (highest point):** towelsim "
        f"{_back(d['towelsim_paired_by_pile']).points()} (same piles, paired by pile, "
        f"t interval over piles); the paper {_back(d['paper_unpaired']).points()} from its "
        f"totals (unpaired), {_back(d['paper_paired_by_setting']).points()} paired by setting.",
        "",
    ]


def _timing_lines(data: dict) -> list[str]:
    t = data["timings"]
    if not t:
        return ["* no try was made"]
    per_try = [
        f"* wall time per try: median {t['median_try_wall_s']} s, mean {t['mean_try_wall_s']} s",
        f"* planner latency: median {t['median_plan_ms']} ms",
    ]
    if data["run"].get("report_only"):  # nothing ran: no rate to give
        return per_try
    wall = data["run"]["session_wall_s"]
    fresh = t["tries"] - data["run"]["resumed_tries"]
    rate = 60.0 * fresh / wall if wall > 0 else float("nan")
    failed = len(data.get("errors") or {})
    caveat = (
        f"; the wall time includes {failed} failed experiment(s), whose tries are not counted"
        if failed
        else ""
    )
    return [
        f"* {fresh} tries made in {wall} s this session: {rate:.1f} tries/minute "
        f"(all workers){caveat}",
        *per_try,
    ]
