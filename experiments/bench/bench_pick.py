"""``towelsim bench pick``: wall time per phase of a pick try vs pile size, per physics preset.

For each pile size one pile is dropped and settled (under the first preset's cloth; with
``--pile-dir`` a pile saved there is reused, and a new one is saved), then every preset named
by ``--physics`` runs ``--tries`` tries of the planner *from that same pile state* (the
chain of tries of each preset starts from the settled pile; presets with a cloth of their
own, another mesh, finer top layer or bending correction, build their own pile with the same
seed). It prints the median wall time of each phase and of the whole try, per preset, and
each preset's median try as a multiple of the first preset's ("vs first") — all in the same
run, on one core. Piles are built under the reference solver, so every preset of a cloth
starts from the same state.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

PHASES = ("pre_grasp", "descend", "close", "lift", "carry_out", "hold", "carry", "resettle")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from towelsim import presets

    parser.add_argument("--towels", type=int, nargs="+", default=[1, 5, 20])
    parser.add_argument("--tries", type=int, default=3)
    parser.add_argument("--scene", default="basket")
    parser.add_argument("--towel", default="towel")
    parser.add_argument("--planner", default="convex_wrinkle")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--physics",
        nargs="+",
        choices=presets.names(),
        default=[presets.DEFAULT_PRESET],
        help="presets to time (the first is the baseline of the ratios)",
    )
    parser.add_argument("--mesh-spacing", type=float, default=None, help="override (m)")
    parser.add_argument("--pile-dir", type=Path, default=None, help="reuse/save settled piles")
    parser.add_argument(
        "--json",
        type=Path,
        default=None,
        help="append one line per try here (its record, the preset, mesh and pile figures)",
    )


def run(args: argparse.Namespace) -> int:
    import dataclasses

    from towelsim.experiments.bench.bench_physics import pin_one_core

    from towelsim import presets

    pin_one_core()
    chosen = [presets.get_preset(name) for name in args.physics]
    if args.mesh_spacing is not None:
        chosen = [dataclasses.replace(p, mesh_spacing=args.mesh_spacing) for p in chosen]
    print(
        f"# towelsim bench pick: {args.scene}, {args.towel}, {args.planner}, seed {args.seed}, "
        f"mesh {chosen[0].mesh_spacing * 1e3:.0f} mm, presets {', '.join(args.physics)}"
    )
    header = ("towels", "preset", "tries", *PHASES, "try total", "vs first", "GN:failure")
    print(" | ".join(header) + "  (median wall s)")
    for n in args.towels:
        baseline = None
        piles: dict[tuple, tuple] = {}
        for preset in chosen:
            cloth = _cloth(preset)
            if cloth not in piles:
                piles[cloth] = _pile(args, n, preset)
            scene, start, info, pile_s = piles[cloth]
            scene.restore(start)
            scene.settle_info = dict(info)
            records = _tries(args, scene, preset)
            if args.json is not None:
                _append(args.json, n, preset, info, pile_s, records)
            total = statistics.median(r.wall_s for r in records) if records else None
            baseline = total if baseline is None else baseline
            ratio = f"{total / baseline:.2f}x" if total and baseline else "-"
            cells = [_median([r.phase_wall_s.get(p) for r in records]) for p in PHASES]
            gns = ",".join(f"{r.gn}:{r.failure}" for r in records)
            total_s = f"{total:.2f}" if total is not None else "-"
            print(
                " | ".join([str(n), preset.name, str(len(records)), *cells, total_s, ratio, gns])
                + f"  (pile: {pile_s:.0f} s)",
                flush=True,
            )
    return 0


def _cloth(preset) -> tuple:
    """What of ``preset`` makes the towels themselves: their mesh, the pile's finer top
    layer and the bending correction. Presets alike in these share a pile."""
    return preset.mesh_spacing, preset.top_layer, preset.bending_correction


def _pile_name(args, n: int, preset) -> str:
    """The file a pile of ``preset``'s cloth is saved under in ``--pile-dir``."""
    spacing, top, corrected = _cloth(preset)
    name = f"{args.scene}_{args.towel}_{n}_s{args.seed}_{spacing * 1e3:.0f}mm"
    if top is not None:
        name += f"_top{top.towels}x{top.spacing * 1e3:.0f}mm"
    return name + ("_bc" if corrected else "") + ".npz"


def _pile(args, n: int, preset):
    """A settled pile (reused from ``--pile-dir`` when there), its state and build time."""
    from towelsim.presets import REFERENCE
    from towelsim.world import build_scene, make_pile

    # piles are built under the reference solver (the cloth is the preset's), so every
    # preset of that cloth starts from the same state
    spacing, top, corrected = _cloth(preset)
    base = REFERENCE.scene_config(
        scene=args.scene,
        towel=args.towel,
        num_towels=n,
        seed=args.seed,
        robot=True,
        mesh_spacing=spacing,
        top_layer=top,
        bending_correction=corrected,
    )
    path = None if args.pile_dir is None else args.pile_dir / _pile_name(args, n, preset)
    t0 = time.perf_counter()
    if path is not None and path.exists():
        scene = build_scene(base)
        scene.load(path)
    else:
        scene = make_pile(base)
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            scene.save(path)
    return scene, scene.snapshot(), dict(scene.settle_info), time.perf_counter() - t0


def _tries(args, scene, preset) -> list:
    from towelsim.experiments.bench.bench_agreement import paired_try

    records = []
    for k in range(args.tries):
        if not scene.in_pile:
            break
        records.append(paired_try(scene, preset, args.planner, args.seed, k))
    return records


def _append(path: Path, n: int, preset, info: dict, pile_s: float, records: list) -> None:
    """One JSON line per try: what the table's medians were taken from."""
    import dataclasses
    import json

    from towelsim.sensing.outputs import jsonable

    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as f:
        for r in records:
            row = {
                "towels": n,
                "preset": preset.name,
                "mesh_spacing": preset.mesh_spacing,
                "pile_wall_s": round(pile_s, 1),
                "pile": info,
                **dataclasses.asdict(r),
            }
            f.write(json.dumps(row, default=jsonable) + "\n")


def _median(values) -> str:
    values = [v for v in values if v is not None]
    return f"{statistics.median(values):.2f}" if values else "-"
