"""The drape coefficient of the simulated terry (BS 5058 / ISO 9073-9), per towel kind and mesh.

Runs :func:`towelsim.sim.drape.drape_test` for each towel kind at the ``coarse`` preset's
mesh (5 cm, with its physics), the ``reference`` preset's (3 cm) and a finer 1.5 cm mesh
(reference physics), over a few seeds of the symmetry-breaking start, and prints one line
per kind and mesh: the mean drape coefficient, its range over the seeds, the node counts
and the wall time. A *limp control* (the ``towel`` cloth with a 2 mm bending length, all
else equal) runs beside them: the DC that a mesh reads for a cloth with almost no bending
stiffness, i.e. the floor the mesh itself sets (a coarse triangulated membrane cannot fold
into drape nodes finer than its cells). The published values the DC is set beside are in
``towelsim.sim.drape.PUBLISHED``.

    python -m towelsim.experiments.studies.drape_study --json experiments/results/drape/drape.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

#: (label, physics preset, mesh spacing in m): the presets' meshes and a finer one.
MESHES = [
    ("coarse", "coarse", 0.05),
    ("reference", "reference", 0.03),
    ("fine", "reference", 0.015),
]
#: bending length (m) of the limp control cloth.
LIMP_BENDING_LENGTH = 0.002


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--kinds", nargs="+", default=["towel", "square_towel"])
    parser.add_argument(
        "--meshes", nargs="+", default=[m[0] for m in MESHES], choices=[m[0] for m in MESHES]
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--standard", choices=["bs5058", "astm_d4848"], default="bs5058")
    parser.add_argument("--no-control", action="store_true", help="skip the limp control")
    parser.add_argument("--json", type=Path, help="write the rows and summary here")


def cloths(args) -> list:
    from towelsim.sim.towels import get_towel_kind

    kinds = [get_towel_kind(name) for name in args.kinds]
    if not args.no_control:
        towel = get_towel_kind("towel")
        kinds.append(
            dataclasses.replace(towel, name="limp_control", bending_length=LIMP_BENDING_LENGTH)
        )
    return kinds


def run_rows(args) -> list[dict]:
    """One row per (cloth, mesh, seed)."""
    from towelsim.presets import get_preset
    from towelsim.sim.drape import ASTM_D4848, BS_5058, drape_test

    base = BS_5058 if args.standard == "bs5058" else ASTM_D4848
    rows = []
    for label, preset, spacing in (m for m in MESHES if m[0] in args.meshes):
        physics = get_preset(preset).physics
        for kind in cloths(args):
            for seed in args.seeds:
                cfg = dataclasses.replace(base, seed=seed)
                result = drape_test(kind, spacing, physics, cfg)
                rows.append({"mesh": label, "preset": preset, **dataclasses.asdict(result)})
                print(
                    f"  {label} {kind.name} seed {seed}: DC {result.drape_coefficient:.3f}",
                    file=sys.stderr,
                    flush=True,
                )
    return rows


def summarise(rows: list[dict]) -> list[dict]:
    """Per (mesh, kind): mean, min and max DC over the seeds, nodes, settled, wall time."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for row in rows:
        groups.setdefault((row["mesh"], row["kind"]), []).append(row)
    out = []
    for (mesh, kind), group in groups.items():
        dc = np.array([r["drape_coefficient"] for r in group])
        out.append(
            {
                "mesh": mesh,
                "spacing": group[0]["mesh_spacing"],
                "kind": kind,
                "vertices": group[0]["vertices"],
                "dc_mean": float(dc.mean()),
                "dc_min": float(dc.min()),
                "dc_max": float(dc.max()),
                "nodes": [r["nodes"] for r in group],
                "settled": sum(r["settled"] for r in group),
                "runs": len(group),
                "wall_s_mean": float(np.mean([r["wall_time"] for r in group])),
            }
        )
    return out


def table(summary: list[dict]) -> str:
    lines = [
        "| mesh | spacing | cloth | vertices | DC mean | DC min–max | nodes per seed "
        "| settled | wall s/run |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summary:
        lines.append(
            f"| {s['mesh']} | {s['spacing'] * 100:.1f} cm | {s['kind']} | {s['vertices']} "
            f"| {s['dc_mean']:.3f} | {s['dc_min']:.3f}–{s['dc_max']:.3f} "
            f"| {' '.join(map(str, s['nodes']))} | {s['settled']}/{s['runs']} "
            f"| {s['wall_s_mean']:.2f} |"
        )
    return "\n".join(lines)


def run(args) -> int:
    import mujoco

    from towelsim.sim.drape import PUBLISHED

    t0 = time.perf_counter()
    rows = run_rows(args)
    summary = summarise(rows)
    print(table(summary))
    wall = time.perf_counter() - t0
    machine = (
        f"MuJoCo {mujoco.__version__}, {platform.processor() or platform.machine()}, one process"
    )
    print(f"# {machine}; {wall:.1f} s in all")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        doc = {
            "command": "python -m towelsim.experiments.studies.drape_study " + " ".join(args.argv),
            "machine": machine,
            "standard": args.standard,
            "wall_s": wall,
            "published": PUBLISHED,
            "summary": summary,
            "rows": rows,
        }
        args.json.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    args.argv = sys.argv[1:] if argv is None else list(argv)
    return run(args)


if __name__ == "__main__":
    raise SystemExit(main())
