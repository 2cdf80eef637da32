"""How many solver iterations does a step of the intersection-free drop take? (issue 39: the
budget ``PhysicsConfig.ipc_max_iterations``)

A pile of the convergence benchmark (``--condition``, ``--seed``: its kind of pile is the
seed's in the set) is dropped towel by towel as its drop does it (each towel until it is
slow, ``TowelScene.run_until_still``), with no iteration budget, recording per step the
most iterations any island's solve took and the step's wall time. ``--pile-towels``,
``--scene`` and ``--towel`` make another pile than the seed's kind (a 20-towel basket);
``--towels N`` stops after the first N towels' drops;
``--checkpoint PATH`` starts from a drop saved after some towels (``settle_pile``'s
checkpoint, as ``bench convergence`` leaves one in ``DIR/piles/``) and ``--steps K`` then
takes only the next towel's first K steps (a stalled drop takes minutes a step).

Printed per towel: the median, 99th percentile and largest iterations per step, and the
median and largest wall time; ``--out`` writes every step as JSON.

    MUJOCO_GL=egl python -m towelsim.experiments.studies.drop_iterations \\
        --condition uniform_10mm --seed 5007 --towels 2 --out drop_iterations.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--condition", default="uniform_10mm", help="a convergence condition")
    parser.add_argument("--seed", type=int, default=5007, help="a pile of the set (5000 on)")
    parser.add_argument("--towels", type=int, default=2, help="towels to drop (from the first)")
    parser.add_argument("--pile-towels", type=int, default=None, help="the pile's towels")
    parser.add_argument("--scene", default=None, help="the pile's scene (table, basket)")
    parser.add_argument("--towel", default=None, help="the pile's towel kind")
    parser.add_argument("--checkpoint", type=Path, default=None, help="a saved drop to start from")
    parser.add_argument(
        "--steps", type=int, default=None, help="with --checkpoint: the next towel's first K steps"
    )
    parser.add_argument("--out", type=Path, default=None, help="every step, as JSON")


def _pile_config(condition: str, seed: int, towels=None, scene=None, towel=None):
    """The benchmark's pile (``bench_convergence.pile_config``) with the iteration budget
    lifted, so that the study sees how many iterations each step takes."""
    from towelsim.experiments.bench import bench_convergence as bc

    cfg = bc.pile_config(condition, seed, towels, scene, towel)
    physics = dataclasses.replace(cfg.physics, ipc_max_iterations=None)
    return dataclasses.replace(cfg, physics=physics)


class StepRecorder:
    """Stands in for the scene's stability monitor (``TowelScene.monitor``), which the scene
    calls after every step: records the step, then checks it as the monitor does."""

    def __init__(self, monitor):
        self.monitor = monitor
        self.max_iterations = None
        self.towel = -1
        self.rows: list[dict] = []
        self._last = time.perf_counter()

    def check_step(self, data) -> None:
        now = time.perf_counter()
        self.rows.append(
            {
                "towel": self.towel,
                "t": round(data.time, 4),
                "iterations": int(data.solver_niter[: max(1, data.nisland)].max()),
                "wall_s": round(now - self._last, 4),
            }
        )
        self._last = now

    def check(self, data, active_vertices) -> None:
        self.monitor.check(data, active_vertices)

    def sync(self, data) -> None:
        self.monitor.sync(data)

    def start(self, towel: int) -> None:
        self.towel, self._last = towel, time.perf_counter()


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from towelsim.errors import ConfigError
    from towelsim.world import build_scene

    if args.steps is not None and args.checkpoint is None:
        raise ConfigError("--steps needs --checkpoint (a drop saved after some towels)")
    cfg = _pile_config(args.condition, args.seed, args.pile_towels, args.scene, args.towel)
    scene = build_scene(cfg)
    first = 0
    if args.checkpoint is not None:
        scene.load(args.checkpoint)
        scene.drop_top = scene.settle_info.get("drop_top")
        first = len(scene.in_pile)
    last = first + 1 if args.checkpoint is not None else min(args.towels, cfg.num_towels)
    scene.set_sleep(False)
    recorder = scene.monitor = StepRecorder(scene.monitor)
    s = cfg.settle
    with scene.intersection_free():
        for i in range(first, last):
            scene.place(i, scene.drop_pose(i))
            recorder.start(i)
            if args.steps is not None:
                scene.step(args.steps)
            else:
                scene.run_until_still(
                    s.drop_speed, s.drop_window, s.drop_min_time, s.drop_max_time, towels=[i]
                )
            mine = [r for r in recorder.rows if r["towel"] == i]
            its = np.array([r["iterations"] for r in mine])
            walls = np.array([r["wall_s"] for r in mine])
            print(
                f"towel {i}: {len(mine)} steps, iterations median {np.median(its):.0f}, "
                f"p99 {np.percentile(its, 99):.0f}, max {its.max()}; wall median "
                f"{np.median(walls):.3f} s, max {walls.max():.2f} s",
                flush=True,
            )
    rows = recorder.rows
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        record = {"condition": args.condition, "seed": args.seed, "steps": rows}
        args.out.write_text(json.dumps(record) + "\n")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run(parser.parse_args())


if __name__ == "__main__":
    raise SystemExit(main())
