"""The ``towelsim`` command line.

Each subcommand lives in its own module with two functions, ``add_arguments(parser)`` and
``run(args) -> int``; this file only maps names to modules, imported lazily so that
``towelsim --help`` stays fast and a broken optional dependency only breaks its own command.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: subcommand name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "scene": ("towelsim.commands.scene", "build a scene, drop towels, settle, write images"),
    "plan": ("towelsim.commands.plan", "plan a grasp on a point cloud (PLY/PCD)"),
    "pick": ("towelsim.commands.pick", "drop a pile and run pick tries with a planner"),
    "reproduce": ("towelsim.commands.reproduce", "reproduce the paper's Tables 1-6 (resumable)"),
    "compare": ("towelsim.commands.compare", "paired comparison of planners, Table 5/6 protocol"),
    "pack": ("towelsim.commands.pack", "gzip a finished run's try log and results to commit it"),
    "view": ("towelsim.commands.view", "MuJoCo's viewer on a pile, and on pick tries as they run"),
}

#: ``towelsim bench NAME`` -> (module, one-line help)
BENCHES: dict[str, tuple[str, str]] = {
    "physics": ("towelsim.experiments.bench_physics", "steps/s and settle time vs pile size"),
    "planner": ("towelsim.experiments.bench_planner", "planner latency per step"),
    "pick": ("towelsim.experiments.bench_pick", "wall time per phase of a pick try"),
    "agreement": (
        "towelsim.experiments.bench_agreement",
        "GN agreement and speed of a fast physics preset against the reference",
    ),
    "smoke": ("towelsim.experiments.bench_smoke", "CI smoke: reproduce --table all --quick, timed"),
    "graspability": (
        "towelsim.experiments.bench_graspability",
        "every planner's grasps on many settled piles, labelled by the pinch capture test",
    ),
    "piles": (
        "towelsim.experiments.bench_piles",
        "do the piles look like laundry: visible towels, folds, candidates per generator",
    ),
    "convergence": (
        "towelsim.experiments.bench_convergence",
        "does the outcome still change with the cloth mesh: shares per mesh, reference, default",
    ),
    "pinch": (
        "towelsim.experiments.bench_pinch",
        "the pinch grasp model against Coulomb's law: pull-out force and the known cases",
    ),
}


#: the help text of options that many commands share, for those that give none
SHARED_HELP: dict[str, str] = {
    "scene": "where the pile lies",
    "towel": "towel kind",
    "towels": "towels in the pile",
    "seed": "seed of the piles (and of everything else random)",
    "out": "output folder",
    "workers": "experiments run at once (processes)",
    "executor": "how experiments run in parallel: local processes or a Ray cluster",
    "physics": "physics preset (towelsim.sim.presets)",
    "planner": "grasp planner (towelsim.planners.names())",
    "quiet": "no progress output",
    "tries": "pick tries",
    "tries_per_pile": "tries on each pile before a new one (refilled when it empties)",
    "normals": "how the convex-wrinkle planner estimates normals",
    "run_dirs": "run folders (made by towelsim reproduce or compare)",
    "fast": "the preset measured",
    "reference": "the preset it is measured against",
    "piles": "seeded piles",
    "lever": "a physics lever applied to the fast preset (bench agreement --help lists them)",
}


def _describe(parser: argparse.ArgumentParser) -> None:
    """Give every option without a help text the shared one of its name."""
    for action in parser._actions:
        if not action.help and action.dest in SHARED_HELP:
            action.help = SHARED_HELP[action.dest]


class _Help(argparse.HelpFormatter):
    """Help that shows every option's default, unless its text already names it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (
            "default" in text.lower()
            or default is None
            or default is False
            or default == argparse.SUPPRESS
            or not action.option_strings
        ):
            return text
        return f"{text} (default: %(default)s)" if text else "default: %(default)s"


def build_parser(argv: list[str]) -> argparse.ArgumentParser:
    """Build the parser; only the module of the chosen subcommand is imported."""
    from towelsim import __version__

    parser = argparse.ArgumentParser(prog="towelsim", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"towelsim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_, formatter_class=_Help)
        p.set_defaults(_module=module)
        if argv[:1] == [name]:
            importlib.import_module(module).add_arguments(p)
            _describe(p)
    bench = sub.add_parser("bench", help="benchmarks that print figures for BENCHMARKS.md")
    bench_sub = bench.add_subparsers(dest="bench", required=True)
    for name, (module, help_) in BENCHES.items():
        p = bench_sub.add_parser(name, help=help_, description=help_, formatter_class=_Help)
        p.set_defaults(_module=module)
        if argv[:2] == ["bench", name]:
            importlib.import_module(module).add_arguments(p)
            _describe(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(argv).parse_args(argv)
    args._argv = ["towelsim", *argv]  # recorded by commands that write how they were run
    from towelsim.errors import TowelsimError

    try:
        return int(importlib.import_module(args._module).run(args) or 0)
    except TowelsimError as err:
        print(f"towelsim {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
