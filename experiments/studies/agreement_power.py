"""What the convergence benchmark's *agrees* can tell apart: the rule's size and power.

``towelsim bench convergence`` calls two cloth conditions in agreement by a fixed rule
(:func:`~towelsim.experiments.bench.bench_convergence.agreement`). Its paired t intervals
are made from few catches, and a reader of a verdict needs to know two things. How often
does the rule call two identical conditions different (its *size*)? And how often does it
see a real difference of a given size (its *power*)? This study measures both by
simulation, on the campaign's pile set and at the rates a committed condition measured:

* every try catches cloth with that condition's share for its planner and towel kind, and a
  catch is a GN = 1 with that condition's share; tries are independent (no pile effect,
  which a real pile adds and pairing removes);
* *size*: both conditions drawn from those rates; *power*: the second with one planner's
  catch share on one towel kind raised by ``--shift`` points.

It reports how often the whole rule says "does not agree", how often a planner's share
differs by more than the rule's 12-point cap (the rule asks for agreement to be shown, not
only for a difference not to be seen), and how often its towel-kind check alone says so.
The towel-kind check is also run with the exact paired randomization test
(:func:`~towelsim.reporting.stats.paired_permutation_p`) in place of the t interval, to
show what a test that is exact at any count would cost in power.

    python -m towelsim.experiments.studies.agreement_power \\
        --rates experiments/results/convergence/uniform_15mm.jsonl.gz --draws 2000
"""

from __future__ import annotations

import argparse
import gzip
import json
from pathlib import Path

import numpy as np

#: the committed condition whose rates the study draws from by default
RATES = Path("experiments/results/convergence/uniform_15mm.jsonl.gz")


def read_rates(path: Path) -> dict:
    """Per (planner, towel kind): (catch share, GN = 1 share of the catches) of a log."""
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt") as f:
        rows = [json.loads(line) for line in f if line.strip()]
    rows = [r for r in rows if "planner" in r]
    if not rows:
        raise SystemExit(f"agreement_power: no tries in {path}")
    rates = {}
    for key in {(r["planner"], r["towel"]) for r in rows}:
        mine = [r for r in rows if (r["planner"], r["towel"]) == key]
        caught = [r for r in mine if r["caught"]]
        gn1 = sum(r["gn"] == 1 for r in caught) / len(caught) if caught else 1.0
        rates[key] = (len(caught) / len(mine), gn1)
    return rates


def draw(rates: dict, piles: int, rng: np.random.Generator, shift=None) -> list:
    """One condition's rows on the set's first ``piles`` piles, drawn from ``rates``;
    ``shift`` = (planner, towel kind, points) raises one catch share."""
    from towelsim.experiments.bench import bench_convergence as bc

    rows = []
    for seed, towels, scene, towel in bc.pile_set(piles):
        for planner in bc.PLANNERS:
            share, gn1 = rates.get((planner, towel), (0.0, 1.0))
            if shift is not None and (planner, towel) == shift[:2]:
                share = min(1.0, share + shift[2] / 100)
            caught = bool(rng.random() < share)
            rows.append(
                {
                    "seed": seed,
                    "towels": towels,
                    "scene": scene,
                    "towel": towel,
                    "planner": planner,
                    "caught": caught,
                    "gn": int(caught and rng.random() < gn1),
                }
            )
    return rows


def exact_kind_rejects(rows_a: list, rows_b: list, towel: str) -> bool:
    """The towel-kind check with the exact randomization test: p < 0.05."""
    from towelsim.experiments.bench import bench_convergence as bc

    from towelsim.reporting.stats import paired_permutation_p

    ca, cb = bc.caught_per_pile(rows_a), bc.caught_per_pile(rows_b)
    kind = sorted({r["seed"] for r in rows_a if r["towel"] == towel})
    counts = [ca[s] + cb[s] for s in kind]
    p = paired_permutation_p(*zip(*counts, strict=True))
    return bool(p < 0.05)


def study(rates: dict, piles: int, draws: int, shift, seed: int, towel: str) -> dict:
    """Size (``shift`` None) or power: the share of draws the rule, its check of towel kind
    ``towel``, and that check by the exact test call the two conditions different."""
    from towelsim.experiments.bench import bench_convergence as bc

    rng = np.random.default_rng(seed)
    rule = cap = kind_t = kind_exact = 0
    for _ in range(draws):
        a, b = draw(rates, piles, rng), draw(rates, piles, rng, shift)
        check = bc.agreement(a, b)
        rule += not check["agrees"]
        cap += any(
            abs(check[p][share]["difference"]["estimate"]) > bc.MAX_DIFFERENCE
            for p in bc.PLANNERS
            for share in ("caught", "gn1")
        )
        kind_t += not check["kinds"][f"towel={towel}"]["agrees"]
        kind_exact += exact_kind_rejects(a, b, towel)
    return {
        "shift": list(shift) if shift else None,
        "draws": draws,
        "rule_does_not_agree": rule / draws,
        "a_share_past_the_cap": cap / draws,
        f"towel={towel}_t": kind_t / draws,
        f"towel={towel}_exact": kind_exact / draws,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rates", type=Path, default=RATES, help="a condition's try log")
    parser.add_argument("--piles", type=int, default=30)
    parser.add_argument("--draws", type=int, default=2000)
    parser.add_argument("--shift", type=float, nargs="*", default=[10.0, 20.0, 30.0])
    parser.add_argument("--planner", default="convex_wrinkle")
    parser.add_argument("--towel", default="towel")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.piles < 2 or args.draws < 1:
        raise SystemExit("agreement_power: --piles must be at least 2 and --draws at least 1")
    rates = read_rates(args.rates)
    results = [study(rates, args.piles, args.draws, None, args.seed, args.towel)]
    for points in args.shift:
        shift = (args.planner, args.towel, points)
        results.append(study(rates, args.piles, args.draws, shift, args.seed + 1, args.towel))
    out = {"rates_from": str(args.rates), "piles": args.piles, "results": results}
    print(f"rates from {args.rates} ({args.piles} piles, {args.draws} draws each)")
    print(
        "| difference | rule: does not agree | a share past the 12-point cap | "
        f"towel = {args.towel}, t interval | towel = {args.towel}, exact |"
    )
    print("|---|---|---|---|---|")
    for r in results:
        what = "none (size)" if r["shift"] is None else f"+{r['shift'][2]:g} pt {r['shift'][0]}"
        t, exact = (v for k, v in r.items() if k.startswith("towel="))
        print(
            f"| {what} | {r['rule_does_not_agree']:.1%} | {r['a_share_past_the_cap']:.1%} | "
            f"{t:.1%} | {exact:.1%} |"
        )
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
