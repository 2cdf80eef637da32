"""``towelsim compare``: planners against each other on the same piles (Table 5/6 protocol).

Every planner gets ``--tries`` tries, made in piles of ``--tries-per-pile`` (20, as in
Tables 5–6; refilled when a pile empties). Pile *j* is the same seeded pile, with the same
camera noise, for every planner, so each difference is paired by pile. Writes
``compare.md``, ``compare.json`` and ``tries.jsonl`` into ``--out``; resumable like
``towelsim reproduce``, and like it, ``--report`` runs nothing and writes the comparison of
the piles finished so far (a long comparison, while it runs or after it stopped), and
``--stop-after`` ends it at a time limit with exit status 3, as there. MuJoCo's warning
text goes to ``towelsim.log`` in ``--out``, as there.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from towelsim import presets
    from towelsim.commands import add_generator, add_grasp_model, add_stop_after
    from towelsim.runs.executors import EXECUTORS, default_workers
    from towelsim.sim.layouts import LAYOUTS
    from towelsim.sim.towels import TOWEL_KINDS

    parser.add_argument(
        "--planners",
        default="highest_point,convex_wrinkle",
        help="comma-separated registered planners (towelsim.planners.names())",
    )
    parser.add_argument("--tries", type=int, default=100, help="tries per planner")
    parser.add_argument("--tries-per-pile", type=int, default=20)
    parser.add_argument("--towels", type=int, default=20, help="towels per pile")
    parser.add_argument("--scene", choices=sorted(LAYOUTS), default="table")
    parser.add_argument("--towel", choices=sorted(TOWEL_KINDS), default="square_towel")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument("--executor", choices=EXECUTORS, default="process")
    parser.add_argument("--physics", choices=presets.names(), default=presets.DEFAULT_PRESET)
    add_grasp_model(parser)
    add_generator(parser)
    parser.add_argument("--out", type=Path, default=Path("out/compare"))
    parser.add_argument("--quiet", action="store_true")
    parser.add_argument(
        "--report",
        action="store_true",
        help="run nothing: write the comparison of the piles already finished in --out",
    )
    add_stop_after(parser)


def run(args: argparse.Namespace) -> int:
    from towelsim.commands import STOPPED, deadline, stop_text, writable_dir
    from towelsim.paper.protocols import compare_specs
    from towelsim.runs.campaign import run_campaign
    from towelsim.runs.run_info import run_metadata

    cfg = config_from_args(args)
    specs = compare_specs(cfg)
    writable_dir(args.out)
    log = getattr(args, "_log_file", None)  # the run's log file (towelsim.cli.main)
    if args.report:
        return _report_only(cfg, specs, args.out, log=log)
    meta = {**run_metadata(getattr(args, "_argv", None)), "config": dataclasses.asdict(cfg)}
    outcome = run_campaign(
        "compare",
        specs,
        args.out,
        meta,
        args.workers,
        args.executor,
        not args.quiet,
        deadline(args.stop_after),
    )
    if outcome.stopped:
        _report_only(cfg, specs, args.out, stop_text(args.stop_after), log)
        return STOPPED
    _print(write_outputs(cfg, specs, outcome, args.out, meta), log)
    print(f"summary: {args.out / 'compare.md'}")
    return 1 if outcome.errors else 0


def _print(data: dict, log: Path | None = None) -> None:
    """Each planner's success, the paired differences, and the tries that raised MuJoCo
    warnings (with the log file ``log`` that holds their text, if it was written)."""
    from towelsim.logs import written_log
    from towelsim.reporting.mesh import console_line
    from towelsim.reporting.tally import warnings_line

    for row in data["planners"]:
        print(f"{row['planner']}: {row['successes']}/{row['tries']} = {row['success_text']}")
    for pair in data["differences"]:
        print(f"{pair['b']} - {pair['a']}: {pair['paired_text']}")
    print(warnings_line(data["mujoco_warnings"], written_log(log)))
    mesh = console_line(data.get("mesh"))
    if mesh:
        print(mesh)


def config_from_args(args: argparse.Namespace):
    from towelsim.paper.protocols import CompareConfig

    return CompareConfig(
        planners=tuple(p.strip() for p in args.planners.split(",") if p.strip()),
        tries=args.tries,
        tries_per_pile=args.tries_per_pile,
        towels=args.towels,
        scene=args.scene,
        towel=args.towel,
        seed=args.seed,
        physics=args.physics,
        grasp_model=args.grasp_model,
        generator=args.generator,
    )


def _report_only(
    cfg, specs, out: Path, stopped_by: str | None = None, log: Path | None = None
) -> int:
    """``--report``: the comparison of the experiments finished so far; nothing runs."""
    from towelsim.runs.campaign import read_for_report

    outcome, meta = read_for_report("compare", specs, out, stopped_by)
    _print(write_outputs(cfg, specs, outcome, out, meta), log)
    print(f"{meta['report_only']} -> {out}")
    return 0


def write_outputs(cfg, specs, outcome, out: Path, meta: dict) -> dict:
    """``compare.json``, ``compare.md``, ``compare.png`` and ``gallery.png``; returns the
    comparison as data."""
    from towelsim.reporting import figures
    from towelsim.reporting.report import write_text
    from towelsim.runs.run_info import now

    data = comparison(cfg, outcome.results)
    stamp = "report_utc" if meta.get("report_only") else "finished_utc"
    data["run"] = {**meta, stamp: now(), "session_wall_s": round(outcome.wall_s, 1)}
    data["errors"] = outcome.errors
    data["not_finished"] = [s.key for s in specs if s.key not in outcome.results]
    if any(r["tries"] for r in data["planners"]):
        data["figure"] = figures.comparison(data, out / "compare.png").name
    entries = [  # in the order of the specs: pile 1 of every planner first
        {**g, "label": f"{s.planner}, pile {s.experiment}", "group": s.planner}
        for s in specs
        if s.key in outcome.results
        for g in outcome.results[s.key].gallery
    ]
    gallery = figures.gallery(entries, out, out / "gallery.png", per_outcome=4)
    data["gallery"] = gallery.name if gallery is not None else None
    write_text(out / "compare.json", json.dumps(data, indent=1) + "\n")
    write_text(out / "compare.md", markdown(data))
    return data


def comparison(cfg, results) -> dict:
    """Each planner's rate and GN shares; every pairwise difference, paired by pile; the
    MuJoCo warnings of all the tries."""
    from towelsim.reporting import report
    from towelsim.reporting.mesh import mesh_record
    from towelsim.reporting.stats import unpaired_difference, wilson
    from towelsim.reporting.tally import (
        failure_counts,
        gn_counts,
        replan_counts,
        timings,
        total,
        warning_counts,
        warning_tries,
    )

    rows, every = [], []
    for planner in cfg.planners:
        mine = report.arm_results(results, planner)
        records = [r for res in mine for r in res.records]
        every += records
        counts = total(gn_counts(res.records) for res in mine)
        ci = wilson(counts.gn1, counts.tries)
        shares = [round(c / counts.tries, 4) if counts.tries else None for c in counts.as_tuple()]
        rows.append(
            {
                "planner": planner,
                "piles": len(mine),
                "tries": counts.tries,
                "successes": counts.gn1,
                "gn": counts.as_tuple(),
                "gn_shares": shares,
                "success": ci.to_dict(),
                "success_text": ci.percent(),
                "refills": sum(res.refills for res in mine),
                "failures": failure_counts(records),
                "replans": replan_counts(records),
                "mujoco_warnings": warning_counts(records),
                "timings": timings(records),
            }
        )
    pairs = []
    for a, b in itertools.combinations(rows, 2):
        ra, rb = (report.arm_results(results, r["planner"]) for r in (a, b))
        paired = report.paired_comparison(ra, rb)
        unpaired = unpaired_difference(a["successes"], a["tries"], b["successes"], b["tries"])
        pairs.append(
            {
                "a": a["planner"],
                "b": b["planner"],
                "paired_by_pile": paired.to_dict(),
                "paired_text": paired.points(),
                "unpaired": unpaired.to_dict(),
                "unpaired_text": unpaired.points(),
                "excludes_zero": paired.excludes_zero(),
            }
        )
    warnings = {**warning_counts(every), "tries_by_name": warning_tries(every)}
    return {
        "config": dataclasses.asdict(cfg),
        "mesh": mesh_record(cfg.physics),
        "planners": rows,
        "differences": pairs,
        "mujoco_warnings": warnings,
    }


def markdown(data: dict) -> str:
    from towelsim.reporting.mesh import heading_lines
    from towelsim.reporting.tally import replans_text, warnings_text

    cfg, run = data["config"], data["run"]
    lines = [f"# Planner comparison: {', '.join(cfg['planners'])}", ""]
    lines += heading_lines(data.get("mesh"))
    if run.get("report_only"):
        lines += [f"**{run.get('report_label', 'partial report')}:** {run['report_only']}.", ""]
    lines += [
        f"* protocol: {cfg['tries']} tries per planner in piles of {cfg['tries_per_pile']} "
        f"tries ({cfg['towels']} {cfg['towel']} towels on the {cfg['scene']}, refilled when "
        "empty); the same seeded piles and camera noise for every planner",
        f"* command: `{run['command']}`",
        f"* started {run['started_utc']}, "
        + (
            f"this report written {run['report_utc']}"
            if run.get("report_only")
            else f"finished {run['finished_utc']}; {run['session_wall_s']} s this session"
        ),
        f"* git revision `{run['git_revision']}`; physics preset `{cfg['physics']}`; "
        f"machine: {run['machine']}",
        "",
        "| planner | piles | tries | GN = 0 | GN = 1 | GN = 2 | success [95% CI] | refills |",
        "|" + "---|" * 8,
    ]
    for r in data["planners"]:
        shares = [f"{100 * s:.1f}%" if s is not None else "–" for s in r["gn_shares"]]
        lines.append(
            f"| {r['planner']} | {r['piles']} | {r['tries']} | {' | '.join(shares)} "
            f"| {r['success_text']} | {r['refills']} |"
        )
    lines += ["", "| B minus A | paired by pile [95% CI] | unpaired (Newcombe) |", "|---|---|---|"]
    for p in data["differences"]:
        lines.append(f"| {p['b']} − {p['a']} | {p['paired_text']} | {p['unpaired_text']} |")
    lines += ["", "Failure classes:", ""]
    lines += [f"* {r['planner']}: {r['failures']}" for r in data["planners"]]
    lines += ["", "Replanning around unreachable grasps:", ""]
    lines += [f"* {r['planner']}: {replans_text(r['replans'])}" for r in data["planners"]]
    lines += ["", "MuJoCo warnings:", ""]
    lines += [f"* {r['planner']}: {warnings_text(r['mujoco_warnings'])}" for r in data["planners"]]
    if data["errors"]:
        lines += ["", "Experiments that failed:", ""]
        lines += [f"* `{k}`: {v}" for k, v in data["errors"].items()]
    for name in (data.get("figure"), data.get("gallery")):
        if name:
            lines += ["", f"![{name}]({name})"]
    missing = [k for k in data.get("not_finished", []) if k not in data["errors"]]
    if missing:
        shown = ", ".join(f"`{k}`" for k in missing[:12]) + (", …" if len(missing) > 12 else "")
        lines += ["", f"Not finished ({len(missing)} experiments): {shown}"]
    return "\n".join(lines) + "\n"
