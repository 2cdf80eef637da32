"""Where is the cloth when the pads close? The pinch model's capture test through the close.

Under the pinch model most pile tries end ``empty_grasp``: no cloth between the pads once
they have closed. Two explanations differ in what they would need: the closing pads push
cloth out of the gap (soft contact cannot stop them), or there was never cloth between the
pads above their tips. This study runs tries on seeded piles and, at every step of the
close, applies the capture test (the flex triangles against the box between the pads' inner
faces, above the tips, at the current opening) without binding anything, recording:

* ``at_start``: the towels the test finds as the close begins (30 mm opening);
* ``first_both_contact``: the first step at which it finds cloth while both pads touch
  cloth, the towels and the opening then;
* ``at_end``: what it finds once closed (the model's rule);
* ``cloth_above_tips_mm``: as the close begins, the height of the cloth surface above the
  pad tips on the gripper's axis, midway between the pads (a ray down the axis from 35 mm
  above the tips, towels only; negative: the cloth lies below the tips; ``None``: no cloth
  within 10 cm).

The tries themselves go on as usual (the capture at the end binds what it finds).

    python -m towelsim.experiments.studies.close_study --out experiments/results/close_study

``--mesh-spacing 0.015`` runs the preset on another towel mesh (the convergence
benchmark's uniform 1.5 cm cloth).
"""

from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="table")
    parser.add_argument("--towel", default="square_towel")
    parser.add_argument("--towels", type=int, default=5)
    parser.add_argument("--physics", default="coarse")
    parser.add_argument(
        "--mesh-spacing", type=float, default=None, help="the preset on this towel mesh (m)"
    )
    parser.add_argument("--seeds", default="101,102,103")
    parser.add_argument("--planners", default="convex_wrinkle,highest_point")
    parser.add_argument("--tries", type=int, default=3, help="tries per pile and planner")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    rows = []
    for seed in (int(s) for s in args.seeds.split(",")):
        for planner in args.planners.split(","):
            rows += pile_rows(args, seed, planner)
    summary = {
        key: dict(sorted(collections.Counter(len(r[key] or []) for r in rows).items()))
        for key in ("at_start", "at_end")
    }
    summary["first_both_contact"] = dict(
        sorted(
            collections.Counter(
                len(r["first_both_contact"]["towels"]) if r["first_both_contact"] else 0
                for r in rows
            ).items()
        )
    )
    summary["failures"] = dict(collections.Counter(r["failure"] for r in rows))
    heights = [r["cloth_above_tips_mm"] for r in rows if r["cloth_above_tips_mm"] is not None]
    if heights:
        summary["cloth_above_tips_mm"] = {
            "tries": len(heights),
            "median": float(np.median(heights)),
            "min": min(heights),
            "max": max(heights),
            "above_tips": sum(h > 0 for h in heights),
        }
    print(json.dumps(summary))
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        data = {"args": {k: str(v) for k, v in vars(args).items()}, "summary": summary}
        (args.out / "close_study.json").write_text(json.dumps({**data, "rows": rows}, indent=1))
    return 0


#: what each try's row records of its close (see the module docstring)
KEYS = ("at_start", "first_both_contact", "at_end", "cloth_above_tips_mm")


def pile_rows(args, seed: int, planner: str) -> list[dict]:
    """The tries of ``planner`` on the pile of ``seed``, with what the capture test finds
    through each close."""
    import dataclasses

    from towelsim.presets import get_preset
    from towelsim.runs.stack import StackSpec, build

    preset = get_preset(args.physics)
    if args.mesh_spacing is not None:
        preset = dataclasses.replace(preset, mesh_spacing=args.mesh_spacing)
    spec = StackSpec.from_preset(
        preset,
        scene=args.scene,
        towel=args.towel,
        num_towels=args.towels,
        seed=seed,
        planner=planner,
    )
    stack = build(spec)
    picker = stack.picker
    seen: dict = {}

    def close() -> None:  # Picker._close under the pinch model, probed at every step
        picker.robot.grip(stack.scene.data)
        steps = max(1, round(picker.cfg.close_time / stack.scene.model.opt.timestep))
        seen.update(at_start=between_pads(stack), first_both_contact=None)
        seen["cloth_above_tips_mm"] = cloth_above_tips(stack)
        for k in range(steps):
            picker._step(1)
            towels = between_pads(stack)
            if towels and seen["first_both_contact"] is None and picker._pinched():
                gap = 1e3 * float(picker.robot.opening(stack.scene.data))
                seen["first_both_contact"] = {"step": k, "towels": towels, "gap_mm": gap}
        seen["at_end"] = between_pads(stack)

    picker._close = close
    rows = []
    for k in range(args.tries):
        if not stack.scene.in_pile:
            break
        seen.clear()
        record = stack.runner.one_try(k)
        rows.append(
            {
                "seed": seed,
                "planner": planner,
                "try": k,
                "gn": record.gn,
                "failure": record.failure,
                **{key: seen.get(key) for key in KEYS},
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    stack.close()
    return rows


def cloth_above_tips(stack, start: float = 0.035, reach: float = 0.135) -> float | None:
    """Height (mm) above the pad tips of the first towel surface met by a ray down the
    gripper's axis from ``start`` above the tips (the towels' triangles, Moller-Trumbore)."""
    pinch, scene = stack.picker.pinch, stack.scene
    p, r = pinch.tcp_frame()
    approach = r[:, 2]
    origin = p - start * approach
    best = None
    for i in scene.in_pile:
        _, world = pinch._triangles(i)  # (n, 3, 3)
        e1, e2 = world[:, 1] - world[:, 0], world[:, 2] - world[:, 0]
        h = np.cross(approach, e2)
        det = np.einsum("ij,ij->i", e1, h)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s_ = origin - world[:, 0]
        u = inv * np.einsum("ij,ij->i", s_, h)
        q = np.cross(s_, e1)
        v = inv * (q @ approach)
        t = inv * np.einsum("ij,ij->i", e2, q)
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (t < reach)
        if hit.any():
            t_min = float(t[hit].min())
            best = t_min if best is None else min(best, t_min)
    return None if best is None else round(1e3 * (start - best), 2)


def between_pads(stack) -> list[int]:
    """The towels whose triangles the capture test finds between the pads now."""
    from towelsim.robot.graspability import towels_between

    pinch = stack.picker.pinch
    p, r = pinch.tcp_frame()
    return towels_between(stack.scene, p, r, pinch.box().widened(pinch.margin))


if __name__ == "__main__":
    raise SystemExit(main())
