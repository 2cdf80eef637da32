"""``towelsim pick``: drop a pile, then run pick tries with a planner; one JSON line per try.

Writes ``DIR/tries.jsonl`` (appended and flushed after every try) and ``DIR/pick.json``
(the configuration and a summary). With ``--video`` a side-camera GIF of the tries
(``DIR/tries.gif``) and a strip of eight frames (``DIR/tries_strip.png``) are written too.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from towelsim.commands import add_pick_stack, positive_int

    add_pick_stack(parser)
    parser.add_argument(
        "--tries",
        type=positive_int,
        default=3,
        help="at most this many tries (fewer if the pile empties)",
    )
    parser.add_argument(
        "--out", type=Path, default=Path("out/pick"), help="folder for tries.jsonl, pick.json"
    )
    parser.add_argument(
        "--video",
        action="store_true",
        help="also write tries.gif and tries_strip.png (side camera)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def run(args: argparse.Namespace) -> int:
    from towelsim.commands import pick_stack_spec, writable_dir
    from towelsim.errors import ConfigError
    from towelsim.runs.stack import build
    from towelsim.runs.trial import run_tries

    if (args.out / "tries.jsonl").exists():
        raise ConfigError(
            f"{args.out} holds the tries of an earlier pick (tries.jsonl); choose another "
            "--out or delete it (pick does not resume: towelsim reproduce and compare do)"
        )
    writable_dir(args.out)
    spec = pick_stack_spec(args)
    cfg = spec.scene
    stack = build(spec, progress=not args.quiet)
    scene, runner = stack.scene, stack.runner
    camera = None
    if args.video:
        from towelsim.sensing.video import SideCamera

        lookat = [0.0, 0.0, scene.layout.support_height + 0.1]
        camera = SideCamera(scene.model, scene.data, lookat)
        runner.picker.observer = camera
    records = run_tries(runner, args.tries, args.out / "tries.jsonl", progress=not args.quiet)
    if camera is not None:
        camera.save_gif(args.out / "tries.gif")
        camera.save_strip(args.out / "tries_strip.png", count=8)
    summary = {
        "config": dataclasses.asdict(cfg),
        "settings_digest": spec.digest(),
        "planner": args.planner,
        "physics": args.physics,
        "grasp_model": args.grasp_model,
        "tries": len(records),
        "gn": {str(g): sum(min(r.gn, 2) == g for r in records) for g in (0, 1, 2)},
        "failures": {f: sum(r.failure == f for r in records) for f in {r.failure for r in records}},
    }
    (args.out / "pick.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(
        f"{len(records)} tries: GN=0/1/2 -> {summary['gn']}; failures {summary['failures']}"
        f" -> {args.out}"
    )
    return 0
