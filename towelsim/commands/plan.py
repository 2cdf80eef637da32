"""``towelsim plan CLOUD [--planner NAME] [--out DIR] [--json]``: plan a grasp on a cloud file.

The cloud (PLY, PCD, XYZ) is taken to be in the camera frame with the optical axis along +z, as
a PLY saved from a RealSense D435 is; the grasp position is printed in that frame. With
``--out`` the pictures of Figures 9 and 1d are written there (``wrinkles.png``,
``grasp_image.png``). Exit status: 0 with a grasp, 1 without (the reason is printed).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from towelsim.errors import ConfigError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from towelsim.planners import registry

    parser.add_argument("cloud", type=Path, help="point cloud file (PLY/PCD), camera frame")
    parser.add_argument("--planner", default="convex_wrinkle", choices=registry.names())
    parser.add_argument("--out", type=Path, default=None, help="write pictures to this folder")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--roi",
        type=float,
        nargs=6,
        metavar=("XMIN", "YMIN", "ZMIN", "XMAX", "YMAX", "ZMAX"),
        help="region of interest, camera frame, metres",
    )
    parser.add_argument("--normals", choices=("numba", "open3d"), default=None)


def run(args: argparse.Namespace) -> int:
    from towelsim import planners
    from towelsim.commands import writable_dir
    from towelsim.planners.io import read_cloud

    if args.out is not None:
        writable_dir(args.out)
    cloud = read_cloud(args.cloud)
    if args.roi is None:
        args.roi = scene_roi(args.cloud)
    planner = planners.get(args.planner, **_overrides(args))
    result = planner.plan(cloud, None)
    if args.out is not None:
        _pictures(result, cloud, args.out)
    print(json.dumps(_summary(result, args)) if args.json else _text(result))
    return 0 if result.ok else 1


def scene_roi(cloud_path: Path) -> list[float] | None:
    """The ROI of a ``towelsim scene`` output, in the camera frame, when ``cloud_path`` is
    its full cloud (``cloud.ply`` beside a ``scene.json``): the scene's world box
    transformed into the camera frame (its corners' bounds; the camera looks straight down,
    so the box stays a box): planned on whole, such a cloud's grasp would land on the floor
    beside the basket. ``None`` for any other cloud, which is planned on as given (a real
    D435's, say); ``--roi`` overrides both."""
    import numpy as np

    record_path = Path(cloud_path).with_name("scene.json")
    if Path(cloud_path).name != "cloud.ply" or not record_path.exists():
        return None
    try:
        record = json.loads(record_path.read_text())
        pose, roi = record["camera"]["pose"], record["roi"]
    except (OSError, ValueError, KeyError) as err:
        raise ConfigError(
            f"{record_path} does not give the scene's ROI ({err}); plan on "
            f"{Path(cloud_path).with_name('cloud_roi.ply')} or pass --roi"
        ) from None
    from towelsim.planners.base import CameraPose

    camera = CameraPose(np.asarray(pose["position"]), np.asarray(pose["rotation"]))
    lo, hi = np.asarray(roi["lo"]), np.asarray(roi["hi"])
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    local = camera.to_camera(corners)
    print(f"ROI from {record_path} (the scene's, in the camera frame)", file=sys.stderr)
    return [*local.min(axis=0).tolist(), *local.max(axis=0).tolist()]


def _overrides(args: argparse.Namespace) -> dict:
    from towelsim.planners import RoiConfig

    overrides: dict = {}
    if args.roi is not None:
        lo, hi = tuple(args.roi[:3]), tuple(args.roi[3:])
        overrides["roi"] = RoiConfig(box_min=lo, box_max=hi)
    if args.normals is not None:
        if not args.planner.startswith("convex_wrinkle"):
            raise ConfigError("--normals applies to the convex_wrinkle planners only")
        overrides["normal_backend"] = args.normals
    return overrides


def _summary(result, args: argparse.Namespace) -> dict:
    summary = result.to_dict()
    summary["frame"] = "camera"
    summary["cloud"] = str(args.cloud)
    return summary


def _text(result) -> str:
    if not result.ok:
        return f"{result.planner}: no grasp ({result.code}): {result.reason}"
    x, y, z = result.position
    timings = ", ".join(f"{k} {v:.1f}" for k, v in result.to_dict()["timings_ms"].items())
    return (
        f"{result.planner}: grasp at ({x:.4f}, {y:.4f}, {z:.4f}) m (camera frame), "
        f"w = {result.w:.4f} rad ({math.degrees(result.w):.1f} deg), "
        f"width {1e3 * result.width:.1f} mm\ntimings [ms]: {timings}"
    )


def _pictures(result, cloud, out: Path) -> None:
    from towelsim.planners import viz

    written = [
        viz.plot_wrinkles(result, out / "wrinkles.png"),
        viz.plot_grasp_on_image(result, cloud, out / "grasp_image.png"),
    ]
    for path in written:
        print(f"wrote {path}", file=sys.stderr)
