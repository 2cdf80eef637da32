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

``--releases DIR`` compares two MuJoCo releases instead of two presets (run it once under
each, in two virtual environments, with the same DIR and arguments). Each pile is built
once, by the first release to need it, and written as a *portable* pile
(:mod:`towelsim.sim.portable`: joint positions and velocities, no plastic state);
every release loads that file, times ``--rest-steps`` steps of the settled pile (the cost
per step) and runs its chain of ``--tries`` tries from it, with the camera noise seeded
by (pile, try), and writes ``DIR/mujoco-<version>.json``. Once two releases' files are in
DIR it prints, per pile and try, both GN, and the agreement, GN shares and costs, and
writes ``DIR/summary.json``. The first try of each pile is paired exactly (the same pile
state, the same cloud, so the same planned grasp unless the renderer differs); later
tries of a chain follow each release's own outcomes.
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
    from towelsim import presets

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
    parser.add_argument(
        "--releases",
        type=Path,
        default=None,
        metavar="DIR",
        help="compare MuJoCo releases on the portable piles in DIR (run once per release)",
    )
    parser.add_argument(
        "--mesh-spacing",
        type=float,
        default=None,
        help="with --releases: the towel mesh (m) instead of the preset's",
    )
    parser.add_argument(
        "--part",
        default=None,
        help="with --releases: name this run's record mujoco-<version>-<part>.json, so that "
        "several processes can share the piles (the comparison pools a release's parts)",
    )
    parser.add_argument(
        "--rest-steps",
        type=int,
        default=100,
        help="with --releases: steps of each settled pile timed for the cost per step",
    )


def run(args: argparse.Namespace) -> int:
    import mujoco
    from towelsim.experiments.bench.bench_physics import pin_one_core

    from towelsim import presets

    pin_one_core()
    if args.releases is not None:
        return releases(args)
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
    from towelsim.world import make_pile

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
    from towelsim.world import make_pile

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


# -- two MuJoCo releases on the same portable piles ---------------------------------------------
def releases(args: argparse.Namespace) -> int:
    """``--releases DIR``: this release's tries on the portable piles in DIR, then the
    comparison with another release's file there, if one is."""
    import dataclasses

    import mujoco

    from towelsim import presets

    preset = presets.get_preset(args.reference)
    if args.mesh_spacing is not None:
        preset = dataclasses.replace(
            preset,
            name=f"{preset.name}@{args.mesh_spacing * 1000:g}mm",
            mesh_spacing=args.mesh_spacing,
        )
    out: Path = args.releases
    out.mkdir(parents=True, exist_ok=True)
    version = mujoco.__version__
    print(
        f"# towelsim bench agreement --releases: MuJoCo {version}, {preset.name}, {args.scene}, "
        f"{args.towel}, {args.towels} towels, {args.piles} piles x {args.tries} tries"
    )
    print("pile | try | towels | GN | failure | caught | wall s | sim s")
    rows, steps = [], []
    for p in range(args.piles):
        seed = args.seed + p
        scene = _portable_pile(out, preset, args, seed)
        steps.append(_time_steps(scene, args.rest_steps))
        rows += _release_chain(scene, preset, args, seed)
    record = {
        "mujoco": version,
        "preset": preset.name,
        "mesh_spacing": preset.mesh_spacing,
        "args": {k: str(v) for k, v in vars(args).items() if k != "func"},
        "step_s": steps,
        "rows": rows,
        "when": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }
    name = f"mujoco-{version}" + (f"-{args.part}" if args.part else "")
    (out / f"{name}.json").write_text(json.dumps(record, indent=2) + "\n")
    records = release_records(out)
    if len(records) >= 2:
        mine = records.pop(version)
        summary = compare_releases(records[sorted(records, key=_release)[-1]], mine)
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        _print_release_summary(summary)
    return 0


def release_records(out: Path) -> dict[str, dict]:
    """Every release's record in ``out``, a release's parts pooled (rows and step times)."""
    pooled: dict[str, dict] = {}
    for f in sorted(out.glob("mujoco-*.json")):
        rec = json.loads(f.read_text())
        if rec["mujoco"] not in pooled:
            pooled[rec["mujoco"]] = {**rec, "rows": [], "step_s": []}
        pooled[rec["mujoco"]]["rows"] += rec["rows"]
        pooled[rec["mujoco"]]["step_s"] += rec["step_s"]
    return pooled


def _portable_pile(out: Path, preset, args, seed: int):
    """The pile of ``seed``, loaded from its portable file (built and written first if
    missing), so every release starts from the same geometry."""
    from towelsim.sim.portable import load_geometry, save_geometry
    from towelsim.world import build_scene, make_pile

    cfg = preset.scene_config(
        scene=args.scene, towel=args.towel, num_towels=args.towels, seed=seed, robot=True
    )
    path = out / f"pile_{seed}.npz"
    if not path.exists():
        save_geometry(make_pile(cfg), path)
    scene = build_scene(cfg)
    load_geometry(scene, path)
    return scene


def _time_steps(scene, n: int) -> float | None:
    """Median wall time of one step of the settled pile as it is (s), over ``n`` steps
    from a snapshot that is then restored."""
    if n <= 0:
        return None
    start, times = scene.snapshot(), []
    for _ in range(n):
        t0 = time.perf_counter()
        scene.step(1)
        times.append(time.perf_counter() - t0)
    scene.restore(start)
    return statistics.median(times)


def _release_chain(scene, preset, args, seed: int) -> list[dict]:
    rows = []
    for k in range(args.tries):
        if not scene.in_pile:
            break
        r = paired_try(scene, preset, args.planner, seed, k)
        row = {
            "pile": seed,
            "try": k,
            "towels": r.towels_before,
            "gn": r.gn,
            "failure": r.failure,
            "caught": bool(r.captured or r.pinched_after_close),
            "wall_s": r.wall_s,
            "sim_s": r.sim_time_s,
            "grasp": r.grasp,
            "warnings": r.mujoco_warnings,
        }
        print(" | ".join(str(row[c]) for c in list(row)[:8]), flush=True)
        row["phases"] = r.phase_wall_s
        rows.append(row)
    return rows


def _grasp(row: dict) -> dict | None:
    """The planned grasp of a row without the planner's timings."""
    g = row.get("grasp")
    return None if g is None else {k: v for k, v in g.items() if k != "timings_ms"}


def _release(version: str) -> tuple[int, ...]:
    return tuple(int(p) for p in version.split(".") if p.isdigit())


def compare_releases(one: dict, other: dict) -> dict:
    """Paired rows of two releases' records (matched by pile and try) and their agreement;
    ``old`` is the earlier release."""
    from towelsim.robot.outcome import gn_column

    old, new = sorted((one, other), key=lambda r: _release(r["mujoco"]))
    a = {(r["pile"], r["try"]): r for r in old["rows"]}
    b = {(r["pile"], r["try"]): r for r in new["rows"]}
    keys = sorted(set(a) & set(b))
    first = [k for k in keys if k[1] == 0]

    def agreement(ks) -> dict:
        caught = [k for k in ks if a[k]["caught"] or b[k]["caught"]]
        same = [gn_column(a[k]["gn"]) == gn_column(b[k]["gn"]) for k in ks]
        same_caught = [gn_column(a[k]["gn"]) == gn_column(b[k]["gn"]) for k in caught]
        return {
            "tries": len(ks),
            "identical_gn": sum(same) / len(same) if same else None,
            "caught_either": len(caught),
            "caught_both": sum(a[k]["caught"] and b[k]["caught"] for k in ks),
            "identical_gn_caught": sum(same_caught) / len(same_caught) if same_caught else None,
            "same_grasp": sum(_grasp(a[k]) == _grasp(b[k]) for k in ks),
        }

    def shares(rows: dict, ks) -> dict:
        n = max(len(ks), 1)
        caught = sum(rows[k]["caught"] for k in ks)
        gn = {str(g): sum(gn_column(rows[k]["gn"]) == g for k in ks) for g in (0, 1, 2)}
        return {"caught": caught, "gn": gn, "caught_share": caught / n}

    def cost(rec: dict, ks) -> dict:
        rows = {(r["pile"], r["try"]): r for r in rec["rows"]}
        steps = [s for s in rec["step_s"] if s is not None]
        sims = [rows[k]["wall_s"] / rows[k]["sim_s"] for k in ks if rows[k].get("sim_s")]
        return {
            "step_ms_median": round(1000 * statistics.median(steps), 2) if steps else None,
            "try_s_median": round(statistics.median(rows[k]["wall_s"] for k in ks), 2)
            if ks
            else None,
            "wall_per_sim_s_median": round(statistics.median(sims), 2) if sims else None,
        }

    return {
        "old": old["mujoco"],
        "new": new["mujoco"],
        "preset": new["preset"],
        "mesh_spacing": new["mesh_spacing"],
        "all_tries": agreement(keys),
        "first_tries": agreement(first),
        "shares": {
            old["mujoco"]: shares(a, keys),
            new["mujoco"]: shares(b, keys),
        },
        "cost": {old["mujoco"]: cost(old, keys), new["mujoco"]: cost(new, keys)},
        "pairs": [
            {
                "pile": k[0],
                "try": k[1],
                "gn_old": a[k]["gn"],
                "gn_new": b[k]["gn"],
                "caught_old": a[k]["caught"],
                "caught_new": b[k]["caught"],
            }
            for k in keys
        ],
    }


def _print_release_summary(s: dict) -> None:
    for pair in s["pairs"]:
        print(
            f"pile {pair['pile']} try {pair['try']}: GN {pair['gn_old']} ({s['old']}) / "
            f"{pair['gn_new']} ({s['new']}), caught {pair['caught_old']} / {pair['caught_new']}"
        )
    for name in ("first_tries", "all_tries"):
        g = s[name]
        if not g["tries"]:
            continue
        caught = g["identical_gn_caught"]
        print(
            f"{name.replace('_', ' ')}: {g['tries']} paired, identical GN {g['identical_gn']:.0%}"
            f"; caught cloth under either release {g['caught_either']} (both "
            f"{g['caught_both']}), identical GN among them "
            f"{'-' if caught is None else f'{caught:.0%}'}; same planned grasp {g['same_grasp']}"
        )
    for version, sh in s["shares"].items():
        c = s["cost"][version]
        print(
            f"MuJoCo {version}: caught {sh['caught']}, GN 0/1/2+ "
            f"{'/'.join(str(v) for v in sh['gn'].values())}; step {c['step_ms_median']} ms, "
            f"try {c['try_s_median']} s, wall per simulated s {c['wall_per_sim_s_median']}"
        )
