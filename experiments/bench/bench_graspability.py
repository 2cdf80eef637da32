"""``towelsim bench graspability``: what each planner chooses, labelled by the simulator.

Planner accuracy without the slow, noisy end-to-end try. Seeded piles are built (both
scenes, both towel kinds, 5-20 towels; each settled pile cached under ``--cache``), and
each pile is then emptied the way the paper's protocol empties it: a D435 frame, every
planner's grasp on that frame, then the top towel (the one with the highest vertex; the
rule does not depend on any planner, so every planner sees the same frames) is taken out
and the pile settles again, down to ``--min-towels``. A pile of *n* towels gives *n* frames
at its default; ``--piles`` sets how many piles of each size.

Each grasp is labelled by :mod:`towelsim.robot.graspability`: the pads placed where the pick
would put them (the TCP ``PickConfig.depth`` past the grasp point), open to the grasp's
width, and the pinch model's capture test on the pile as it lies: one towel between them
is a ``hit`` (GN = 1 by geometry), several a ``double``, none a ``miss`` (a planner's
``NoGrasp`` is a miss too, counted apart as ``no_grasp``). The label is also taken with
the tips at the depths of ``--depths``: how far a grasp may go before it holds a second
towel.

Per planner it reports hit, double and miss rates with Wilson 95 % intervals, and for each
pair of planners the paired difference of hit rates on the same frames (clustered by
pile: frames of one pile are not independent). It writes, under ``--out``:

* ``frames.jsonl.gz``: one row per frame, every planner's grasp and labels (while the run
  goes on, ``frames.jsonl``, appended pile by pile: an interrupted run resumes);
* ``graspability.json`` (``{"frames", "planners": {NAME: {"hit", "double", "miss", ...}}}``,
  the intervals, the paired differences, the depth profile, per scene) and
  ``graspability.md``;
* ``heatmap.png``: for the first pile of each scene and towel kind, where each planner
  grasps over ``--draws`` camera-noise draws of its first frame, over its depth image.

``--agreement RUN`` instead compares the label with the end-to-end tries of a run of
``towelsim reproduce`` or ``compare``: each pile of the run is built again, the first try's
grasp is labelled, and the label is set against what the try's pads caught
(``agreement.json``). The planner is run again on the try's first frame (the same camera
seed) to check that the pile and frame are the run's.

    towelsim bench graspability --workers 2
    towelsim bench graspability --agreement experiments/results/compare_pinch_coarse_5towels
"""

from __future__ import annotations

import argparse
import collections
import gzip
import itertools
import json
import os
import time
from pathlib import Path

import numpy as np

from towelsim.presets import GENERATORS, get_preset
from towelsim.world import make_pile

#: the label's outcomes (``towelsim.robot.graspability``)
OUTCOMES = ("hit", "double", "miss")
FRAMES = "frames.jsonl"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--piles",
        default="5:30,10:20,20:8",
        help="piles built (each emptied) per size, SIZE:COUNT,... (a pile of n towels gives "
        "n frames; the default, 510)",
    )
    parser.add_argument("--scenes", default="basket,table", help="scenes, cycled over piles")
    parser.add_argument(
        "--towel-kinds", default="towel,square_towel", help="towel kinds, cycled over piles"
    )
    parser.add_argument(
        "--min-towels", type=int, default=1, help="take frames until this many towels are left"
    )
    parser.add_argument("--physics", default="coarse")
    parser.add_argument(
        "--generator",
        choices=GENERATORS,
        default=None,
        help="how the towels are crumpled (towelsim bench piles; default: the scenes' own)",
    )
    parser.add_argument("--planners", default="", help="comma-separated (default: all registered)")
    parser.add_argument(
        "--depths", default="0,2.5,5,10,15,20", help="pad tip depths past the grasp point, mm"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument(
        "--draws", type=int, default=24, help="camera-noise draws per heat-map frame"
    )
    parser.add_argument(
        "--cache",
        type=Path,
        default=None,
        help="where settled piles are kept between runs (default: ~/.cache/towelsim/piles)",
    )
    parser.add_argument("--out", type=Path, default=Path("experiments/results/graspability"))
    parser.add_argument(
        "--json", type=Path, default=None, help="the summary JSON (default: OUT/graspability.json)"
    )
    parser.add_argument(
        "--agreement", type=Path, default=None, help="a reproduce/compare run to check against"
    )
    parser.add_argument(
        "--agreement-piles", type=int, default=25, help="with --agreement: piles rebuilt"
    )
    parser.add_argument(
        "--planner-map",
        default="",
        help="with --agreement: OLD=NEW,... replans a run's planner OLD with the registered "
        "NEW (the run's planner config, where the default has changed since)",
    )
    parser.add_argument("--quiet", action="store_true")


def run(args: argparse.Namespace) -> int:
    from towelsim.commands import writable_dir
    from towelsim.errors import ConfigError

    names = _planner_names(args.planners)
    depths = [float(d) for d in args.depths.split(",")]
    if args.min_towels < 1 or args.workers < 1 or args.draws < 0 or args.agreement_piles < 1:
        raise ConfigError("--min-towels, --workers, --agreement-piles >= 1, --draws >= 0")
    if any(d < 0 for d in depths):
        raise ConfigError(f"--depths must be >= 0 mm, got {args.depths}")
    writable_dir(args.out)
    if args.cache is None:
        from towelsim.envs.pile_cache import default_directory

        args.cache = default_directory()
    if args.agreement is not None:
        return agreement(args, depths)
    plan = pile_plan(args)
    done = _done_piles(args.out)
    _same_run(args, names, depths, resuming=bool(done))
    todo = [p for p in plan if p["pile"] not in done]
    log = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    log(
        f"# towelsim bench graspability: {len(plan)} piles ({len(done)} done), planners "
        f"{', '.join(names)}, physics {args.physics}, min towels {args.min_towels}"
    )
    started = time.perf_counter()
    heat_keys = _heat_piles(plan)
    jobs = [(p, names, depths, args, p["pile"] in heat_keys) for p in todo]
    jobs.sort(key=lambda job: -job[0]["size"])  # the long ones first: the workers end together
    from towelsim.runs.executors import map_unordered

    for rows in map_unordered(pile_frames, jobs, args.workers):
        _append(args.out, rows)
        first = rows[0] if rows else None
        if first is not None:
            hits = {n: sum(r["planners"][n]["label"] == "hit" for r in rows) for n in names}
            log(
                f"pile {first['pile']}: {first['scene']} {first['towel']} {first['size']} "
                f"towels, {len(rows)} frames, hits {hits}, "
                f"{time.perf_counter() - started:.0f} s"
            )
    rows = read_frames(args.out)
    summary = summarise(rows, names, depths)
    from towelsim.reporting.mesh import mesh_record

    summary["mesh"] = mesh_record(args.physics)
    summary["settings"] = {
        "command": " ".join(getattr(args, "_argv", [])),
        "physics": args.physics,
        "generator": args.generator or get_preset(args.physics).generator,
        "scenes": args.scenes,
        "towel_kinds": args.towel_kinds,
        "piles": args.piles,
        "min_towels": args.min_towels,
        "seed": args.seed,
        "depths_mm": depths,
    }
    summary["wall_s_this_run"] = round(time.perf_counter() - started, 1)
    _write_json(args.json or args.out / "graspability.json", summary)
    (args.out / "graspability.md").write_text(markdown(summary))
    heat = sorted(args.out.glob("heat_*.npz"))
    if heat:
        heatmap(heat, args.out / "heatmap.png")
    pictures = sorted(args.out.glob("pic_*.npz"))
    if pictures:
        mistakes(pictures, names, args.out / "mistakes.png")
    _compress(args.out)
    log(markdown(summary))
    return 0


def _same_run(args, names: list[str], depths: list[float], resuming: bool) -> None:
    """Record what decides the frames and labels (``OUT/run.json``); a run resumed into an
    ``--out`` that holds frames of other settings is refused, naming them."""
    from towelsim.errors import ConfigError

    identity = {
        "planners": names,
        "piles": args.piles,
        "scenes": args.scenes,
        "towel_kinds": args.towel_kinds,
        "physics": args.physics,
        "generator": args.generator or get_preset(args.physics).generator,
        "min_towels": args.min_towels,
        "seed": args.seed,
        "depths_mm": depths,
    }
    path = Path(args.out) / "run.json"
    if resuming and path.exists():
        saved = json.loads(path.read_text())
        differ = sorted(k for k in identity if saved.get(k) != identity[k])
        if differ:
            raise ConfigError(
                f"{args.out} holds frames of other settings ({', '.join(differ)}); "
                "use another --out or the same options"
            )
    _write_json(path, identity)


# -- the piles -------------------------------------------------------------------------
def pile_plan(args) -> list[dict]:
    """The piles of the run: for each size of ``--piles``, its count of piles, cycled over
    scene x towel kind, each with its own seed (a size's seeds do not depend on the
    others' counts)."""
    from towelsim.errors import ConfigError

    combos = list(itertools.product(args.scenes.split(","), args.towel_kinds.split(",")))
    plan = []
    for part in args.piles.split(","):
        try:
            size, count = (int(v) for v in part.split(":"))
        except ValueError:
            raise ConfigError(f"--piles takes SIZE:COUNT,..., got {args.piles!r}") from None
        if size < 1 or count < 1:
            raise ConfigError(f"--piles: sizes and counts must be >= 1, got {part!r}")
        seeds = np.random.SeedSequence([args.seed, 24, size]).generate_state(count)
        for j, (scene, towel) in zip(range(count), itertools.cycle(combos)):
            plan.append(
                {
                    "pile": len(plan),
                    "scene": scene,
                    "towel": towel,
                    "size": size,
                    "seed": int(seeds[j]),
                }
            )
    return plan


def _heat_piles(plan: list[dict]) -> set[int]:
    """The first pile of each scene and towel kind: their first frames get a heat map."""
    first: dict = {}
    for p in plan:
        first.setdefault((p["scene"], p["towel"]), p["pile"])
    return set(first.values())


def pile_frames(pile: dict, names: list[str], depths: list[float], args, heat: bool) -> list:
    """Build (or load) one pile and label every planner's grasp on each of its frames."""
    from towelsim.envs.pile_cache import PileSource

    from towelsim import planners
    from towelsim.errors import SimulationUnstableError
    from towelsim.runs.stack import StackSpec, build

    spec = StackSpec.from_preset(
        args.physics,
        scene=pile["scene"],
        towel=pile["towel"],
        num_towels=pile["size"],
        seed=pile["seed"],
        generator=args.generator,
    )
    t0 = time.perf_counter()
    source = PileSource(args.cache)
    scene = source.get(spec.scene)
    build_s = 0.0 if source.hits else time.perf_counter() - t0
    stack = build(spec, scene=scene, planner=planners.get(names[0]))
    camera = stack.runner.camera
    objs = {n: planners.get(n) for n in names}
    rows = []
    try:
        for k in itertools.count():
            if len(scene.in_pile) < args.min_towels:
                break
            rng = np.random.default_rng([pile["seed"], k, 24])
            t0 = time.perf_counter()
            frame = camera.capture(scene.data, rng)
            cloud = frame.roi_cloud(scene.layout.roi)
            row = {
                **pile,
                "frame": k,
                "towels_in_pile": len(scene.in_pile),
                "pile_height_mm": round(1e3 * (scene.pile_top() - scene.layout.support_height), 1),
                "planners": {
                    n: label_plan(p, cloud, frame.camera, scene, spec.pick, depths)
                    for n, p in objs.items()
                },
            }
            if k == 0:
                _picture_frame(args.out, pile, row, frame, scene, camera)
            if heat and k == 0:
                _heat_frame(args.out, pile, frame, scene, camera, objs, args.draws)
            row["label_s"] = round(time.perf_counter() - t0, 3)
            rows.append(row)
            if len(scene.in_pile) <= args.min_towels:
                break
            t0 = time.perf_counter()
            scene.park(top_towel(scene))
            scene.settle()
            row["resettle_s"] = round(time.perf_counter() - t0, 3)
    except SimulationUnstableError as err:  # counted; the pile's frames so far are kept
        if rows:
            rows[-1]["unstable"] = str(err)
    finally:
        stack.close()
    if rows:
        rows[0]["build_s"] = round(build_s, 1)
    return rows


def top_towel(scene) -> int:
    """The towel with the highest vertex: the one the pile loses next (a rule that no
    planner's choice enters, so every planner sees the same frames)."""
    return max(scene.in_pile, key=lambda i: float(scene.vertices(i)[:, 2].max()))


def label_plan(planner, cloud, camera, scene, pick, depths: list[float]) -> dict:
    """Plan on ``cloud`` and label the grasp (at the pick's depth and at ``depths``)."""
    from towelsim.robot.graspability import label_depths

    t0 = time.perf_counter()
    grasp = planner.plan(cloud, camera)
    plan_ms = round(1e3 * (time.perf_counter() - t0), 1)
    if not grasp.ok:
        return {"label": "miss", "no_grasp": grasp.reason, "towels": [], "plan_ms": plan_ms}
    at = [pick.depth, *(1e-3 * d for d in depths)]
    labels = label_depths(
        scene, grasp.position, grasp.approach, grasp.closing_direction(), grasp.width, at, pick
    )
    label = labels[float(pick.depth)]
    return {
        "label": label.outcome,
        "towels": list(label.towels),
        "top": top_towel(scene),
        "position": [round(float(v), 4) for v in grasp.position],
        "closing": [round(float(v), 4) for v in grasp.closing_direction()],
        "width": round(float(grasp.width), 4),
        "depths": {f"{d:g}": len(labels[1e-3 * d].towels) for d in depths},
        "plan_ms": plan_ms,
    }


# -- agreement with end-to-end tries -------------------------------------------------------
def agreement(args, depths: list[float]) -> int:
    """Label the first try of each pile of a reproduce/compare run against its outcome."""
    from towelsim import planners
    from towelsim.robot.graspability import label_depths
    from towelsim.runs import checkpoint
    from towelsim.runs.runfiles import read_tries
    from towelsim.runs.stack import build
    from towelsim.runs.study import ExperimentSpec

    run_dir = args.agreement
    mapping = dict(pair.split("=", 1) for pair in args.planner_map.split(",") if pair)
    _planner_names(",".join(mapping.values()))
    identity = checkpoint.read_json(run_dir / "run.json")["identity"]
    specs = [ExperimentSpec(**e) for e in identity["experiments"]]
    first = {}
    for rec in read_tries(run_dir):
        if rec["try_index"] == 0 and not rec.get("refilled_before"):
            first[rec["experiment_key"]] = rec
    by_pile = collections.defaultdict(list)
    for s in specs:
        if s.key in first:
            by_pile[(s.scene, s.towel, s.towels, s.physics, s.pile_seed)].append(s)
    rows = []
    for n, group in enumerate(by_pile.values()):
        if n >= args.agreement_piles:
            break
        stack_spec = group[0].stack()
        scene = make_pile(stack_spec.scene)
        for s in group:
            rec = first[s.key]
            stack = build(s.stack(), scene=scene, rng=np.random.default_rng(s.camera_seed))
            attempt = stack.runner.start_try(0)
            replanner = planners.get(mapping.get(s.planner, s.planner))
            again = replanner.plan(attempt.cloud, attempt.camera)
            stack.close()
            g = rec.get("grasp") or {}
            row = {
                "experiment": s.key,
                "planner": s.planner,
                "gn": rec["gn"],
                "failure": rec["failure"],
                "captured": len(rec.get("captured") or []),
                "replanned_with": mapping.get(s.planner, s.planner),
            }
            if not g.get("ok"):
                rows.append({**row, "label": "miss", "same_grasp": not again.ok})
                continue
            same = again.ok and np.allclose(again.position, g["position"], atol=1e-6)
            closing = _closing(g, attempt.camera.rotation[:, 0])
            at = [stack_spec.pick.depth, *(1e-3 * d for d in depths)]
            labels = label_depths(
                scene, g["position"], g["approach"], closing, g["width"], at, stack_spec.pick
            )
            rows.append(
                {
                    **row,
                    "label": labels[float(stack_spec.pick.depth)].outcome,
                    "label_towels": list(labels[float(stack_spec.pick.depth)].towels),
                    "depths": {f"{d:g}": len(labels[1e-3 * d].towels) for d in depths},
                    "same_grasp": bool(same),
                }
            )
            if not args.quiet:
                print(json.dumps(rows[-1]), flush=True)
    out = {
        "command": " ".join(getattr(args, "_argv", [])),
        "run": str(run_dir),
        **agreement_summary(rows, depths),
        "rows": rows,
    }
    _write_json(args.out / "agreement.json", out)
    print(json.dumps({k: v for k, v in out.items() if k != "rows"}, indent=1))
    return 0


def agreement_summary(rows: list[dict], depths: list[float]) -> dict:
    """The label (at the pick's depth, and at each of ``depths``) against what each try's
    pads caught: the table of pairs and how many agree."""

    def table(label_of):
        t = collections.Counter((label_of(r), _caught(r)) for r in rows)
        return {
            "label_vs_caught": {f"{a} / {b}": c for (a, b), c in sorted(t.items())},
            "agree": sum(c for (a, b), c in t.items() if a == b),
        }

    def at(depth):
        def label_of(r):
            k = r.get("depths", {}).get(depth, 0)
            return "miss" if k == 0 else "hit" if k == 1 else "double"

        return label_of

    return {
        "tries": len(rows),
        "same_grasp": sum(r["same_grasp"] for r in rows),
        **table(lambda r: r["label"]),
        "by_depth_mm": {f"{d:g}": table(at(f"{d:g}")) for d in depths},
    }


def _caught(row: dict) -> str:
    """What the try's pads caught, in the label's terms."""
    n = row["captured"]
    return "miss" if n == 0 else "hit" if n == 1 else "double"


def _closing(g: dict, camera_x: np.ndarray) -> np.ndarray:
    """The closing direction of a logged grasp: its angle ``w`` about the approach, from
    the camera's x axis (in the world, as the planners measure it)."""
    from towelsim.planners.base import Grasp

    return Grasp(
        position=np.asarray(g["position"]),
        approach=np.asarray(g["approach"]),
        w=float(g["w"]),
        width=float(g["width"]),
        planner=g.get("planner", ""),
        camera_x=np.asarray(camera_x, dtype=float),
    ).closing_direction()


# -- the summary ---------------------------------------------------------------------------
def summarise(rows: list[dict], names: list[str], depths: list[float]) -> dict:
    """Counts, Wilson intervals, paired differences (by pile) and the depth profile."""
    from towelsim.reporting.stats import paired_difference, wilson

    def counts(subset, name):
        c = collections.Counter(r["planners"][name]["label"] for r in subset)
        out = {o: c.get(o, 0) for o in OUTCOMES}
        out["no_grasp"] = sum("no_grasp" in r["planners"][name] for r in subset)
        return out

    n = len(rows)
    planners_out = {}
    for name in names:
        c = counts(rows, name)
        planners_out[name] = {
            **c,
            **({f"{o}_rate": wilson(c[o], n).to_dict() for o in OUTCOMES} if n else {}),
            "depths": {f"{d:g}": _depth_counts(rows, name, f"{d:g}") for d in depths},
            "plan_ms_median": (
                float(np.median([r["planners"][name]["plan_ms"] for r in rows])) if n else None
            ),
        }
    piles = sorted({r["pile"] for r in rows})

    def per_pile(name):
        hits = [
            sum(r["planners"][name]["label"] == "hit" for r in rows if r["pile"] == p)
            for p in piles
        ]
        tries = [sum(r["pile"] == p for r in rows) for p in piles]
        return hits, tries

    paired = {}
    for a, b in itertools.combinations(names, 2):
        (ha, ta), (hb, tb) = per_pile(a), per_pile(b)
        paired[f"{b} - {a}"] = paired_difference(ha, ta, hb, tb).to_dict()
    by_scene = {}
    for key in sorted({(r["scene"], r["towel"]) for r in rows}):
        subset = [r for r in rows if (r["scene"], r["towel"]) == key]
        by_scene[" / ".join(key)] = {
            "frames": len(subset),
            **{name: counts(subset, name) for name in names},
        }
    label_s = [r["label_s"] for r in rows]
    resettle = [r["resettle_s"] for r in rows if "resettle_s" in r]
    build = [r["build_s"] for r in rows if "build_s" in r]
    return {
        "frames": n,
        "piles": len(piles),
        "planners": planners_out,
        "paired_hit_difference": paired,
        "by_scene": by_scene,
        "unstable": sum("unstable" in r for r in rows),
        "seconds": {
            "frame_median": float(np.median(label_s)) if label_s else None,
            "resettle_median": float(np.median(resettle)) if resettle else None,
            "pile_build_total": round(float(np.sum(build)), 1),
            "total": round(float(np.sum(label_s) + np.sum(resettle) + np.sum(build)), 1),
        },
    }


def _depth_counts(rows, name, depth) -> dict:
    c = collections.Counter()
    for r in rows:
        p = r["planners"][name]
        k = p["depths"][depth] if "depths" in p else 0
        c["miss" if k == 0 else "hit" if k == 1 else "double"] += 1
    return {o: c.get(o, 0) for o in OUTCOMES}


def markdown(s: dict) -> str:
    from towelsim.reporting.mesh import heading_lines

    lines = [
        f"# Graspability: {s['frames']} frames from {s['piles']} piles",
        "",
        *heading_lines(s.get("mesh")),
        "Label at the pick's depth (hit: one towel between the pads; double: several; "
        "miss: none or no grasp). Rates with Wilson 95 % intervals.",
        "",
        "| planner | hit | double | miss (no grasp) | hit rate | double rate | plan ms (median) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, p in s["planners"].items():
        hr, dr = p.get("hit_rate"), p.get("double_rate")
        lines.append(
            f"| {name} | {p['hit']} | {p['double']} | {p['miss']} ({p['no_grasp']}) | "
            f"{_pct(hr)} | {_pct(dr)} | {p['plan_ms_median']:.0f} |"
        )
    lines += ["", "Paired difference of hit rates (same frames, clustered by pile):", ""]
    lines += [f"- {k}: {_pt(v)}" for k, v in s["paired_hit_difference"].items()]
    depths = next(iter(s["planners"].values()))["depths"]
    lines += ["", "Hit / double / miss with the pad tips at other depths past the grasp point:"]
    lines += ["", "| planner | " + " | ".join(f"{d} mm" for d in depths) + " |"]
    lines += ["|---|" + "---|" * len(depths)]
    for name, p in s["planners"].items():
        cells = [f"{v['hit']} / {v['double']} / {v['miss']}" for v in p["depths"].values()]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "By scene and towel kind (hit / double / miss):", ""]
    names = list(s["planners"])
    lines += ["| scene / towel | frames | " + " | ".join(names) + " |"]
    lines += ["|---|---|" + "---|" * len(names)]
    for key, v in s["by_scene"].items():
        cells = [f"{v[n]['hit']} / {v[n]['double']} / {v[n]['miss']}" for n in names]
        lines.append(f"| {key} | {v['frames']} | " + " | ".join(cells) + " |")
    sec = s["seconds"]
    lines += [
        "",
        f"Seconds: {sec['frame_median']} per frame (median: picture, planners and labels), "
        f"{sec['resettle_median']} per re-settle (median), {sec['pile_build_total']} building "
        f"piles, {sec['total']} in all; unstable piles: {s['unstable']}.",
        "",
    ]
    return "\n".join(lines)


def _pct(i: dict | None) -> str:
    if not i:
        return "-"
    return f"{100 * i['estimate']:.1f} % [{100 * i['low']:.1f}, {100 * i['high']:.1f}]"


def _pt(i: dict) -> str:
    return f"{100 * i['estimate']:+.1f} pt [{100 * i['low']:+.1f}, {100 * i['high']:+.1f}]"


# -- the heat map ----------------------------------------------------------------------------
def _heat_frame(out: Path, pile: dict, frame, scene, camera, objs: dict, draws: int) -> None:
    """Where each planner grasps on ``draws`` noise draws of this pile's first picture."""
    rng = np.random.default_rng([pile["seed"], 99])
    hits: dict[str, list] = {n: [] for n in objs}
    for _ in range(draws):
        f = camera.capture(scene.data, rng)
        cloud = f.roi_cloud(scene.layout.roi)
        for n, p in objs.items():
            g = p.plan(cloud, f.camera)
            if g.ok:
                uv = f.intrinsics.project(f.camera.to_camera(np.asarray(g.position)[None]))[0]
                hits[n].append([float(uv[0]), float(uv[1])])
    depth = np.where(frame.depth > 0, frame.depth, np.nan).astype(np.float16)
    Path(out).mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        out / f"heat_{pile['pile']:03d}.npz",
        depth=depth,
        title=f"{pile['scene']} {pile['towel']} {pile['size']} towels (pile {pile['pile']})",
        **{f"uv_{n}": np.asarray(v, dtype=float).reshape(-1, 2) for n, v in hits.items()},
    )


def _picture_frame(out: Path, pile: dict, row: dict, frame, scene, camera) -> None:
    """The first frame of a pile as towel ids, with each planner's pads, for
    :func:`mistakes` (deleted once the figure is drawn)."""
    seg = camera.render_segmentation(scene.data, {t.flex_id: i for i, t in enumerate(scene.towels)})
    pads = {}
    for n, p in row["planners"].items():
        if "position" in p:
            centre = np.asarray(p["position"])
            half = 0.5 * p["width"] * np.asarray(p["closing"])
            world = np.stack([centre - half, centre + half])
            pads[n] = frame.intrinsics.project(frame.camera.to_camera(world))
    Path(out).mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        out / f"pic_{pile['pile']:03d}.npz",
        seg=seg,
        meta=json.dumps(
            {
                "title": f"{pile['scene']} {pile['towel']} {row['towels_in_pile']} towels "
                f"(pile {pile['pile']})",
                "labels": {n: [p["label"], p["towels"]] for n, p in row["planners"].items()},
            }
        ),
        **{f"pads_{n}": uv for n, uv in pads.items()},
    )


def mistakes(paths: list[Path], names: list[str], path: Path, per_outcome: int = 3) -> Path:
    """Typical doubles and misses of the first planner (and hits, for contrast): each
    pile's first frame as towel ids (one colour per towel), the pads as two squares."""
    from towelsim.reporting.figures import _grid, _pyplot

    name = "convex_wrinkle" if "convex_wrinkle" in names else names[0]
    by_outcome: dict[str, list] = {o: [] for o in ("double", "miss", "hit")}
    for p in paths:
        with np.load(p) as f:
            meta = json.loads(str(f["meta"]))
            outcome = meta["labels"][name][0]
            if len(by_outcome[outcome]) < per_outcome:
                pads = f[f"pads_{name}"] if f"pads_{name}" in f.files else None
                by_outcome[outcome].append((f["seg"], pads, meta))
    chosen = [(o, e) for o, es in by_outcome.items() for e in es]
    plt = _pyplot()
    if chosen:
        fig, axes = _grid(plt, len(chosen), 4.6, 3.4, columns=3)
        for ax, (outcome, (seg, pads, meta)) in zip(axes, chosen, strict=False):
            shown = np.ma.masked_equal(seg.astype(float), 0)
            ax.imshow(shown, cmap="tab20", vmin=1, vmax=20, interpolation="nearest")
            towels = meta["labels"][name][1]
            if pads is not None:
                ax.plot(pads[:, 0], pads[:, 1], "s-", color="black", ms=6, lw=1.5)
                c = pads.mean(axis=0)
                ax.set_xlim(c[0] - 110, c[0] + 110)
                ax.set_ylim(c[1] + 80, c[1] - 80)
            ax.set_title(f"{outcome}: towels {towels}\n{meta['title']}", fontsize=8)
            ax.set_xticks([])
            ax.set_yticks([])
        fig.suptitle(f"{name}: the pads (black) over the towels (one colour each)", fontsize=10)
        fig.tight_layout()
        fig.savefig(path, dpi=90)
        plt.close(fig)
    for p in paths:
        p.unlink()
    return path


def heatmap(paths: list[Path], path: Path) -> Path:
    """One panel per heat frame: depth image, and each planner's grasps as a density."""
    from towelsim.reporting.figures import _grid, _pyplot

    plt = _pyplot()
    fig, axes = _grid(plt, len(paths), 6.5, 4.2, columns=2)
    colours = ["tab:red", "tab:cyan", "tab:green", "tab:orange", "white", "tab:purple"]
    markers = ["o", "s", "^", "D", "v", "P"]
    for ax, p in zip(axes, paths, strict=False):
        with np.load(p) as f:
            depth = f["depth"].astype(float)
            names = [k[3:] for k in f.files if k.startswith("uv_")]
            every = [f[f"uv_{n}"] for n in names if len(f[f"uv_{n}"])]
            x0, y0, x1, y1 = 0, 0, depth.shape[1], depth.shape[0]
            if every:  # the region the grasps fall in, with a margin
                uv = np.concatenate(every)
                x0, y0 = np.maximum(uv.min(axis=0).astype(int) - 120, 0)
                x1, y1 = np.minimum(uv.max(axis=0).astype(int) + 120, (x1, y1))
            window = depth[y0:y1, x0:x1]
            lo, hi = np.nanpercentile(window, [2, 98]) if np.isfinite(window).any() else (0, 1)
            if every:  # colours spread over the pile's depths: those where grasps fall
                at = depth[
                    np.clip(uv[:, 1].astype(int), 0, depth.shape[0] - 1),
                    np.clip(uv[:, 0].astype(int), 0, depth.shape[1] - 1),
                ]
                if np.isfinite(at).any():
                    lo, hi = np.nanmin(at) - 0.005, np.nanmax(at) + 0.03
            ax.imshow(depth, cmap="gray_r", vmin=lo, vmax=hi)
            ax.set_xlim(x0, x1)
            ax.set_ylim(y1, y0)
            for i, n in enumerate(names):
                colour, marker = colours[i % len(colours)], markers[i % len(markers)]
                uv = f[f"uv_{n}"]
                if len(uv):
                    ax.scatter(
                        uv[:, 0],
                        uv[:, 1],
                        s=40,
                        alpha=0.6,
                        color=colour,
                        marker=marker,
                        edgecolors="black",
                        linewidths=0.5,
                        label=f"{n} ({len(uv)})",
                    )
            ax.set_title(str(f["title"]), fontsize=9)
            ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(
        "Where each planner grasps over camera-noise draws of one frame (depth: near is dark)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=75)
    plt.close(fig)
    for p in paths:
        p.unlink()
    return path


# -- files -------------------------------------------------------------------------------------
def read_frames(out: Path) -> list[dict]:
    """The frames recorded so far (the plain log while a run goes on, else the gzip)."""
    plain, packed = Path(out) / FRAMES, Path(out) / f"{FRAMES}.gz"
    rows = []
    for path, opener in ((packed, gzip.open), (plain, open)):
        if path.exists():
            with opener(path, "rt") as f:
                rows += [json.loads(line) for line in f if line.strip()]
    return sorted(rows, key=lambda r: (r["pile"], r["frame"]))


def _done_piles(out: Path) -> set[int]:
    return {r["pile"] for r in read_frames(out)}


def _append(out: Path, rows: list[dict]) -> None:
    with open(Path(out) / FRAMES, "a") as f:
        f.write("".join(json.dumps(r) + "\n" for r in rows))
        f.flush()
        os.fsync(f.fileno())


def _compress(out: Path) -> None:
    """Fold the plain log into ``frames.jsonl.gz`` (deterministic: no time stamp)."""
    plain = Path(out) / FRAMES
    if not plain.exists():
        return
    rows = read_frames(out)
    tmp = Path(out) / f".{FRAMES}.gz.tmp"
    with open(tmp, "wb") as raw, gzip.GzipFile(fileobj=raw, mode="wb", mtime=0) as f:
        f.write("".join(json.dumps(r) + "\n" for r in rows).encode())
    os.replace(tmp, Path(out) / f"{FRAMES}.gz")
    plain.unlink()


def _write_json(path: Path, data) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(data, indent=1) + "\n")


def _planner_names(text: str) -> list[str]:
    from towelsim import planners
    from towelsim.errors import ConfigError

    names = [n for n in text.split(",") if n] or planners.names()
    unknown = [n for n in names if n not in planners.names()]
    if unknown:
        raise ConfigError(f"unknown planner(s) {unknown}; registered: {planners.names()}")
    return names
