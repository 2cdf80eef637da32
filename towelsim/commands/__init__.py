"""Subcommands of the ``towelsim`` command line, one module each; helpers they share."""

from __future__ import annotations

import argparse
import re
import time
from pathlib import Path

#: exit status of a run that ``--stop-after`` stopped (the same command resumes it)
STOPPED = 3

_UNITS = {"s": 1, "m": 60, "h": 3600}


def add_stop_after(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--stop-after",
        metavar="DURATION",
        type=duration,
        default=None,
        help="start no try after this long (e.g. 45m, 2h, 3600s): the experiments are "
        "checkpointed, the outputs written as a partial report, the exit status is 3, and "
        "the same command resumes (for a job with a time limit)",
    )


def add_grasp_model(parser: argparse.ArgumentParser) -> None:
    from towelsim.robot.grasp import DEFAULT_GRASP_MODEL, GRASP_MODELS

    parser.add_argument(
        "--grasp-model",
        choices=GRASP_MODELS,
        default=DEFAULT_GRASP_MODEL,
        help="how cloth between the pads is held: pinch (bound, released by Coulomb's limit "
        "with the measured grip force; the default) or contact (MuJoCo contact friction "
        f"alone, which rarely holds a towel; for study). Default {DEFAULT_GRASP_MODEL}",
    )


def add_generator(parser: argparse.ArgumentParser) -> None:
    from towelsim import presets

    parser.add_argument(
        "--generator",
        choices=presets.GENERATORS,
        default=None,
        help="how the towels are crumpled before they drop: predeform (an isometric "
        "pre-deformation) or hang (then hung from a seeded vertex; towelsim bench piles "
        "compares them). Default: the physics preset's",
    )


def add_pick_stack(parser: argparse.ArgumentParser) -> None:
    """The options that choose a pick stack, shared by ``pick`` and ``view`` (the same
    arguments give the same pile and tries in both): scene, towel, towels, seed, planner,
    physics preset, grasp model."""
    from towelsim import presets
    from towelsim.planners import registry
    from towelsim.sim.layouts import LAYOUTS
    from towelsim.sim.towels import TOWEL_KINDS

    parser.add_argument(
        "--scene", choices=sorted(LAYOUTS), default="table", help="where the pile lies"
    )
    parser.add_argument(
        "--towel", choices=sorted(TOWEL_KINDS), default="square_towel", help="towel kind"
    )
    parser.add_argument("--towels", type=positive_int, default=3, help="towels in the pile")
    parser.add_argument(
        "--planner", choices=registry.names(), default="convex_wrinkle", help="grasp planner"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the pile")
    parser.add_argument(
        "--physics",
        choices=presets.names(),
        default=presets.DEFAULT_PRESET,
        help=f"physics preset (default {presets.DEFAULT_PRESET})",
    )
    add_generator(parser)
    add_grasp_model(parser)


def pick_stack_spec(args: argparse.Namespace):
    """The ``StackSpec`` of the options of :func:`add_pick_stack`."""
    from towelsim.runs.stack import StackSpec

    return StackSpec.from_preset(
        args.physics,
        scene=args.scene,
        towel=args.towel,
        num_towels=args.towels,
        seed=args.seed,
        grasp_model=args.grasp_model,
        planner=args.planner,
        generator=args.generator,
    )


def writable_dir(path: Path) -> Path:
    """Create ``path`` if needed and check that files can be written in it, before any
    work starts (a typed ``ConfigError``: one line and exit status 2, not a traceback
    after minutes of simulation)."""
    import tempfile

    from towelsim.errors import ConfigError

    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".towelsim-write-test-"):
            pass
    except OSError as err:
        raise ConfigError(f"cannot write to --out {path}: {err.strerror or err}") from None
    return path


def positive_int(text: str) -> int:
    """An argparse type: an integer of at least 1 (a count of tries, towels, ...)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a whole number, not {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"at least 1, got {value}")
    return value


def duration(text: str) -> float:
    """``'90m'``, ``'2h'``, ``'45s'`` or plain seconds, in seconds."""
    match = re.fullmatch(r"\s*(\d+(?:\.\d*)?)\s*([smh]?)\s*", text)
    if match is None:
        raise argparse.ArgumentTypeError(f"a duration like 45m, 2h or 3600s, not {text!r}")
    return float(match.group(1)) * _UNITS[match.group(2) or "s"]


def deadline(seconds: float | None) -> float | None:
    """The ``time.time()`` at which a run given ``--stop-after seconds`` starts no try."""
    return None if seconds is None else time.time() + seconds


def stop_text(seconds: float) -> str:
    return f"--stop-after {seconds:g} s"
