"""``towelsim bench physics``: physics throughput vs pile size (figures for BENCHMARKS.md).

For each pile size it builds the scene, drops the towels one by one, settles the pile, and
then steps the settled pile a little longer. It prints the simulated and wall time of each
phase and the steps per second. Runs on one core (the process is pinned to CPU 0 where
the OS allows it). It uses the reference physics unless ``--physics`` names another preset;
of the ``fast`` preset's levers only the CG tolerance acts while dropping and settling, and
after the settle a ``fast`` pile may sleep, so its rest figure is that of a sleeping pile
(see ``towelsim bench pick``, ``bench agreement`` and ``experiments/studies/profile_levers.py`` for
the others). ``--mesh-spacing`` overrides the preset's towel mesh.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from towelsim import presets

    parser.add_argument(
        "--towels",
        type=int,
        nargs="+",
        default=[1, 5, 10, 20],
        help="pile sizes (default: 1 5 10 20)",
    )
    parser.add_argument("--scene", default="basket")
    parser.add_argument("--towel", default="towel")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--rest-steps",
        type=int,
        default=100,
        help="steps of the settled pile to time (default 100)",
    )
    parser.add_argument(
        "--physics",
        choices=presets.names(),
        default="reference",
        help="physics preset (default: reference, the straightforward settings)",
    )
    parser.add_argument("--mesh-spacing", type=float, default=None, help="towel mesh (m)")
    parser.add_argument("--json", type=str, default=None, help="also write the rows here")


def pin_one_core() -> None:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def measure(
    scene_name: str,
    towel: str,
    n: int,
    seed: int,
    rest_steps: int,
    preset: str = "reference",
    mesh_spacing: float | None = None,
) -> dict:
    from towelsim.presets import get_preset
    from towelsim.world import build_scene

    p = get_preset(preset)
    kwargs = {} if mesh_spacing is None else {"mesh_spacing": mesh_spacing}
    cfg = p.scene_config(scene=scene_name, towel=towel, num_towels=n, seed=seed, **kwargs)
    t0 = time.perf_counter()
    scene = build_scene(cfg)
    build = time.perf_counter() - t0
    dt = scene.model.opt.timestep
    t0 = time.perf_counter()
    scene.drop_all()
    drop_wall, drop_sim = time.perf_counter() - t0, scene.data.time
    t0 = time.perf_counter()
    info = scene.settle()
    settle_wall = time.perf_counter() - t0
    t0 = time.perf_counter()
    scene.step(rest_steps)
    rest_wall = time.perf_counter() - t0
    steps = (drop_sim + info["settle_sim_time"]) / dt
    return {
        "towels": n,
        "preset": p.name,
        "mesh_spacing": cfg.mesh_spacing,
        "vertices": int(scene.model.nflexvert),
        "dofs": int(scene.model.nv),
        "build_s": round(build, 3),
        "drop_sim_s": round(drop_sim, 3),
        "drop_wall_s": round(drop_wall, 2),
        "settled": info["settled"],
        "settle_sim_s": info["settle_sim_time"],
        "settle_wall_s": round(settle_wall, 2),
        "drop_settle_steps_per_s": round(steps / (drop_wall + settle_wall), 1),
        "rest_ms_per_step": round(1e3 * rest_wall / rest_steps, 2),
        "contacts": int(scene.data.ncon),
        "pile_height_m": info["pile_height"],
    }


def run(args: argparse.Namespace) -> int:
    import mujoco

    from towelsim.presets import get_preset

    preset = get_preset(args.physics)  # unknown names fail here, before any work
    mesh = preset.mesh_spacing if args.mesh_spacing is None else args.mesh_spacing
    pin_one_core()
    print(
        f"# towelsim bench physics: {args.scene}, {args.towel}, seed {args.seed}, "
        f"preset {preset.name}, mesh {mesh * 1e3:.0f} mm, "
        f"MuJoCo {mujoco.__version__}, {platform.processor() or platform.machine()}, 1 core"
    )
    header = (
        "towels",
        "vertices",
        "drop_sim_s",
        "drop_wall_s",
        "settle_sim_s",
        "settle_wall_s",
        "drop_settle_steps_per_s",
        "rest_ms_per_step",
        "contacts",
        "settled",
    )
    print(" | ".join(header))
    rows = []
    for n in args.towels:
        row = measure(
            args.scene, args.towel, n, args.seed, args.rest_steps, preset.name, args.mesh_spacing
        )
        rows.append(row)
        print(" | ".join(str(row[h]) for h in header), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)
    return 0
