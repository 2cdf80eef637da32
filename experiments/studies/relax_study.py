"""What does relaxing a fine patch with the rest of the pile frozen save, and does it change
the try? (issue 39: ``RefineConfig.relax_frozen``)

Each try runs twice from the same pile state with the same camera noise, under the
``multires`` preset as it is (the relaxation steps the whole pile, awake) and with
``relax_frozen`` (only the refined towels move; the rest is frozen, touching only them).
Printed and written per try: both GNs and failures, both tries' wall times per phase, and
the patch's records (towels refined, vertices added, fallback, how far kept vertices moved).

    MUJOCO_GL=egl python -m towelsim.experiments.studies.relax_study \\
        --portable PILE.npz --scene basket --towel towel --towels 20 --tries 2 --out relax.jsonl
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--towels", type=int, default=20)
    parser.add_argument("--tries", type=int, default=2, help="paired tries, each from the pile")
    parser.add_argument("--scene", default="basket")
    parser.add_argument("--towel", default="towel")
    parser.add_argument("--planner", default="convex_wrinkle")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--portable",
        type=Path,
        default=None,
        help="a portable pile (towelsim.sim.portable) to start from; default: drop one",
    )
    parser.add_argument("--out", type=Path, default=None, help="JSON lines, one per try")


def _presets():
    from towelsim import presets

    base = presets.get_preset("multires")
    frozen = dataclasses.replace(
        base.pick, refine=dataclasses.replace(base.pick.refine, relax_frozen=True)
    )
    return {"whole_pile": base, "rest_frozen": dataclasses.replace(base, pick=frozen)}


def run(args: argparse.Namespace) -> int:
    from towelsim.experiments.bench.bench_agreement import paired_try

    from towelsim.runs.checkpoint import append_line
    from towelsim.sim.portable import load_geometry
    from towelsim.world import build_scene, make_pile

    variants = _presets()
    cfg = variants["whole_pile"].scene_config(
        scene=args.scene, towel=args.towel, num_towels=args.towels, seed=args.seed, robot=True
    )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
    pile = make_pile(cfg) if args.portable is None else None
    start = pile.snapshot() if pile is not None else None
    for k in range(args.tries):
        row = {"try": k}
        for name, preset in variants.items():
            if pile is None:  # a fresh scene from the portable pile each time
                scene = build_scene(cfg)
                load_geometry(scene, args.portable)
            else:
                scene = pile
                scene.restore(start)
            r = paired_try(scene, preset, args.planner, args.seed, k)
            row[name] = {
                "gn": r.gn,
                "failure": r.failure,
                "caught": bool(r.captured),
                "wall_s": r.wall_s,
                "phases": r.phase_wall_s,
                "refinement": r.refinement,
            }
        a, b = row["whole_pile"], row["rest_frozen"]
        print(
            f"try {k}: GN {a['gn']} / {b['gn']}, {a['wall_s']:.1f} / {b['wall_s']:.1f} s, "
            f"refine {a['phases'].get('refine')} / {b['phases'].get('refine')} s",
            flush=True,
        )
        if args.out is not None:
            append_line(args.out, json.dumps(row))
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run(parser.parse_args())


if __name__ == "__main__":
    raise SystemExit(main())
