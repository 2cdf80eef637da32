"""``towelsim bench smoke``: the CI smoke benchmark — ``towelsim reproduce --table all --quick``.

Runs the quick reproduction (one small pile per table) into ``--out`` and prints its
figures: tries per minute, wall time per try and per phase, planner latency, success rate
per table. Functional failure (an experiment that raised, a table or figure not written)
gives exit status 1; speeds are printed, never asserted.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

PHASES = ("pre_grasp", "descend", "close", "lift", "carry_out", "hold", "carry", "resettle")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from towelsim import presets
    from towelsim.runs.executors import default_workers

    parser.add_argument("--out", type=Path, default=Path("out/bench-smoke"))
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument("--physics", choices=presets.names(), default=presets.DEFAULT_PRESET)
    parser.add_argument("--seed", type=int, default=0)


def run(args: argparse.Namespace) -> int:
    import json

    from towelsim.cli import main

    run_json = args.out / "run.json"
    if run_json.exists():  # an earlier smoke run: time a fresh one; never another run
        import shutil

        from towelsim.errors import ConfigError

        if "--quick" not in json.loads(run_json.read_text()).get("command", ""):
            raise ConfigError(f"{args.out} holds a run that is not a smoke run; choose --out")
        print(f"# replacing the earlier smoke run in {args.out}")
        shutil.rmtree(args.out)
    argv = ["reproduce", "--table", "all", "--quick", "--out", str(args.out)]
    argv += ["--workers", str(args.workers), "--physics", args.physics, "--seed", str(args.seed)]
    code = main(argv + ["--quiet"])
    missing = expected_outputs_missing(args.out)
    if not (args.out / "summary.json").exists():
        print(f"# bench smoke: FAILED, no summary (reproduce exit status {code})")
        return 1
    summary = json.loads((args.out / "summary.json").read_text())
    records = read_tries(args.out)
    print_figures(summary, records, args.workers)
    if code != 0 or missing:
        print(f"# bench smoke: FAILED (exit status {code}; missing: {missing or 'none'})")
        return 1
    print("# bench smoke: ok")
    return 0


def expected_outputs_missing(out: Path) -> list[str]:
    names = [f"table_{n}.{ext}" for n in range(1, 7) for ext in ("md", "csv")]
    names += ["summary.md", "summary.json", "tries.jsonl", "gn_distribution.png"]
    names += ["success_per_experiment.png"]
    return [n for n in names if not (out / n).is_file() or (out / n).stat().st_size == 0]


def read_tries(run_dir: Path) -> list[dict]:
    """The run's tries (``towelsim.runs.runfiles.read_tries``: the log plain or packed)."""
    from towelsim.runs import runfiles

    return runfiles.read_tries(run_dir)


def print_figures(summary: dict, records: list[dict], workers: int) -> None:
    run, t = summary["run"], summary["timings"]
    wall = run["session_wall_s"]
    print(f"# towelsim bench smoke: {run['command']}")
    print(f"# {run['machine']}; git {run['git_revision']}; {workers} worker(s)")
    rate = 60.0 * len(records) / wall if wall > 0 else float("nan")
    print(f"tries: {len(records)} in {wall:.0f} s wall -> {rate:.1f} tries/minute")
    if t:
        print(
            f"per try: median {t['median_try_wall_s']} s, mean {t['mean_try_wall_s']} s; "
            f"planner latency median {t['median_plan_ms']} ms"
        )
    phases = [_median(r["phase_wall_s"].get(p) for r in records) for p in PHASES]
    print(
        "phase medians (s): " + ", ".join(f"{p} {v}" for p, v in zip(PHASES, phases, strict=True))
    )
    for table in summary["tables"]:
        s = table["success"]
        text = "–" if s["estimate"] is None else f"{100 * s['estimate']:.0f}%"
        gn = "/".join(map(str, table["gn"]))
        print(f"table {table['table']}: {table['tries']} tries, GN 0/1/2 = {gn}, success {text}")
    print(f"failures: {summary['failures']}")


def _median(values) -> str:
    values = [v for v in values if v is not None]
    return f"{statistics.median(values):.2f}" if values else "-"
