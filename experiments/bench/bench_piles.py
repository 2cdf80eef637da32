"""``towelsim bench piles``: do the piles look like laundry? Statistics per pile generator.

For each generator (:data:`GENERATORS`: ``predeform``, today's isometric pre-deformation;
``hang``, the pre-deformed towel hung from a seeded vertex and dropped,
``towelsim.sim.hang``), seeded piles of each size in both scenes are built (through the
pile cache) and seen by the D435 as the tries see them. Per pile:

* ``visible_towels``: towels of which the camera sees at least ``--visible-area`` of
  cloth (segmentation rendering; each pixel's area from its depth);
* ``top_towel_roi_share``: the share of the ROI's pixels covered by the towel the camera
  sees most of;
* ``height_per_towel_mm``: the settled pile's height over its towels;
* ``folds``: fold lines of the cloth meshes that the camera sees (ground truth:
  ``towelsim.sim.pile_stats``, edges bent more than 60 degrees, a line of two or more,
  seen when one of its edges' midpoints is within 1.5 cm of the depth image);
* ``candidates``: the convex-wrinkle planner's candidate wrinkles on the frame (segments
  of at least its candidate minimum with a convex point);
* ``wall_s``: the pile's drop and settle, wall time (``None`` for a cached pile).

It writes ``piles.json`` (``{"default": NAME, "generators": {NAME: {"basket/20": {...}}}}``,
medians over seeds; the rows per pile under ``"piles"``) and ``piles.png`` (the camera's
picture of one pile per generator and scene, side by side).

    towelsim bench piles --seeds 3 --workers 2 --out experiments/results/piles
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from pathlib import Path

import numpy as np

from towelsim.presets import GENERATORS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenes", default="basket,table", help="comma-separated scenes")
    parser.add_argument("--sizes", default="5,10,20", help="towels per pile")
    parser.add_argument("--towel", default="towel")
    parser.add_argument(
        "--generators", default=",".join(GENERATORS), help="comma-separated pile generators"
    )
    parser.add_argument("--seeds", type=int, default=3, help="seeded piles per scene and size")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--physics", default="coarse")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument(
        "--visible-area", type=float, default=10.0, help="cm² of a towel seen to count it"
    )
    parser.add_argument("--cache", type=Path, default=None, help="pile cache (default: none)")
    parser.add_argument("--out", type=Path, default=Path("experiments/results/piles"))
    parser.add_argument("--json", type=Path, default=None, help="default: OUT/piles.json")
    parser.add_argument("--quiet", action="store_true")


def run(args: argparse.Namespace) -> int:
    from towelsim.commands import writable_dir
    from towelsim.errors import ConfigError
    from towelsim.runs.executors import map_unordered

    generators = args.generators.split(",")
    unknown = [g for g in generators if g not in GENERATORS]
    if unknown or args.seeds < 1 or args.workers < 1 or args.visible_area <= 0:
        raise ConfigError(
            f"--generators from {GENERATORS} (got {unknown or 'ok'}), --seeds and --workers "
            ">= 1, --visible-area > 0"
        )
    sizes = _positive_ints(args.sizes, "--sizes")
    writable_dir(args.out)
    seeds = np.random.SeedSequence([args.seed, 28]).generate_state(args.seeds)
    jobs = [
        ({"generator": g, "scene": s, "towels": n, "seed": int(seed)}, args)
        for g, s, n, seed in itertools.product(generators, args.scenes.split(","), sizes, seeds)
    ]
    jobs.sort(key=lambda j: -j[0]["towels"])  # the long ones first
    rows, started = [], time.perf_counter()
    for row in map_unordered(pile_row, jobs, args.workers):
        rows.append(row)
        if not args.quiet:
            print(json.dumps({k: v for k, v in row.items() if k != "picture"}), flush=True)
    summary = summarise(rows, generators)
    summary["settings"] = {
        "command": " ".join(getattr(args, "_argv", [])),
        "physics": args.physics,
        "towel": args.towel,
        "seeds": args.seeds,
        "seed": args.seed,
        "visible_area_cm2": args.visible_area,
        "wall_s_this_run": round(time.perf_counter() - started, 1),
    }
    out = args.json or args.out / "piles.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    pictures = {(r["generator"], r["scene"], r["towels"]): r.pop("picture") for r in rows}
    summary["piles"] = sorted(rows, key=lambda r: (r["generator"], r["scene"], r["towels"]))
    out.write_text(json.dumps(summary, indent=1) + "\n")
    figure(pictures, generators, args.out / "piles.png")
    if not args.quiet:
        print(json.dumps({k: v for k, v in summary.items() if k != "piles"}, indent=1))
    return 0


def scene_config(generator: str, scene: str, towel: str, towels: int, seed: int, physics: str):
    """The ``SceneConfig`` of one pile of ``generator``."""
    from towelsim.presets import get_preset

    return get_preset(physics).scene_config(
        generator, scene=scene, towel=towel, num_towels=towels, seed=seed
    )


def pile_row(pile: dict, args) -> dict:
    """Build (or load) one pile and measure it from the camera."""
    from towelsim.envs.pile_cache import PileSource

    from towelsim import planners
    from towelsim.errors import SimulationUnstableError
    from towelsim.sensing.sensor import D435
    from towelsim.sim import pile_stats

    cfg = scene_config(
        pile["generator"], pile["scene"], args.towel, pile["towels"], pile["seed"], args.physics
    )
    source = PileSource(args.cache)
    t0 = time.perf_counter()
    try:
        scene = source.get(cfg)
    except SimulationUnstableError as err:  # counted, not measured: the bench goes on
        return {**pile, "unstable": str(err), "wall_s": None, "picture": None}
    wall = None if source.hits else round(time.perf_counter() - t0, 1)
    camera = D435(scene.model)
    frame = camera.capture(scene.data, np.random.default_rng([pile["seed"], 28]))
    exact = camera.render_depth(scene.data)
    seg = camera.render_segmentation(scene.data, {t.flex_id: i for i, t in enumerate(scene.towels)})
    k = frame.intrinsics
    # each pixel's area on a surface facing the camera at its depth
    pixel_area = np.where(exact > 0, (exact / k.fx) * (exact / k.fy), 0.0)
    areas = np.bincount(seg.ravel(), weights=pixel_area.ravel(), minlength=len(scene.towels) + 1)
    seen = areas[1:] * 1e4  # cm²
    in_roi = scene.layout.roi.contains(frame.camera.to_world(_deproject(exact, k))).reshape(
        exact.shape
    )
    top = int(np.argmax(seen)) + 1
    share = float((seg[in_roi] == top).sum() / max(in_roi.sum(), 1))
    folds = 0
    for i in scene.in_pile:
        v = scene.vertices(i)
        edges = pile_stats.bent_edges(v, scene.triangles(i))
        for line in pile_stats.fold_lines(edges):
            mid = 0.5 * (v[edges[line, 0]] + v[edges[line, 1]])
            cam = frame.camera.to_camera(mid)
            folds += bool(pile_stats.visible(cam, exact, k.project, 0.015).any())
    planner = planners.get("convex_wrinkle")
    grasp = planner.plan(frame.roi_cloud(scene.layout.roi), frame.camera)
    analysis = grasp.debug.get("analysis")
    candidates = 0 if analysis is None else candidate_count(analysis)
    height = scene.pile_top() - scene.layout.support_height
    picture = None
    if pile["seed"] == _first_seed(args):
        picture = camera.render_rgb(scene.data)
    camera.close()
    return {
        **pile,
        "visible_towels": int((seen >= args.visible_area).sum()),
        "top_towel_roi_share": round(share, 3),
        "height_per_towel_mm": round(1e3 * height / pile["towels"], 2),
        "folds": folds,
        "candidates": int(candidates),
        "wall_s": wall,
        "picture": picture,
    }


def candidate_count(analysis) -> int:
    """Algorithm 2's candidate wrinkles: segments of at least the candidate minimum of
    points with a convex point (``towelsim.planners.convex_wrinkle.candidate_wrinkle``
    picks the best of them)."""
    sizes = np.bincount(analysis.labels)
    convex = np.bincount(analysis.labels, weights=analysis.convex_point, minlength=len(sizes))
    return int(np.sum((sizes >= analysis.candidate_min) & (convex > 0)))


def _first_seed(args) -> int:
    return int(np.random.SeedSequence([args.seed, 28]).generate_state(1)[0])


def _deproject(depth: np.ndarray, k) -> np.ndarray:
    from towelsim.sensing.sensor import deproject

    return deproject(depth, k).reshape(-1, 3)


def summarise(rows: list[dict], generators: list[str]) -> dict:
    """Medians over seeds per generator, scene and size, in the issue's keys; a pile that
    went unstable while it was built is counted (``unstable``) and measured in none."""
    out = {}
    for g in generators:
        cells = {}
        for scene, n in sorted({(r["scene"], r["towels"]) for r in rows if r["generator"] == g}):
            cell = [r for r in rows if (r["generator"], r["scene"], r["towels"]) == (g, scene, n)]
            sub = [r for r in cell if "unstable" not in r]
            if not sub:
                cells[f"{scene}/{n}"] = {"piles": 0, "unstable": len(cell)}
                continue
            walls = [r["wall_s"] for r in sub if r["wall_s"] is not None]
            cells[f"{scene}/{n}"] = {
                "visible_towels_median": _median(r["visible_towels"] for r in sub),
                "top_towel_roi_share_median": _median(r["top_towel_roi_share"] for r in sub),
                "height_per_towel_mm": _median(r["height_per_towel_mm"] for r in sub),
                "folds_per_frame": float(np.mean([r["folds"] for r in sub])),
                "candidates_per_frame": float(np.mean([r["candidates"] for r in sub])),
                "wall_s_median": _median(walls) if walls else None,
                "piles": len(sub),
                "unstable": len(cell) - len(sub),
            }
        out[g] = cells
    return {"default": default_generator(), "generators": out}


def default_generator() -> str:
    """The pile generator of the default preset."""
    from towelsim.presets import get_preset

    return get_preset().generator


def _median(values) -> float:
    return float(np.median(list(values)))


def figure(pictures: dict, generators: list[str], path: Path) -> Path | None:
    """The camera's picture of the largest pile per generator and scene, side by side."""
    from towelsim.reporting.figures import _pyplot

    keys = [k for k, v in pictures.items() if v is not None]
    if not keys:
        return None
    scenes = sorted({k[1] for k in keys})
    plt = _pyplot()
    fig, axes = plt.subplots(
        len(scenes),
        len(generators),
        figsize=(5 * len(generators), 3.3 * len(scenes)),
        squeeze=False,
    )
    for r, scene in enumerate(scenes):
        for c, g in enumerate(generators):
            ax = axes[r, c]
            ax.axis("off")
            mine = [k for k in keys if k[0] == g and k[1] == scene]
            if not mine:
                continue
            key = max(mine, key=lambda k: k[2])
            image = pictures[key]
            h, w = image.shape[:2]
            ax.imshow(image[h // 10 : -h // 10, w // 6 : -w // 6])
            ax.set_title(f"{g}: {scene}, {key[2]} towels", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _positive_ints(text: str, what: str) -> list[int]:
    """Comma-separated integers >= 1 of an option (``what`` names it in the error)."""
    from towelsim.errors import ConfigError

    try:
        values = [int(v) for v in text.split(",")]
    except ValueError:
        raise ConfigError(f"{what} takes comma-separated integers, got {text!r}") from None
    if any(v < 1 for v in values):
        raise ConfigError(f"{what} must be >= 1, got {text!r}")
    return values
