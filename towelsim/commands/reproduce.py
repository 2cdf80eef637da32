"""``towelsim reproduce``: the paper's Tables 1–6 from one command, resumable.

Runs the protocols of ``towelsim.paper.protocols`` (defaults: the paper's; ``--quick``:
small piles and few tries, the CI smoke run) and writes into ``--out``: ``tries.jsonl``
(one line per try as it happens), ``table_N.md`` / ``table_N.csv`` beside the paper's
numbers, ``summary.md`` / ``summary.json``, and the figures ``gn_distribution.png``,
``success_per_experiment.png`` and ``gallery.png``; MuJoCo's warning text goes to
``towelsim.log`` there (appended), and the summary counts the tries that raised each
warning. Interrupted and restarted with the same arguments and ``--out``, it resumes where
it stopped; with ``--report`` added it runs nothing and writes the outputs of the
experiments finished so far. Exit status 1 if an experiment failed (its error is in
``summary.md``), 2 for bad arguments, 3 when ``--stop-after`` stopped it (the outputs are
then a partial report; the same command resumes).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from towelsim import presets
    from towelsim.commands import add_generator, add_grasp_model, add_stop_after
    from towelsim.runs.executors import EXECUTORS, default_workers

    parser.add_argument("--table", default="all", help="1..6, a comma list, or all (default)")
    parser.add_argument("--experiments", type=int, default=None, help="per table (paper: 10/5)")
    parser.add_argument("--towels", type=int, default=None, help="towels per pile (paper: 20)")
    parser.add_argument("--tries", type=int, default=None, help="tries per pile, Tables 5-6 (20)")
    parser.add_argument(
        "--max-tries", type=int, default=None, help="try cap per pile, Tables 1-4 (3 per towel)"
    )
    parser.add_argument("--seed", type=int, default=0, help="every pile's seeds derive from it")
    parser.add_argument(
        "--workers",
        type=int,
        default=default_workers(),
        help="experiments run in parallel (default: the cores available)",
    )
    parser.add_argument("--executor", choices=EXECUTORS, default="process")
    parser.add_argument(
        "--physics",
        choices=presets.names(),
        default=presets.DEFAULT_PRESET,
        help=f"physics preset (default {presets.DEFAULT_PRESET})",
    )
    add_grasp_model(parser)
    add_generator(parser)
    parser.add_argument(
        "--out", type=Path, default=Path("out/reproduce"), help="run directory (resumable)"
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="smoke run: 1 experiment per table, 2-towel piles, at most 4 tries (Tables 1-4) "
        "and 3 tries (5-6); a few minutes",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.add_argument(
        "--report",
        action="store_true",
        help="run nothing: write the tables, figures and summary from the experiments "
        "already finished in --out (a long run, while it runs or after it stopped)",
    )
    parser.add_argument(
        "--merge-from",
        metavar="DIR",
        type=Path,
        action="append",
        default=[],
        help="first copy into --out the experiments of the run in DIR that belong to this "
        "run (same specs and physics settings; repeatable), e.g. Tables 5-6 run elsewhere",
    )
    add_stop_after(parser)


def parse_tables(text: str) -> tuple[int, ...]:
    from towelsim.errors import ConfigError
    from towelsim.paper.protocols import TABLES

    if text == "all":
        return TABLES
    try:
        return tuple(sorted({int(t) for t in text.split(",")}))
    except ValueError:
        raise ConfigError(f"--table takes 1..6, a comma list or all, not {text!r}") from None


def config_from_args(args: argparse.Namespace):
    from towelsim.paper.protocols import QUICK, ReproduceConfig

    values = dict(QUICK) if args.quick else {}
    for name in ("experiments", "towels", "tries", "max_tries"):
        if getattr(args, name) is not None:
            values[name] = getattr(args, name)
    return ReproduceConfig(
        tables=parse_tables(args.table),
        seed=args.seed,
        physics=args.physics,
        grasp_model=args.grasp_model,
        generator=args.generator,
        **values,
    )


def run(args: argparse.Namespace) -> int:
    from towelsim.commands import STOPPED, deadline, stop_text, writable_dir
    from towelsim.paper.protocols import table_specs
    from towelsim.runs.campaign import run_campaign
    from towelsim.runs.merge import merged_from
    from towelsim.runs.run_info import run_metadata

    cfg = config_from_args(args)
    specs = table_specs(cfg)
    writable_dir(args.out)
    meta = run_metadata(getattr(args, "_argv", None))
    meta["config"] = dataclasses.asdict(cfg)
    if args.merge_from:
        _merge(specs, args.out, meta, args.merge_from)
    elif merged_from(args.out):  # a merged run resumed: its summary names the sources
        meta["merged_from"] = merged_from(args.out)
    log = getattr(args, "_log_file", None)  # the run's log file (towelsim.cli.main)
    if args.report:
        return _report_only(cfg, specs, args.out, log=log)
    outcome = run_campaign(
        "reproduce",
        specs,
        args.out,
        meta,
        workers=args.workers,
        executor=args.executor,
        progress=not args.quiet,
        deadline=deadline(args.stop_after),
    )
    for key, error in outcome.errors.items():
        print(f"experiment {key} failed: {error}")
    if outcome.stopped:
        _report_only(cfg, specs, args.out, stop_text(args.stop_after), log)
        return STOPPED
    _print(write_outputs(cfg, specs, outcome, args.out, meta), args.out, log=log)
    return 1 if outcome.errors else 0


def _merge(specs, out: Path, meta: dict, sources: list[Path]) -> None:
    from towelsim.runs.campaign import identity
    from towelsim.runs.merge import merge_runs, merged_from

    report = merge_runs(out, identity("reproduce", specs), meta, sources)
    print(f"merged into {out}: {report.text()}")
    meta["merged_from"] = merged_from(out)


def _report_only(
    cfg, specs, out: Path, stopped_by: str | None = None, log: Path | None = None
) -> int:
    """``--report``: the outputs of the experiments finished so far; nothing runs."""
    from towelsim.runs.campaign import read_for_report

    outcome, meta = read_for_report("reproduce", specs, out, stopped_by)
    summary = write_outputs(cfg, specs, outcome, out, meta)
    _print(summary, out, meta["report_only"], log)
    return 0


def _print(summary: dict, out: Path, note: str = "", log: Path | None = None) -> None:
    """The tables' GN counts beside the paper's, the tries that raised MuJoCo warnings
    (and the log file ``log`` with their text, if it was written), where the summary is."""
    from towelsim.logs import written_log
    from towelsim.reporting.summary import console_lines

    for line in console_lines(summary, written_log(log)):
        print(line)
    if note:
        print(note)
    print(f"summary: {out / 'summary.md'}")


def write_outputs(cfg, specs, outcome, out: Path, meta: dict) -> dict:
    """Tables, figures and the summary; returns the summary as data."""
    from towelsim.paper.tables import paper_tables
    from towelsim.reporting import report

    papers = paper_tables()
    arms = {f"table_{n}": n for n in cfg.tables}
    for arm, number in arms.items():
        results = report.arm_results(outcome.results, arm)
        missing = [s.key for s in specs if s.arm == arm and s.key not in outcome.results]
        notes = report.table_notes(results, missing)
        if number == 6 and "table_5" in arms:
            notes.append(_paired_note(outcome.results))
        rows = report.table_rows(results, papers[number])
        report.write_text(out / f"table_{number}.csv", report.table_csv(rows))
        md = report.table_markdown(number, results, papers[number], notes)
        report.write_text(out / f"table_{number}.md", md)
    figures = report.write_figures(outcome.results, papers, arms, out)
    from towelsim.reporting.summary import summary_data, summary_markdown

    data = summary_data(cfg, outcome, arms, papers, meta, figures)
    report.write_text(out / "summary.json", json.dumps(data, indent=1) + "\n")
    report.write_text(out / "summary.md", summary_markdown(data))
    return data


def _paired_note(results) -> str:
    from towelsim.reporting import report

    diff = report.paired_comparison(
        report.arm_results(results, "table_5"), report.arm_results(results, "table_6")
    )
    return f"Table 6 minus Table 5 (same piles, paired by pile): {diff.points()}"
