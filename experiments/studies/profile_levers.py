"""Each physics lever alone, measured (the tables of BENCHMARKS.md, physics throughput).

Two measurements, both from the same state for every lever:

* ``steps PILE.npz``: the cost per step of a settled pile (a file saved by
  ``TowelScene.save`` or ``towelsim bench pick --pile-dir``), with MuJoCo's stage timers::

      python -m towelsim.experiments.studies.profile_levers steps PILE.npz --scene basket \\
          --towel towel --towels 20

  With ``--remesh MM``, instead of the levers: the pile awake as it is and mapped onto
  uniform ``MM`` towels, what the same pile would cost per step at that mesh
  (``--portable --preset coarse`` for a portable 5 cm pile).

* ``tries``: one paired try per seeded pile under each lever alone (same pile, same camera
  noise, same grasp), its GN and wall time::

      python -m towelsim.experiments.studies.profile_levers tries --scene table \\
          --towel square_towel --towels 2 --seeds 0 1

Run it pinned to one core (``taskset -c 1``); the figures are for ratios within one run.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

STAGES = ("POSITION", "POS_COLLISION", "POS_MAKE", "CONSTRAINT")


def _levers():
    from towelsim.presets import REFERENCE
    from towelsim.robot.grasp import PickConfig
    from towelsim.sim.scene import PhysicsConfig

    r = REFERENCE
    return {
        "reference": r,
        "cg_tol_1e-4": dataclasses.replace(r, physics=PhysicsConfig(tolerance=1e-4)),
        "cg_20_iterations": dataclasses.replace(r, physics=PhysicsConfig(iterations=20)),
        "sleep": dataclasses.replace(r, physics=PhysicsConfig(sleep_tolerance=0.1)),
        "kinematic_approach+empty_lift": dataclasses.replace(
            r, pick=PickConfig(approach_clearance=0.02, empty_lift_window=0.1)
        ),
        "freeze_8cm": dataclasses.replace(r, pick=PickConfig(freeze_depth=0.08)),
        "timestep_10ms": dataclasses.replace(r, physics=PhysicsConfig(timestep=0.01)),
    }


def profile_steps(scene, steps: int) -> dict:
    """Mean wall ms per step, contacts, CG iterations (the most of any island) and stage
    times over ``steps`` steps."""
    import mujoco
    import numpy as np

    d = scene.data
    mujoco.set_mjcb_time(time.perf_counter)
    try:
        for t in d.timer:
            t.duration, t.number = 0.0, 0
        iterations, contacts = [], []
        t0 = time.perf_counter()
        for _ in range(steps):
            scene.step(1)
            iterations.append(int(d.solver_niter[: max(1, d.nisland)].max()))  # per island
            contacts.append(int(d.ncon))
        wall = (time.perf_counter() - t0) / steps
    finally:
        mujoco.set_mjcb_time(None)
    row = {
        "ms_per_step": round(1e3 * wall, 1),
        "contacts": int(np.mean(contacts)),
        "cg_iterations": round(float(np.mean(iterations)), 1),
    }
    for stage in STAGES:
        timer = d.timer[getattr(mujoco.mjtTimer, f"mjTIMER_{stage}")]
        row[stage.lower()] = round(1e3 * timer.duration / steps, 1)
    return row


def steps_command(args) -> None:
    import numpy as np

    from towelsim.presets import get_preset
    from towelsim.sim.portable import load_geometry
    from towelsim.sim.scene import PhysicsConfig
    from towelsim.world import build_scene

    preset = get_preset(args.preset)
    cfg = preset.scene_config(
        scene=args.scene, towel=args.towel, num_towels=args.towels, seed=args.seed, robot=True
    )
    scene = build_scene(cfg)
    if args.portable:
        load_geometry(scene, args.pile)
    else:
        scene.load(args.pile)
    tops = np.array([scene.vertices(i)[:, 2].max() for i in scene.in_pile])
    print(
        f"pile {1e2 * (tops.max() - scene.layout.support_height):.1f} cm high; towel tops "
        f"below the pile's (cm): {np.round(np.sort(tops.max() - tops) * 1e2, 1).tolist()}"
    )
    if args.remesh:
        _remeshed(scene, cfg, preset.physics, args)
        return
    start = scene.snapshot()
    cases = [
        ("reference", PhysicsConfig(), None, False),
        ("CG tolerance 1e-4", PhysicsConfig(tolerance=1e-4), None, False),
        ("CG 20 iterations", PhysicsConfig(iterations=20), None, False),
        ("freeze > 8 cm below the top", PhysicsConfig(), 0.08, False),
        ("CG 1e-4 + freeze", PhysicsConfig(tolerance=1e-4), 0.08, False),
        ("sleeping pile", PhysicsConfig(sleep_tolerance=0.1), None, True),
        ("pyramidal cones", PhysicsConfig(cone="pyramidal", impratio=1.0), None, False),
    ]
    for label, physics, freeze, sleep in cases:
        scene.restore(start)
        scene.set_physics(physics)
        if freeze is not None:
            top = scene.pile_top() - freeze
            deep = [i for i in scene.in_pile if scene.vertices(i)[:, 2].max() < top]
            scene.freeze(deep)
            label += f" ({len(deep)}/{len(scene.in_pile)} frozen)"
        scene.set_sleep(sleep)
        if sleep:
            scene.step(12)  # the pile falls asleep after mjMINAWAKE quiet steps
        print(label, profile_steps(scene, args.steps), flush=True)
        scene.unfreeze()


def _remeshed(scene, cfg, physics, args) -> None:
    """The pile awake under ``physics`` as it is, then mapped onto uniform towels of each
    spacing of ``--remesh`` (each fine vertex placed by barycentric interpolation on the
    towel's own triangles, :meth:`TowelMesh.positions_at`, at rest): the cost per step of
    a pile at that mesh, read on the same shape (a pile dropped at that mesh would have its
    own; this one is not settled at it, so CG may run to its cap)."""
    import dataclasses

    from towelsim.sim.towel_mesh import TowelMesh
    from towelsim.world import build_scene

    scene.set_physics(physics)
    scene.set_sleep(False)
    print(f"as loaded: {scene.model.nflexvert} vertices", profile_steps(scene, args.steps))
    for mm in args.remesh:
        fine = build_scene(dataclasses.replace(cfg, mesh_spacing=mm / 1e3))
        for i in scene.in_pile:
            coarse = TowelMesh.from_triangles(scene.towels[i].flat, scene.triangles(i))
            fine.place(i, coarse.positions_at(scene.vertices(i), fine.towels[i].flat))
        fine.set_physics(physics)
        fine.set_sleep(False)
        start = fine.snapshot()
        print(
            f"mapped onto {mm:g} mm towels: {fine.model.nflexvert} vertices",
            profile_steps(fine, args.steps),
            flush=True,
        )
        for cm in args.freeze or ():
            fine.restore(start)
            top = fine.pile_top() - cm / 1e2
            deep = [i for i in fine.in_pile if fine.vertices(i)[:, 2].max() < top]
            fine.freeze(deep)
            print(
                f"  and the towels {cm:g} cm below the top frozen ({len(deep)} of "
                f"{len(fine.in_pile)})",
                profile_steps(fine, args.steps),
                flush=True,
            )
            fine.unfreeze()


def tries_command(args) -> None:
    from towelsim.experiments.bench.bench_agreement import paired_try

    from towelsim.presets import REFERENCE
    from towelsim.world import make_pile

    levers = _levers()
    names = args.levers or list(levers)
    for seed in args.seeds:
        scene = make_pile(
            REFERENCE.scene_config(
                scene=args.scene,
                towel=args.towel,
                num_towels=args.towels,
                seed=seed,
                robot=True,
            )
        )
        start, info = scene.snapshot(), dict(scene.settle_info)
        for name in names:
            scene.restore(start)
            scene.settle_info = dict(info)
            r = paired_try(scene, levers[name], args.planner, seed, 0)
            print(
                f"seed {seed} {name:30s} GN {r.gn} {r.failure:13s} wall {r.wall_s:6.1f} s "
                f"phases {r.phase_wall_s}",
                flush=True,
            )


def main(argv=None) -> int:
    from pathlib import Path

    from towelsim.experiments.bench.bench_physics import pin_one_core

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="mode", required=True)
    for mode in ("steps", "tries"):
        p = sub.add_parser(mode)
        p.add_argument("--scene", default="basket")
        p.add_argument("--towel", default="towel")
        p.add_argument("--towels", type=int, default=20)
        p.add_argument("--planner", default="convex_wrinkle")
    st = sub.choices["steps"]
    st.add_argument("pile", type=Path)
    st.add_argument("--seed", type=int, default=0)
    st.add_argument("--steps", type=int, default=20)
    st.add_argument("--preset", default="reference", help="the physics the pile was built under")
    st.add_argument(
        "--portable", action="store_true", help="PILE is a portable pile (towelsim.sim.portable)"
    )
    st.add_argument(
        "--remesh",
        type=float,
        nargs="+",
        default=None,
        metavar="MM",
        help="instead of the levers: the pile mapped onto uniform MM towels (cost per step)",
    )
    st.add_argument(
        "--freeze",
        type=float,
        nargs="+",
        default=None,
        metavar="CM",
        help="with --remesh: also with the towels whose top lies CM below the pile's frozen",
    )
    tr = sub.choices["tries"]
    tr.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    tr.add_argument("--levers", nargs="+", default=None, choices=list(_levers()))
    args = parser.parse_args(argv)
    if args.mode == "steps" and args.freeze and not args.remesh:
        parser.error("--freeze needs --remesh")
    pin_one_core()
    (steps_command if args.mode == "steps" else tries_command)(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
