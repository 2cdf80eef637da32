"""The ``towelsim`` command line.

Each subcommand lives in its own module with two functions, ``add_arguments(parser)`` and
``run(args) -> int``; this file only maps names to modules, imported lazily so that
``towelsim --help`` stays fast and a broken optional dependency only breaks its own command.
Every command sends towelsim's log records (MuJoCo's warning text) to a log file, not to
the terminal: ``OUT/towelsim.log`` for a command with ``--out``, else
``$XDG_STATE_HOME/towelsim/towelsim.log`` (``~/.local/state/towelsim/towelsim.log``);
``--log-file PATH`` chooses another, ``-v`` shows them on standard error too
(``towelsim.logs``).
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from pathlib import Path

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
    "physics": ("towelsim.experiments.bench.bench_physics", "steps/s and settle time vs pile size"),
    "planner": ("towelsim.experiments.bench.bench_planner", "planner latency per step"),
    "pick": ("towelsim.experiments.bench.bench_pick", "wall time per phase of a pick try"),
    "agreement": (
        "towelsim.experiments.bench.bench_agreement",
        "GN agreement and speed of a fast physics preset against the reference",
    ),
    "smoke": (
        "towelsim.experiments.bench.bench_smoke",
        "CI smoke: reproduce --table all --quick, timed",
    ),
    "graspability": (
        "towelsim.experiments.bench.bench_graspability",
        "every planner's grasps on many settled piles, labelled by the pinch capture test",
    ),
    "piles": (
        "towelsim.experiments.bench.bench_piles",
        "do the piles look like laundry: visible towels, folds, candidates per generator",
    ),
    "convergence": (
        "towelsim.experiments.bench.bench_convergence",
        "does the outcome still change with the cloth mesh: shares per mesh, reference, default",
    ),
    "pinch": (
        "towelsim.experiments.bench.bench_pinch",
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
    "physics": "physics preset (towelsim.presets)",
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


#: options of the ``towelsim`` command itself that take a value (see :func:`command_words`)
_VALUED_OPTIONS = ("--log-file",)

_LITERAL = re.compile(r"``(.+?)``", re.DOTALL)
_ROLE = re.compile(r":[\w.+-]+(?::[\w.+-]+)*:`([^`]+)`")
_INTERPRETED = re.compile(r"(?<![\w`])`([^`]+)`(?:__?)?(?![\w`])")
_STRONG = re.compile(r"\*\*(?=\S)(.+?)(?<=\S)\*\*", re.DOTALL)
_EMPHASIS = re.compile(r"(?<![\w*])\*(?=[^\s*])(.+?)(?<=[^\s*])\*(?![\w*])", re.DOTALL)


def plain_help(text: str) -> str:
    """A docstring's reST as a terminal shows it: ``literal`` and :func:`role` text
    without their markup (a role keeps its name: ``~a.b`` gives ``b``, ``title <a.b>``
    gives ``title``), **strong** and *emphasis* plain, a literal block's ``::`` gone (or
    ``:`` where it ends a sentence). Literal text is kept as written."""
    parts = _LITERAL.split(text)
    for i in range(0, len(parts), 2):  # odd parts: inside a ``literal``, kept as written
        parts[i] = _plain_markup(parts[i])
    return "".join(parts)


def _plain_markup(text: str) -> str:
    text = _ROLE.sub(lambda m: _role_name(m.group(1)), text)
    text = _INTERPRETED.sub(lambda m: _role_name(m.group(1)), text)
    text = _STRONG.sub(r"\1", text)
    text = _EMPHASIS.sub(r"\1", text)
    text = re.sub(r"^[ \t]*::[ \t]*(\n|$)", "", text, flags=re.MULTILINE)  # "::" alone
    text = re.sub(r"[ \t]+::[ \t]*$", "", text, flags=re.MULTILINE)  # "text ::"
    return re.sub(r"(?<=\S)::[ \t]*$", ":", text, flags=re.MULTILINE)  # "text::"


def _role_name(target: str) -> str:
    """What a role shows: ``title <target>`` its title, ``~a.b.c`` its last name."""
    titled = re.fullmatch(r"(.+?)\s*<[^<>]+>", target, re.DOTALL)
    if titled:
        return titled.group(1)
    return target[1:].rsplit(".", 1)[-1] if target.startswith("~") else target


def command_words(argv: list[str]) -> list[str]:
    """``argv`` from the command's name on: without the options of ``towelsim`` itself
    given before it (``-v``, ``--log-file PATH``), so ``towelsim -v reproduce ...`` loads
    the options of ``reproduce``."""
    words = list(argv)
    while words and words[0].startswith("-"):
        option = words.pop(0)
        if option in _VALUED_OPTIONS and words:
            words.pop(0)
    return words


def add_log_options(parser: argparse.ArgumentParser, default=None) -> None:
    """``--log-file`` and ``-v``; on a subcommand (``default=argparse.SUPPRESS``) they
    only override what was given before the command's name."""
    parser.add_argument(
        "--log-file",
        metavar="PATH",
        type=Path,
        default=default,
        help="append towelsim's log (MuJoCo's warning text) to PATH; default: OUT/towelsim.log "
        "for a command with --out, else $XDG_STATE_HOME/towelsim/towelsim.log "
        "(~/.local/state/towelsim/towelsim.log)",
    )
    parser.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        default=False if default is None else default,
        help="also show MuJoCo's warnings on standard error",
    )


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

    words = command_words(argv)
    description = plain_help(__doc__.splitlines()[0])
    parser = argparse.ArgumentParser(prog="towelsim", description=description)
    parser.add_argument("--version", action="version", version=f"towelsim {__version__}")
    add_log_options(parser)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_, formatter_class=_Help)
        p.set_defaults(_module=module)
        if words[:1] == [name]:
            importlib.import_module(module).add_arguments(p)
            _describe(p)
            add_log_options(p, argparse.SUPPRESS)
    bench = sub.add_parser("bench", help="benchmarks that print figures for BENCHMARKS.md")
    bench_sub = bench.add_subparsers(dest="bench", required=True)
    for name, (module, help_) in BENCHES.items():
        p = bench_sub.add_parser(name, help=help_, description=help_, formatter_class=_Help)
        p.set_defaults(_module=module)
        if words[:2] == ["bench", name]:
            importlib.import_module(module).add_arguments(p)
            _describe(p)
            add_log_options(p, argparse.SUPPRESS)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(argv).parse_args(argv)
    args._argv = ["towelsim", *argv]  # recorded by commands that write how they were run
    from towelsim.errors import TowelsimError
    from towelsim.logs import log_file, run_log

    args._log_file = log_file(args)  # named by the summaries of reproduce and compare
    with run_log(args._log_file, args.verbose):
        try:
            return int(importlib.import_module(args._module).run(args) or 0)
        except TowelsimError as err:
            print(f"towelsim {args.command}: error: {err}", file=sys.stderr)
            return 2


if __name__ == "__main__":
    raise SystemExit(main())
