"""Frame strips of one successful and one failed try for the README.

    MUJOCO_GL=egl python -m towelsim.experiments.studies.pick_strips --out docs/images

Success: a grasp across the crease of a folded square towel (GN = 1). Failure: a grasp at
the centre of the same towel lying flat, the paper's "flat top" failure (GN = 0). Both on
the table, with the UR5e, at the default physics settings and grasp model (the pinch: the
success is carried to the table's carry point beside it before GN is read); the known
cases are those of ``tests/test_pinch.py`` (``towelsim.known_cases``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from towelsim.known_cases import ACROSS, DOWN, crease_edge, lay_flat, lay_folded
from towelsim.robot.grasp import PickConfig, Picker
from towelsim.sensing.video import SideCamera
from towelsim.sim.scene import SceneConfig
from towelsim.world import build_scene


def record(case: str, out: Path) -> str:
    scene = build_scene(SceneConfig(scene="table", towel="square_towel", num_towels=1, robot=True))
    if case == "success":
        lay_folded(scene, [0])
        target = crease_edge(scene)
    else:
        lay_flat(scene)
        target = [0.0, 0.0, scene.layout.support_height + 0.003]
    picker = Picker(scene, PickConfig(resettle=False))
    # the table's middle and the carry point beside the near edge both in view
    camera = SideCamera(
        scene.model, scene.data, [0.2, -0.3, 1.0], distance=1.4, azimuth=30.0, elevation=-15.0
    )
    picker.observer = camera
    result = picker.pick(target, DOWN, ACROSS)
    camera.save_strip(out / f"pick_{case}.png", count=6)
    camera.close()
    return f"{case}: GN = {result.gn} ({result.failure.value})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/images"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for case in ("success", "failure"):
        print(record(case, args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
