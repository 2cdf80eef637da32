"""``towelsim scene``: build a scene, drop the towels, settle, capture and write a frame.

Writes into ``--out``: ``rgb.png``, ``depth.png`` (colour-mapped), ``depth.npy`` (metres,
float32, 0 = invalid), ``cloud.ply`` (camera frame) and ``cloud_roi.ply``,
``segmentation.png`` (towel id per pixel) with a colour preview, and ``scene.json``
(seed, parameters, settle record, camera, MuJoCo version). With ``--meshes FORMAT`` each
towel's mesh too (``meshes/towel_<id>.<format>``, trimesh; ``towelsim.sim.meshes``).
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import time
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from towelsim import presets
    from towelsim.commands import add_generator
    from towelsim.sensing.sensor import RESOLUTIONS
    from towelsim.sim.layouts import LAYOUTS
    from towelsim.sim.towels import TOWEL_KINDS

    parser.add_argument("--scene", choices=sorted(LAYOUTS), default="basket")
    parser.add_argument("--towel", choices=sorted(TOWEL_KINDS), default="towel")
    parser.add_argument("--towels", type=int, default=5, help="number of towels (default 5)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--spacing", type=float, default=None, help="towel mesh spacing, m")
    parser.add_argument(
        "--resolution",
        choices=[f"{w}x{h}" for w, h in RESOLUTIONS],
        default="848x480",
        help="D435 depth mode",
    )
    parser.add_argument("--no-noise", action="store_true", help="exact depth (ground truth)")
    parser.add_argument(
        "--physics",
        choices=presets.names(),
        default=presets.DEFAULT_PRESET,
        help=f"physics preset of the drop and settle (default {presets.DEFAULT_PRESET})",
    )
    add_generator(parser)
    parser.add_argument(
        "--meshes",
        choices=("obj", "ply", "glb"),
        default=None,
        help="also write each towel's mesh (world frame, metres) to meshes/towel_<id>.<format>",
    )
    parser.add_argument("--out", type=Path, default=Path("out/scene"))
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def config_from_args(args: argparse.Namespace):
    from towelsim.presets import get_preset

    preset = get_preset(args.physics)
    cfg = preset.scene_config(
        args.generator, scene=args.scene, towel=args.towel, num_towels=args.towels, seed=args.seed
    )
    if args.spacing is not None:
        cfg = dataclasses.replace(cfg, mesh_spacing=args.spacing)
    cfg.validate()
    return cfg


def run(args: argparse.Namespace) -> int:
    import mujoco
    import numpy as np

    from towelsim.commands import writable_dir
    from towelsim.sensing.outputs import write_frame, write_json
    from towelsim.sensing.sensor import D435, D435Config
    from towelsim.world import make_pile

    cfg = config_from_args(args)
    writable_dir(args.out)
    width, height = (int(v) for v in args.resolution.split("x"))
    camera_cfg = D435Config(width=width, height=height)
    if args.no_noise:
        camera_cfg = dataclasses.replace(camera_cfg, noise=None)
    wall = time.perf_counter()
    scene = make_pile(cfg, progress=not args.quiet)
    camera = D435(scene.model, camera_cfg)
    towel_of_flex = {t.flex_id: i for i, t in enumerate(scene.towels)}
    frame = camera.capture(
        scene.data, np.random.default_rng([cfg.seed, 1]), rgb=True, segmentation=towel_of_flex
    )
    roi = frame.roi_cloud(scene.layout.roi)
    files = write_frame(args.out, frame, roi)
    if args.meshes:
        from towelsim.sim.meshes import export_meshes

        meshes = export_meshes(scene, args.out / "meshes", args.meshes)
        files["meshes"] = {str(i): f"meshes/{name}" for i, name in meshes.items()}
    record = {
        "seed": cfg.seed,
        "config": dataclasses.asdict(cfg),
        "towel_kind": dataclasses.asdict(scene.kind),
        "settle": scene.settle_info,
        "camera": {
            "config": dataclasses.asdict(camera_cfg),
            "intrinsics": dataclasses.asdict(frame.intrinsics),
            "pose": frame.camera.to_dict(),
        },
        "roi": dataclasses.asdict(scene.layout.roi),
        "roi_points": int(len(roi)),
        "valid_depth_fraction": float((frame.depth > 0).mean()),
        "files": files,
        "wall_time": round(time.perf_counter() - wall, 3),
        "mujoco_version": mujoco.__version__,
        "python": platform.python_version(),
    }
    write_json(args.out / "scene.json", record)
    settled = "settled" if scene.settle_info["settled"] else "NOT settled (see scene.json)"
    print(
        f"{cfg.num_towels} x {cfg.towel} {scene.layout.wording or cfg.scene}, seed {cfg.seed}: "
        f"{settled} after "
        f"{scene.settle_info['settle_sim_time']:.2f} s simulated, {record['wall_time']:.1f} s wall;"
        f" {len(roi)} ROI points -> {args.out}"
    )
    return 0 if scene.settle_info["settled"] else 1
