"""How many of the contact model's "slipped" tries does the paper's reading reclassify?

The committed runs made under the ``contact`` grasp model read GN above the pile after the
lift (``GNConfig(carry=False)``). This study re-runs a sample of such tries *paired*: from
the same pile state and camera noise (so the same grasp), each try is made once as those
runs made it and once with the carry to the scene's carry point before GN is read
(``GNConfig(carry=True)``), both under the contact model, on piles built as those runs'
were (drops under the constraint contact). It prints every pair and how the tries scored
``slipped`` in place were scored after the carry.

    python -m towelsim.experiments.studies.rescore_contact --piles 8 --tries 5 --towels 5 [--out F]
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
from pathlib import Path


def presets(name: str):
    """(as committed: contact, read in place; the paper's reading: contact, carried)."""
    from towelsim.presets import get_preset
    from towelsim.robot.outcome import GNConfig

    base = get_preset(name)
    physics = dataclasses.replace(base.physics, intersection_free_drop=False)
    pick = dataclasses.replace(base.pick, grasp_model="contact")
    in_place = dataclasses.replace(
        base, name=f"{name}/contact/in-place", physics=physics, pick=pick
    )
    carried_pick = dataclasses.replace(pick, gn=GNConfig(carry=True))
    carried = dataclasses.replace(in_place, name=f"{name}/contact/carried", pick=carried_pick)
    return in_place, carried


def main(argv: list[str] | None = None) -> int:
    from towelsim.experiments.bench.bench_agreement import paired_chain

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--piles", type=int, default=8)
    parser.add_argument("--tries", type=int, default=5)
    parser.add_argument("--towels", type=int, default=5)
    parser.add_argument("--scene", default="table")
    parser.add_argument("--towel", default="square_towel")
    parser.add_argument("--planner", default="convex_wrinkle")
    parser.add_argument("--physics", default="coarse")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    in_place, carried = presets(args.physics)
    print("pile | try | towels | GN carried | GN in place | failure carried | failure in place")
    rows = []
    for seed in range(args.seed, args.seed + args.piles):
        rows += paired_chain(args, seed, carried, in_place)  # the chain goes on as it was run
    slipped = [r for r in rows if r["failure_ref"] == "slipped"]
    became = collections.Counter(r["failure_fast"] for r in slipped)
    changed = [r for r in rows if min(r["gn_ref"], 2) != min(r["gn_fast"], 2)]
    print(
        f"{len(rows)} paired tries; {len(slipped)} slipped in place, scored after the carry as "
        f"{dict(became)}; GN column changed in {len(changed)} of {len(rows)}"
    )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        summary = {"tries": len(rows), "slipped": len(slipped), "slipped_became": dict(became)}
        summary["gn_changed"] = len(changed)
        args.out.write_text(json.dumps({"rows": rows, "summary": summary}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
