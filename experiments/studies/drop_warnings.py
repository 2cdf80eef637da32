"""Which MuJoCo warnings does a pile's drop draw, and how long does it take, under several
cloth conditions on the same seeded piles, in one process? (issue 39: are the corrected
cloth's ``inertia`` warnings, which ``bench convergence`` logs per pile, its own doing, and
is its drop cheaper?)

Each seed (``--seeds``; its kind of pile is the seed's in the convergence set) is dropped
under each condition (``--conditions``) in turn, exactly as ``bench convergence`` drops it
(``towelsim.world.make_pile``); ``--towels N`` drops only its first N towels. Printed per
pile: the drop's wall time and MuJoCo's counted warnings (``inertia``: the ``discrete``
integrator's smooth solve under-converged in a step); ``--json`` writes them. The drops
are deterministic, so the counts repeat exactly; wall times compare within one run only.

    MUJOCO_GL=egl python -m towelsim.experiments.studies.drop_warnings \\
        --conditions uniform_20mm uniform_20mm_bc --seeds 5005 --json drop_warnings.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--conditions", nargs="+", default=["uniform_50mm", "uniform_50mm_bc"],
        help="convergence conditions, each dropping every seed",
    )  # fmt: skip
    parser.add_argument("--seeds", nargs="+", type=int, default=[5006], help="piles of the set")
    parser.add_argument("--towels", type=int, default=None, help="drop only the first N towels")
    parser.add_argument("--json", type=Path, default=None, help="the rows, as JSON")


def _configs(conditions: list[str], seeds: list[int], towels: int | None) -> list:
    """Every (condition, seed) pile's scene config, checked before any drop."""
    from towelsim.experiments.bench import bench_convergence as bc

    from towelsim.errors import ConfigError

    unknown = [c for c in conditions if c not in bc.CONDITIONS]
    if unknown:
        raise ConfigError(f"unknown conditions {unknown}; known: {', '.join(bc.CONDITIONS)}")
    if any(s < bc.SEED0 for s in seeds):
        raise ConfigError(f"the benchmark's piles start at seed {bc.SEED0}, got {seeds}")
    if towels is not None and towels < 1:
        raise ConfigError(f"--towels must be at least 1, got {towels}")
    out = []
    for seed in seeds:
        n = bc.pile_at(seed - bc.SEED0)[1]
        n = n if towels is None else min(n, towels)
        out += [(name, seed, bc.pile_config(name, seed, n)) for name in conditions]
    return out


def run(conditions: list[str], seeds: list[int], towels: int | None = None) -> list[dict]:
    """Drop each pile under each condition; one row per drop."""
    from towelsim.sim.stability import counted_warnings
    from towelsim.world import make_pile

    rows = []
    for name, seed, cfg in _configs(conditions, seeds, towels):
        t0 = time.perf_counter()
        pile = make_pile(cfg)
        rows.append(
            {
                "condition": name,
                "seed": seed,
                "towels": cfg.num_towels,
                "scene": cfg.scene,
                "towel": cfg.towel,
                "drop_s": round(time.perf_counter() - t0, 2),
                "sim_s": round(float(pile.data.time), 3),
                "warnings": {k: n for k, n in counted_warnings(pile.data).items() if n},
            }
        )
        r = rows[-1]
        print(
            f"{name} pile {seed} ({r['towels']} {r['towel']}s, {r['scene']}): "
            f"{r['drop_s']} s, warnings {r['warnings'] or 'none'}",
            flush=True,
        )
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    rows = run(args.conditions, args.seeds, args.towels)
    if args.json is not None:
        import mujoco

        args.json.parent.mkdir(parents=True, exist_ok=True)
        report = {"mujoco": mujoco.__version__, "rows": rows}
        args.json.write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()
