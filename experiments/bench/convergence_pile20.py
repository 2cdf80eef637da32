"""The convergence benchmark's 20-towel timing (``--pile20 NAME``): what a try costs on the
pile the paper's protocol is made of, under one condition.

One basket pile of 20 towels of the larger kind (seed ``SEED0``) is dropped under the
condition, then the convex-wrinkle planner makes ``tries`` tries on it one after the other
(the pile picked on, as the protocol does), each with its own camera noise. The issue's
target is a median try of at most 60 s on one core at the default.

On fine cloth this takes hours (a 20-towel pile on 2 cm cloth steps at about 1.2 s), so it
is resumable across sessions: the drop is saved after each towel, and the pile after each
try, in ``DIR/piles/``; the record, ``DIR/pile20_<condition>.json``, is rewritten after
each try (``"finished": false`` until the last), and a run stopped by ``--stop-after``
before a try goes on from there with the same command. A record from before this module,
``DIR/pile20.json``, is read as well.
"""

from __future__ import annotations

import json
import statistics
import time
from pathlib import Path


def record_path(out: Path, name: str) -> Path:
    return Path(out) / f"pile20_{name}.json"


def _saved(out: Path, name: str, what: str) -> Path:
    return Path(out) / "piles" / f"pile20_{name}_{what}.npz"


def run_pile20(out: Path, condition, tries: int, stop_at: float | None = None) -> bool:
    """Time ``tries`` tries under ``condition`` (a ``bench_convergence.Condition``) on the
    20-towel basket pile, going on from what an earlier run left; False if ``stop_at``
    came before a try."""
    from towelsim.experiments.bench.bench_agreement import paired_try
    from towelsim.experiments.bench.bench_convergence import SEED0

    from towelsim.sim.scene import settle_pile
    from towelsim.world import build_scene

    path = record_path(out, condition.name)
    record = json.loads(path.read_text()) if path.exists() else None
    done = record["tries"] if record else []
    if len(done) >= tries:
        return True
    if stop_at is not None and time.time() >= stop_at:
        return False
    preset = condition.preset()
    cfg = preset.scene_config(scene="basket", towel="towel", num_towels=20, seed=SEED0, robot=True)
    scene = build_scene(cfg)
    drop, picked = _saved(out, condition.name, "drop"), _saved(out, condition.name, "tries")
    picked.parent.mkdir(parents=True, exist_ok=True)
    if done and picked.exists():
        scene.load(picked)  # the pile as the last try left it
        pile_s = record["pile_s"]
    else:
        done = []
        settle_pile(scene, checkpoint=drop)
        pile_s = round(scene.settle_info.get("total_wall_time", 0.0), 1)
    for k in range(len(done), tries):
        if stop_at is not None and time.time() >= stop_at:
            return False
        r = paired_try(scene, preset, "convex_wrinkle", SEED0, k)
        done.append(
            {
                "gn": r.gn,
                "failure": r.failure,
                "caught": bool(r.captured),
                "wall_s": r.wall_s,
                "sim_s": r.sim_time_s,
            }
        )
        scene.save(picked)
        finished = len(done) == tries
        record = {
            "condition": condition.name,
            "pile_s": pile_s,
            "tries": done,
            "finished": finished,
        }
        path.write_text(json.dumps(record, indent=2) + "\n")
        print(f"pile20 {condition.name} try {k}: GN {r.gn} [{r.wall_s:.0f} s]", flush=True)
    for f in (drop, picked):
        f.unlink(missing_ok=True)
    return True


def read_pile20(out: Path) -> dict[str, dict]:
    """Every 20-towel timing in ``out``, by condition: tries, the median try, the pile's
    drop, whether it has all its tries."""
    timings = {}
    for f in sorted(Path(out).glob("pile20*.json")):
        p = json.loads(f.read_text())
        walls = [t["wall_s"] for t in p["tries"]]
        timings[p["condition"]] = {
            "condition": p["condition"],
            "tries": len(walls),
            "try_s_median": round(statistics.median(walls), 1) if walls else None,
            "pile_s": p["pile_s"],
            "finished": p.get("finished", True),
        }
    return timings


def pick(timings: dict[str, dict], default: str | None) -> dict | None:
    """The JSON's ``pile20``: the default's timing if it has one, else the first."""
    if default in timings:
        return timings[default]
    return next(iter(timings.values()), None)


def markdown(timings: dict[str, dict]) -> list[str]:
    lines = []
    for p in timings.values():
        so_far = "" if p["finished"] else ", so far"
        lines.append(
            f"\n20-towel basket pile under `{p['condition']}`: median try {p['try_s_median']} s "
            f"over {p['tries']} tries{so_far} (the pile took {p['pile_s']} s to drop and "
            "settle)."
        )
    return lines
