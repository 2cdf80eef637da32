"""``towelsim bench agreement``: does a fast physics preset measure what the reference does?

The honesty guard of the physics throughput work. For each seeded pile (built and settled
under the reference preset), a chain of tries is run *paired*: from the same pile state,
the same camera noise and therefore the same planned grasp, the try is executed once under
the fast preset and once under the reference; the chain then continues from the
reference's outcome. It prints, per try, GN and wall time under both, and then

* the share of tries with identical GN (target ≥ 90 %),
* the GN = 0/1/2 shares under each preset (no systematic shift),
* the median wall time per try under each, and their ratio.

Presets that change the towel mesh cannot share a pile state; for those the tries are
unpaired (the same seeds, built separately), and only the shares and times compare.
Runs on one core.

``--lever NAME`` measures one solver lever on top of ``--fast`` (:data:`LEVERS`: pyramidal
cones, ``impratio`` 1, a 10 ms step, CG capped at 20 iterations), e.g. ``--fast coarse
--reference coarse --lever pyramidal`` asks whether ``coarse`` with pyramidal cones
measures what ``coarse`` does. Each row also says whether either try caught cloth (pinch
model): tries that caught nothing under both agree trivially.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

#: Solver levers that ``--lever`` applies to the ``--fast`` preset's physics.
LEVERS: dict[str, dict] = {
    "pyramidal": {"cone": "pyramidal"},
    "impratio1": {"impratio": 1.0},
    "step10ms": {"timestep": 0.010},
    "cg20": {"iterations": 20},
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from towelsim.sim import presets

    parser.add_argument("--fast", choices=presets.names(), default="fast")
    parser.add_argument("--reference", choices=presets.names(), default="reference")
    parser.add_argument("--scene", default="table")
    parser.add_argument("--towel", default="square_towel")
    parser.add_argument("--towels", type=int, default=5, help="towels per pile")
    parser.add_argument("--piles", type=int, default=4)
    parser.add_argument("--tries", type=int, default=5, help="tries per pile")
    parser.add_argument("--planner", default="convex_wrinkle")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--lever", choices=sorted(LEVERS), default=None)
    parser.add_argument("--out", type=Path, default=None, help="write the rows as JSON here")


def run(args: argparse.Namespace) -> int:
    import mujoco
    from towelsim.experiments.bench_physics import pin_one_core

    from towelsim.sim import presets

    pin_one_core()
    fast, ref = presets.get_preset(args.fast), presets.get_preset(args.reference)
    if args.lever is not None:
        fast = with_lever(fast, args.lever)
    paired = fast.mesh_spacing == ref.mesh_spacing
    print(
        f"# towelsim bench agreement: {fast.name} vs {ref.name}, {args.scene}, {args.towel}, "
        f"{args.towels} towels, {args.piles} piles x {args.tries} tries, "
        f"{'paired' if paired else 'unpaired (different mesh)'}, MuJoCo {mujoco.__version__}"
    )
    print(
        "pile | try | towels | GN fast | GN ref | failure fast | failure ref | wall fast | wall ref"
    )
    rows = []
    for p in range(args.piles):
        seed = args.seed + p
        if paired:
            rows += paired_chain(args, seed, fast, ref)
        else:
            rows += _unpaired(args, seed, fast, ref)
    summary = summarize(rows)
    _print_summary(summary, fast.name, ref.name)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"rows": rows, "summary": summary}, indent=2) + "\n")
    return 0


def with_lever(preset, lever: str):
    """``preset`` with one of :data:`LEVERS` applied to its physics (named ``preset+lever``)."""
    import dataclasses

    physics = dataclasses.replace(preset.physics, **LEVERS[lever])
    return dataclasses.replace(preset, name=f"{preset.name}+{lever}", physics=physics)


def _runner(scene, preset, planner: str):
    """The runner of ``preset`` on ``scene`` (whose physics is already the preset's)."""
    from towelsim.runs.stack import StackSpec, build

    c = scene.cfg
    spec = StackSpec.from_preset(
        preset,
        scene=c.scene,
        towel=c.towel,
        num_towels=c.num_towels,
        seed=c.seed,
        planner=planner,
    )
    return build(spec, scene=scene).runner


def paired_try(scene, preset, planner: str, seed: int, k: int):
    """One try of ``planner`` on ``scene`` as it is, under ``preset``'s physics and pick
    settings, with camera noise seeded by (seed, k) so that two presets see the same cloud."""
    import numpy as np

    scene.set_physics(preset.physics)
    scene.set_sleep(bool(scene.settle_info.get("settled", True)))
    runner = _runner(scene, preset, planner)
    runner.rng = np.random.default_rng([seed, k, 7])  # the same camera noise for both
    try:
        return runner.one_try(k)
    finally:
        runner.camera.close()


def paired_chain(args, seed: int, fast, ref) -> list[dict]:
    """On one pile built under ``ref``, each try once under ``fast`` and once under ``ref``
    from the same state; the chain goes on from ``ref``'s outcome. ``args`` gives scene,
    towel, towels, tries and planner."""
    from towelsim.sim.scene import make_pile

    scene = make_pile(
        ref.scene_config(
            scene=args.scene, towel=args.towel, num_towels=args.towels, seed=seed, robot=True
        )
    )
    rows = []
    for k in range(args.tries):
        if not scene.in_pile:
            break
        start, info = scene.snapshot(), dict(scene.settle_info)
        a = paired_try(scene, fast, args.planner, seed, k)
        scene.restore(start)
        scene.settle_info = info
        b = paired_try(scene, ref, args.planner, seed, k)  # the chain continues from here
        rows.append(_row(seed, k, a, b))
    return rows


def _unpaired(args, seed: int, fast, ref) -> list[dict]:
    from towelsim.sim.scene import make_pile

    records = {}
    for preset in (fast, ref):
        scene = make_pile(
            preset.scene_config(
                scene=args.scene, towel=args.towel, num_towels=args.towels, seed=seed, robot=True
            )
        )
        records[preset.name] = []
        for k in range(args.tries):
            if not scene.in_pile:
                break
            records[preset.name].append(paired_try(scene, preset, args.planner, seed, k))
    pairs = zip(records[fast.name], records[ref.name], strict=False)
    return [_row(seed, k, a, b) for k, (a, b) in enumerate(pairs)]


def _row(seed: int, k: int, a, b) -> dict:
    row = {
        "pile": seed,
        "try": k,
        "towels": b.towels_before,
        "gn_fast": a.gn,
        "gn_ref": b.gn,
        "failure_fast": a.failure,
        "failure_ref": b.failure,
        "wall_fast": a.wall_s,
        "wall_ref": b.wall_s,
        "caught": bool(a.captured or b.captured or a.pinched_after_close or b.pinched_after_close),
    }
    print(" | ".join(str(v) for v in row.values()), flush=True)
    row["phases_fast"], row["phases_ref"] = a.phase_wall_s, b.phase_wall_s
    row["detail_fast"], row["detail_ref"] = a.detail, b.detail
    return row


def summarize(rows: list[dict]) -> dict:
    """Agreement, GN shares and wall times of the paired (or matched) tries."""
    from towelsim.robot.outcome import gn_column

    n = len(rows)
    if n == 0:
        return {"tries": 0}

    def shares(key: str) -> dict[str, float]:
        return {str(g): sum(gn_column(r[key]) == g for r in rows) / n for g in (0, 1, 2)}

    wall_fast = statistics.median(r["wall_fast"] for r in rows)
    wall_ref = statistics.median(r["wall_ref"] for r in rows)
    caught = [r for r in rows if r.get("caught")]
    same = [gn_column(r["gn_fast"]) == gn_column(r["gn_ref"]) for r in caught]
    return {
        "tries": n,
        "identical_gn": sum(gn_column(r["gn_fast"]) == gn_column(r["gn_ref"]) for r in rows) / n,
        "caught_tries": len(caught),
        "identical_gn_caught": sum(same) / len(same) if same else None,
        "shares_fast": shares("gn_fast"),
        "shares_ref": shares("gn_ref"),
        "median_wall_fast_s": round(wall_fast, 2),
        "median_wall_ref_s": round(wall_ref, 2),
        "speedup": round(wall_ref / wall_fast, 2) if wall_fast > 0 else None,
        "when": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }


def _print_summary(summary: dict, fast: str, ref: str) -> None:
    if not summary.get("tries"):
        print("no tries")
        return
    s = summary
    print(
        f"identical GN: {s['identical_gn']:.0%} of {s['tries']} tries; GN 0/1/2 shares "
        f"{fast} {_fmt(s['shares_fast'])}, {ref} {_fmt(s['shares_ref'])}; median wall per try "
        f"{s['median_wall_fast_s']} s vs {s['median_wall_ref_s']} s ({s['speedup']}x)"
    )
    if s.get("caught_tries"):
        print(
            f"tries where either caught cloth: {s['caught_tries']}; identical GN among them "
            f"{s['identical_gn_caught']:.0%}"
        )


def _fmt(shares: dict) -> str:
    return "/".join(f"{v:.0%}" for v in shares.values())
