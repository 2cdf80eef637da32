"""Clumps: does a towel lifted from a pile by one point come up alone?

For each seeded pile, the towel with the pile's highest vertex is bound to the pads at that
vertex (whatever the capture test says: this measures the pile, not the planner), lifted,
carried and counted as a pick try is (``towelsim.robot.grasp``, pinch model). Piles are built
twice, with the drops under the constraint contact and under MuJoCo's intersection-free
contact (``PhysicsConfig.intersection_free_drop``), and the study prints per pile the
towels carried, the towel-towel contact normal force of the settled pile over its weight
and the share of towel-towel contacts deeper than the cloth is thick (layers passed into
each other), then the clump rate (share of lifts carrying three towels or more) of each.

    python -m towelsim.experiments.studies.clump_study --piles 8 --towels 5 [--out DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

CONTACTS = {"constraint": False, "intersection_free": True}


def pile_stress(scene) -> tuple[float, float]:
    """(towel-towel contact normal force / pile weight, share of those contacts deeper than
    the cloth's thickness)."""
    import mujoco

    m, d = scene.model, scene.data
    wrench, normal, deep, count = np.zeros(6), 0.0, 0, 0
    for i in range(d.ncon):
        c = d.contact[i]
        if c.flex[0] >= 0 and c.flex[1] >= 0 and c.flex[0] != c.flex[1]:
            mujoco.mj_contactForce(m, d, i, wrench)
            normal += wrench[0]
            deep += -c.dist > scene.kind.thickness
            count += 1
    mass = sum(float(m.body_mass[scene.towels[i].body].sum()) for i in scene.in_pile)
    return normal / (mass * 9.81), deep / max(count, 1)


def lift_top_towel(scene, pick_cfg) -> dict:
    """Bind the towel with the pile's highest vertex to the pads there, lift, carry, count."""
    from towelsim.known_cases import ACROSS, DOWN
    from towelsim.robot.grasp import Picker

    top = max(scene.in_pile, key=lambda i: scene.vertices(i)[:, 2].max())
    vertex = int(np.argmax(scene.vertices(top)[:, 2]))
    picker = Picker(scene, dataclasses.replace(pick_cfg, resettle=False))
    pinch = picker.pinch

    def bind_top() -> list[int]:
        p, r = pinch.tcp_frame()
        pinch.release_all()
        pinch._bind(top, np.array([vertex]), 2.0 * pinch.cfg.mu_pad, p, r, pinch.box())
        return [top]

    pinch.capture = bind_top
    result = picker.pick(scene.vertices(top)[vertex], DOWN, ACROSS)
    return {"top": top, "gn": result.gn, "carried": result.lifted, "dragged": result.dragged}


def study_pile(args, seed: int, contact: str) -> dict:
    from towelsim.presets import get_preset
    from towelsim.world import make_pile

    preset = get_preset(args.physics)
    physics = dataclasses.replace(preset.physics, intersection_free_drop=CONTACTS[contact])
    cfg = dataclasses.replace(
        preset.scene_config(
            scene=args.scene, towel=args.towel, num_towels=args.towels, seed=seed, robot=True
        ),
        physics=physics,
    )
    t0 = time.perf_counter()
    scene = make_pile(cfg)
    build = time.perf_counter() - t0
    ratio, deep = pile_stress(scene)
    row = {"contact": contact, "seed": seed, "build_s": round(build, 1)}
    row |= {"stress_over_weight": round(ratio, 2), "deep_share": round(deep, 3)}
    return row | lift_top_towel(scene, preset.pick_config("pinch"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--piles", type=int, default=8)
    parser.add_argument("--towels", type=int, default=5)
    parser.add_argument("--scene", default="table")
    parser.add_argument("--towel", default="square_towel")
    parser.add_argument("--physics", default="coarse")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--contact", nargs="+", choices=sorted(CONTACTS), default=list(CONTACTS))
    parser.add_argument("--out", type=Path, default=None, help="write rows.json and summary.md")
    args = parser.parse_args(argv)
    rows = []
    print("contact | seed | build s | contact force / weight | deep share | GN | carried")
    for contact in args.contact:
        for seed in range(args.seed, args.seed + args.piles):
            row = study_pile(args, seed, contact)
            rows.append(row)
            print(
                f"{contact} | {seed} | {row['build_s']} | {row['stress_over_weight']} | "
                f"{row['deep_share']} | {row['gn']} | {row['carried']}",
                flush=True,
            )
    lines = summary_lines(args, rows)
    print("\n".join(lines))
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "rows.json").write_text(json.dumps(rows, indent=1) + "\n")
        (args.out / "summary.md").write_text("\n".join(lines) + "\n")
    return 0


def summary_lines(args, rows: list[dict]) -> list[str]:
    cmd = "python -m towelsim.experiments.studies.clump_study " + " ".join(sys.argv[1:])
    lines = [
        f"# Clumps: {args.towels}-towel {args.scene} piles of {args.towel}, {args.physics}",
        "",
        f"`{cmd.strip()}`",
        "",
        "| drops under | piles | clump rate (≥ 3 carried) | GN = 1 | mean contact force / "
        "weight | mean deep share | median build s |",
        "|---|---|---|---|---|---|---|",
    ]
    for contact in args.contact:
        mine = [r for r in rows if r["contact"] == contact]
        if not mine:
            continue
        clumps = sum(r["gn"] >= 3 for r in mine)
        ones = sum(r["gn"] == 1 for r in mine)
        force = np.mean([r["stress_over_weight"] for r in mine])
        deep = np.mean([r["deep_share"] for r in mine])
        build = np.median([r["build_s"] for r in mine])
        lines.append(
            f"| {contact} | {len(mine)} | {clumps}/{len(mine)} | {ones}/{len(mine)} | "
            f"{force:.1f} | {deep:.3f} | {build:.1f} |"
        )
    return lines


if __name__ == "__main__":
    raise SystemExit(main())
