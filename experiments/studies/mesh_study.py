"""Does the towel mesh resolution decide whether a grasp holds? Success per mesh spacing.

The paper's wrinkles are "generally less than 20 mm" wide (§3.2), hence its 30 mm opening.
A flex towel can only fold along its mesh edges, so a 3 cm mesh cannot form a 2 cm wrinkle:
the pads of a 30 mm gripper then straddle a broad bump and close on air (the paper's
Figure 7 failure). This study measures that: the same seeded small piles, built at each mesh
spacing, picked with the same planner and physics preset; per try it records GN, the failure
class, the grasp model, the towels caught between the pads at the close, and the pad
opening at the end of the close. Under the ``contact`` model the opening tells whether
cloth was caught (a few millimetres when cloth is pinched between the pads, the finger
stop of 0.5 mm when the pads met through or past the cloth); under the ``pinch`` model
(the default) the pads close to their stop either way, and the towels bound at the close
(``TryRecord.captured``) tell it. Rows written before the grasp model was recorded are
read as ``contact`` rows.

    MUJOCO_GL=egl python -m towelsim.experiments.studies.mesh_study --spacing 0.03 0.02 0.015 \\
        --towels 3 --seeds 0 1 2 3 4 --tries 3 --out experiments/results/mesh_study

One JSON line per try in ``DIR/tries.jsonl`` (appended and flushed; a rerun with the same
DIR skips the piles already done) and ``DIR/summary.md``. The piles run one after another
in this process; to use several cores, start one process per spacing with its own DIR.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from towelsim.sensing.outputs import jsonable


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--spacing", type=float, nargs="+", default=[0.03, 0.02, 0.015])
    parser.add_argument("--scene", default="table")
    parser.add_argument("--towel", default="square_towel")
    parser.add_argument("--towels", type=int, default=3)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--tries", type=int, default=3, help="tries per pile")
    parser.add_argument("--planner", default="convex_wrinkle")
    parser.add_argument("--physics", default="fast")
    parser.add_argument("--out", type=Path, default=Path("out/mesh_study"))


class CloseProbe:
    """A picker observer that keeps the pad opening at the last step of the close."""

    def __init__(self, scene):
        self.scene = scene
        self.opening: float | None = None

    def __call__(self, phase: str) -> None:
        if phase == "close":
            self.opening = float(self.scene.robot.opening(self.scene.data))


def pile_rows(args, spacing: float, seed: int) -> list[dict]:
    """The tries on one seeded pile at one mesh spacing."""
    import dataclasses

    from towelsim.presets import get_preset
    from towelsim.runs.stack import StackSpec, build

    preset = dataclasses.replace(get_preset(args.physics), mesh_spacing=spacing)
    spec = StackSpec.from_preset(
        preset,
        scene=args.scene,
        towel=args.towel,
        num_towels=args.towels,
        seed=seed,
        planner=args.planner,
    )
    t0 = time.perf_counter()
    stack = build(spec)
    pile_s = time.perf_counter() - t0
    scene, runner = stack.scene, stack.runner
    probe = CloseProbe(scene)
    stack.picker.observer = probe
    rows = []
    for k in range(args.tries):
        if not scene.in_pile:
            break
        probe.opening = None
        record = runner.one_try(k)
        rows.append(
            {
                "spacing": spacing,
                "seed": seed,
                "try": k,
                "gn": record.gn,
                "failure": record.failure,
                "grasp_model": record.grasp_model,
                "captured": record.captured,
                "opening_after_close_mm": None
                if probe.opening is None
                else round(1e3 * probe.opening, 2),
                "wall_s": record.wall_s,
                "pile_s": round(pile_s, 1) if k == 0 else None,
                "grasp": None if record.grasp is None else record.grasp["position"],
            }
        )
    runner.camera.close()
    return rows


def done_piles(path: Path) -> set[tuple[float, int]]:
    """(spacing, seed) of the piles the log (plain or packed, ``towelsim.runs.checkpoint``)
    holds."""
    from towelsim.runs.checkpoint import read_text

    keys = set()
    for line in (read_text(path) or "").splitlines():
        if line.strip():
            row = json.loads(line)
            keys.add((row["spacing"], row["seed"]))
    return keys


def _grasp_model(row: dict) -> str:
    """The row's grasp model; rows written before it was recorded are ``contact`` rows."""
    return row.get("grasp_model", "contact")


def caught_cloth(row: dict) -> bool | None:
    """Whether the pads caught cloth at the close: towels bound under the ``pinch`` model,
    more than 2 mm between the pads under ``contact``; ``None`` when the close was not
    reached (no grasp, unreachable)."""
    if _grasp_model(row) == "pinch":
        return bool(row.get("captured"))
    opening = row.get("opening_after_close_mm")
    return None if opening is None else opening > 2.0


def summary(rows: list[dict]) -> str:
    """A markdown table per spacing: GN shares, tries whose pads closed on no cloth
    (``empty_grasp``), success with its interval, cloth caught at the close, speed. The
    median opening is over ``contact`` rows only: under ``pinch`` the pads close to their
    stop whatever lies between them."""
    from towelsim.reporting.stats import wilson

    lines = [
        "| mesh spacing | tries | GN = 0/1/2+ | closed on no cloth | "
        "success (GN = 1), Wilson 95 % | opening after close, median (mm; contact) | "
        "tries that caught cloth at the close | median try (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for spacing in sorted({r["spacing"] for r in rows}, reverse=True):
        sub = [r for r in rows if r["spacing"] == spacing]
        gn = [sum(min(r["gn"], 2) == g for r in sub) for g in (0, 1, 2)]
        openings = [
            r["opening_after_close_mm"]
            for r in sub
            if _grasp_model(r) == "contact" and r["opening_after_close_mm"]
        ]
        median_open = f"{np.median(openings):.1f}" if openings else "–"
        caught = [c for c in map(caught_cloth, sub) if c is not None]
        empty = sum(r["failure"] == "empty_grasp" for r in sub)
        lines.append(
            f"| {spacing * 1e3:.0f} mm | {len(sub)} | {gn[0]}/{gn[1]}/{gn[2]} | {empty} | "
            f"{wilson(gn[1], len(sub)).percent()} | {median_open} | {sum(caught)}/{len(caught)} | "
            f"{np.median([r['wall_s'] for r in sub]):.1f} |"
        )
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    from towelsim.runs.checkpoint import unpack_file
    from towelsim.runs.runfiles import read_tries

    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "tries.jsonl"
    unpack_file(path)  # a packed log is appended to plain
    done = done_piles(path)
    for spacing in args.spacing:
        for seed in args.seeds:
            if (spacing, seed) in done:
                continue
            rows = pile_rows(args, spacing, seed)
            with path.open("a") as f:
                for row in rows:
                    f.write(json.dumps(row, default=jsonable) + "\n")
            gns = [r["gn"] for r in rows]
            print(f"spacing {spacing * 1e3:.0f} mm seed {seed}: GN {gns}", flush=True)
    rows = read_tries(args.out)
    (args.out / "summary.md").write_text(summary(rows))
    print(summary(rows))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
