"""What the convergence benchmark's conditions cost, timed in one run.

The campaign's wall times were made over several sessions, beside other jobs whose number
changed from one session to the next, so the cost of a try under one condition and under
another compare only roughly; yet the benchmark's default is *the cheapest* condition that
agrees with the reference, and two candidates can lie within that noise of each other.
``towelsim bench convergence --cost A B ... --cost-piles K`` times them again in one
process: the first ``K`` piles of the set, pile by pile in turn under each condition (so
that a change of load falls on all of them alike), both planners' tries on each, into
``DIR/cost/`` (the campaign's own row format, one log per condition; resumed like the
campaign). When it covers every condition that agrees with the reference and could be the
cheapest (:func:`costs`), the default is the cheapest by these costs; otherwise by the
campaign's.

The same piles and tries run again, deterministically, so their outcomes must be the
campaign's: the report counts how many are (:func:`one_run`), a check of determinism and of
the code's not having changed the physics since.
"""

from __future__ import annotations

import statistics
from pathlib import Path

#: where, under the campaign's ``--out``, the timing run's logs are
COST_DIR = "cost"
#: the piles timed by default: one of each kind of pile of the set (``PILE_KINDS``)
COST_PILES = 8
#: how far apart the campaign's costs of one condition could be from one session to
#: another: its processes ran one to four at a time on the two cores, beside other jobs,
#: so an idle core's wall time was stretched by up to about 2x (BENCHMARKS.md); a
#: candidate the campaign finds this many times dearer than the cheapest is not timed again
NOISE_FACTOR = 3.0


def cost_dir(out: Path) -> Path:
    return Path(out) / COST_DIR


def run_cost(out: Path, names: list[str], piles: int, stop_at: float | None) -> bool:
    """Time ``names`` on the first ``piles`` piles, pile by pile in turn; False if
    ``stop_at`` came first (the same call resumes)."""
    from towelsim.experiments.bench.bench_convergence import CONDITIONS, run_condition

    where = cost_dir(out)
    where.mkdir(parents=True, exist_ok=True)
    for n in range(1, piles + 1):
        for name in names:  # run_condition skips the piles done: this runs pile n - 1
            if not run_condition(where, CONDITIONS[name], n, stop_at):
                return False
    return True


def one_run(out: Path, campaign: list[dict]) -> dict | None:
    """The timing run in ``out`` (None if there is none): per condition the median cost of
    a try, its pile's share included (``try_costs``), over the piles every condition timed
    ran, and how many of its tries had the outcome (GN, caught) of the same try in
    ``campaign``."""
    from towelsim.experiments.bench.bench_convergence import by_condition, read_rows, try_costs

    rows = read_rows(cost_dir(out))
    if not rows:
        return None
    by_name = by_condition(rows)
    seeds = set.intersection(*({r["seed"] for r in v} for v in by_name.values()))
    conditions = {}
    for name, v in sorted(by_name.items()):
        mine = [r for r in v if r["seed"] in seeds]
        piles = {r["seed"]: r["pile_s"] for r in mine}
        conditions[name] = {
            "piles": len(piles),
            "cost_s_median": _median(try_costs(mine)),
            "try_s_median": _median([r["wall_s"] for r in mine]),
            "pile_s_median": _median(list(piles.values())),
        }
    before = {_key(r): (r["gn"], bool(r["caught"])) for r in campaign}
    compared = [r for r in rows if _key(r) in before]
    same = sum(before[_key(r)] == (r["gn"], bool(r["caught"])) for r in compared)
    return {
        "seeds": sorted(seeds),
        "conditions": conditions,
        "outcomes": {"compared": len(compared), "as_in_the_campaign": same},
    }


def costs(timed: dict | None, campaign: dict[str, float]) -> dict[str, float] | None:
    """The one-run costs to choose the default by, among the candidates of ``campaign``
    (name: the campaign's median cost of a try): those of the timing run ``timed`` if it
    timed, on two piles or more, every candidate that costs less than :data:`NOISE_FACTOR`
    times the cheapest by the campaign (a dearer one cannot be the cheapest unless the
    loads differed that much); else None, and the campaign's costs decide."""
    if not timed or not campaign:
        return None
    least = min(campaign.values())
    contenders = [n for n, c in campaign.items() if c < NOISE_FACTOR * least]
    have = {n: c for n, c in timed["conditions"].items() if n in campaign and c["piles"] >= 2}
    if any(n not in have for n in contenders):
        return None
    return {n: c["cost_s_median"] for n, c in have.items()}


def markdown(timed: dict | None) -> list[str]:
    """The report's lines on the timing run (none without one)."""
    if not timed:
        return []
    cheapest = min(c["cost_s_median"] for c in timed["conditions"].values())
    lines = [
        "",
        "## Cost in one run (`--cost`)",
        "",
        f"The same {len(timed['seeds'])} piles under each condition, pile by pile in turn in "
        "one process, so these costs compare with each other (the campaign's were made "
        "over several sessions under other loads):",
        "",
        "| condition | piles | median cost of a try (s) | against the cheapest | median try (s) "
        "| median pile (s) |",
        "|---|---|---|---|---|---|",
    ]
    for name, c in timed["conditions"].items():
        lines.append(
            f"| `{name}` | {c['piles']} | {c['cost_s_median']} | "
            f"{c['cost_s_median'] / cheapest:.2f}× | {c['try_s_median']} | {c['pile_s_median']} |"
        )
    o = timed["outcomes"]
    lines += [
        "",
        f"Outcomes (GN, caught) as in the campaign: {o['as_in_the_campaign']} of the "
        f"{o['compared']} tries both made.",
    ]
    return lines


def _key(r: dict) -> tuple:
    return r["condition"], r["seed"], r["planner"]


def _median(values: list[float]) -> float | None:
    return round(statistics.median(values), 2) if values else None
