"""Where can the arm grasp top-down? A map of the executable grasps over a scene's ROI.

For a grid of grasp points (x, y at a few heights) and grasp angles ``w``, it asks the
motion planning of :class:`towelsim.robot.grasp.Picker` for the pre-grasp, descent and lift, in
two ways:

* ``pre-grasp first``: the arm branch is chosen at the pre-grasp pose (10 cm above), and the
  descent must stay on it (the only way before the fallback existed);
* ``Picker``: what a try does now (the branch chosen at the grasp pose when the first way
  touches the scene).

It counts the executable grasps per cell, names the reasons of the others, and draws one map
per height and way. Nothing is simulated: IK and collision checks only.

    MUJOCO_GL=egl python -m towelsim.experiments.studies.basket_reach --scene basket \\
        --out experiments/results/basket_reach
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import time
from pathlib import Path

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", default="basket")
    parser.add_argument(
        "--heights",
        type=float,
        nargs="+",
        default=None,
        help="grasp heights above the support (m); default 0.03 0.14",
    )
    parser.add_argument("--nx", type=int, default=9, help="grid points along x")
    parser.add_argument("--ny", type=int, default=7, help="grid points along y")
    parser.add_argument("--angles", type=int, default=4, help="grasp angles w per point")
    parser.add_argument("--out", type=Path, default=Path("out/basket_reach"))


def reach_map(scene: str, heights, nx: int, ny: int, angles: int):
    """``(grid, rows)``: the grid axes and one dict per (point, angle, way)."""
    from towelsim.robot.arm import grasp_pose
    from towelsim.robot.grasp import Picker
    from towelsim.sim.scene import SceneConfig
    from towelsim.world import build_scene

    world = build_scene(SceneConfig(scene=scene, num_towels=0, robot=True))
    picker = Picker(world)
    roi = world.layout.roi
    xs = np.linspace(roi.lo[0] + 0.01, roi.hi[0] - 0.01, nx)
    ys = np.linspace(roi.lo[1] + 0.01, roi.hi[1] - 0.01, ny)
    ws = np.linspace(-math.pi / 2, math.pi / 2, angles, endpoint=False)
    q0 = picker.robot.arm_q(world.data)
    rows = []
    for h in heights:
        z = world.layout.support_height + h
        for x in xs:
            for y in ys:
                for w in ws:
                    closing = (math.cos(w), math.sin(w), 0.0)
                    target = grasp_pose((x, y, z), (0.0, 0.0, -1.0), closing)
                    for way, plan in (
                        ("pre-grasp first", lambda t: picker._plan_from_pre_grasp(t, q0)),
                        ("Picker", picker._plan),
                    ):
                        found, why = plan(target)
                        rows.append(
                            {
                                "height": h,
                                "x": float(x),
                                "y": float(y),
                                "w": float(w),
                                "way": way,
                                "ok": found is not None,
                                "why": _reason(why),
                            }
                        )
    interior = [list(roi.lo[:2]), list(roi.hi[:2])]
    return {"x": xs.tolist(), "y": ys.tolist(), "w": ws.tolist(), "interior": interior}, rows


def _reason(why: str) -> str:
    """``'descent collides: (link, geom)'`` -> ``'descent collides: link/geom'``."""
    if ": (" not in why:
        return why
    head, pair = why.split(": (", 1)
    names = [n.strip(" '()").split("/")[-1] for n in pair.split(",")[:2]]
    return f"{head}: {names[0]}/{names[1]}"


def summary(scene: str, grid: dict, rows: list[dict], wall_s: float) -> str:
    lines = [
        f"# Executable top-down grasps over the {scene} ROI",
        "",
        f"Grid: {len(grid['x'])} x {len(grid['y'])} points over the ROI (1 cm inside it), "
        f"{len(grid['w'])} grasp angles each; IK and collision checks only ({wall_s:.0f} s).",
        "",
        "| height above support | way | executable | main reasons of the others |",
        "|---|---|---|---|",
    ]
    for h in sorted({r["height"] for r in rows}):
        for way in ("pre-grasp first", "Picker"):
            sub = [r for r in rows if r["height"] == h and r["way"] == way]
            ok = sum(r["ok"] for r in sub)
            why = collections.Counter(r["why"] for r in sub if not r["ok"]).most_common(3)
            reasons = "; ".join(f"{n}x {w}" for w, n in why) or "–"
            lines.append(
                f"| {100 * h:.0f} cm | {way} | {ok}/{len(sub)} ({ok / len(sub):.0%}) | {reasons} |"
            )
    return "\n".join(lines) + "\n"


def figure(grid: dict, rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    heights = sorted({r["height"] for r in rows})
    ways = ("pre-grasp first", "Picker")
    xs, ys, n_w = np.array(grid["x"]), np.array(grid["y"]), len(grid["w"])
    fig, axes = plt.subplots(len(heights), 2, figsize=(9, 3.2 * len(heights)), squeeze=False)
    for i, h in enumerate(heights):
        for j, way in enumerate(ways):
            share = np.zeros((len(ys), len(xs)))
            for r in rows:
                if r["height"] == h and r["way"] == way and r["ok"]:
                    share[ys.tolist().index(r["y"]), xs.tolist().index(r["x"])] += 1 / n_w
            ax = axes[i, j]
            im = ax.pcolormesh(_edges(xs), _edges(ys), share, vmin=0, vmax=1, cmap="viridis")
            ax.add_patch(_interior(grid["interior"]))
            ax.set_aspect("equal")
            ax.set_title(f"{way}, {100 * h:.0f} cm above the support", fontsize=9)
            ax.set_xlabel("x [m]")
            if j == 0:
                ax.set_ylabel("y [m] (robot at -y)")
    fig.colorbar(im, ax=axes, shrink=0.6, label="share of grasp angles executable")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around evenly spaced centres."""
    step = centres[1] - centres[0] if len(centres) > 1 else 0.01
    return np.append(centres - step / 2, centres[-1] + step / 2)


def _interior(box):
    """The ROI outline (the basket's interior, 1 cm inside its walls) as a patch."""
    from matplotlib.patches import Rectangle

    (x0, y0), (x1, y1) = box
    return Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="white", lw=1.5)


def run(args: argparse.Namespace) -> int:
    from towelsim.sim.layouts import get_layout

    heights = args.heights
    if heights is None:
        heights = [0.03, 0.14] if get_layout(args.scene).name == "basket" else [0.03]
    t0 = time.perf_counter()
    grid, rows = reach_map(args.scene, heights, args.nx, args.ny, args.angles)
    wall = time.perf_counter() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "reach.json").write_text(json.dumps({"grid": grid, "rows": rows}))
    text = summary(args.scene, grid, rows, wall)
    (args.out / "summary.md").write_text(text)
    figure(grid, rows, args.out / "reach.png")
    print(text)
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
