"""``towelsim bench convergence``: do the benchmark's outcomes still depend on the cloth mesh?

The benchmark is about one event: a 30 mm gripper closing on a towel wrinkle "generally less
than 20 mm" wide (the paper, §3.2). A number it publishes is a result only if it no longer
changes when the cloth is meshed finer. This benchmark tries the same seeded piles under
several cloth *conditions* (how the pile is meshed when it is dropped, and how the cloth is
meshed where the gripper closes) with both planners under the pinch model, and reports per
condition and planner the tries, the tries whose pads closed on cloth ("caught"), GN 0/1/2+
with Wilson intervals, and the median try's wall time.

* **Piles.** Pile ``j`` of the set is one of eight kinds in turn (3 and 5 towels, table and
  basket, square towels and towels; :data:`PILE_KINDS`) with seed ``SEED0 + j``. Every
  condition runs the same first N piles, so conditions can be compared pile by pile. A
  pile whose drop goes unstable or stalls under a condition (a step of the
  intersection-free contact past ``PhysicsConfig.ipc_max_iterations``) is logged as not
  droppable under it, reported, and replaced by the next seed; comparisons pair the piles
  both conditions ran.
* **Tries.** On each settled pile, each planner (:data:`PLANNERS`) makes one try from the
  same state, with the same camera noise: 2 tries per pile.
* **Conditions** (:data:`CONDITIONS`). ``uniform_<mm>mm``: the pile dropped and picked on
  one uniform mesh (5, 3, 2, 1.5, 1 and 0.75 cm with 30 piles, 60 tries; the 1 cm was the
  spot check that says whether 1.5 cm is converged, planned at 10 piles at first, and its
  verdict on them is reported too, :data:`SPOT_CHECK`; 1.5 cm does not agree with it, so
  the 7.5 mm mesh was added to say whether 1 cm is, :data:`SPOT_CHECK_2`).
  ``multires_<pile>_<grasp>``: the pile dropped on the coarse mesh, the cloth near each
  grasp re-meshed to the grasp spacing (:mod:`towelsim.sim.multires`) from the approach
  until the lift has ended;
  ``multires_<pile>_<grasp>_top<mm>``: the same with the pile's top towel (the last dropped)
  on a ``<mm>`` mesh, so that the camera sees it as the uniform fine piles show it (the
  issue's question: must the planner's view show grasp-scale wrinkles?).
  ``..._bc``: the same cloth with its bending corrected per triangle size, so that the
  cantilever reads the cited bending length on every mesh (:mod:`towelsim.sim.bending`):
  a second cloth model (:attr:`Condition.cloth`), with a ladder of its own (5, 3, 2 and
  1.5 cm, and a 1 cm spot check) and its own reference and default. ``multires_20_15_bc``
  was added after 2 cm was settled not to agree with 1.5 cm and before any of its tries:
  does the 2 cm pile miss the outcome at the grasp (a 1.5 cm patch would mend it) or in
  the pile's shape (it would not)?
* **Reference** (:func:`choose`): the finest uniform condition with at least 60 tries, if it
  agrees with the spot check, the finest uniform condition (the 1 cm with the 7.5 mm);
  none while either is unfinished, and none if they disagree (a finer mesh is needed). An
  unfinished spot check with at least 20 tries decides too, once its verdict is
  *settled*: the same whatever its remaining piles give
  (:mod:`~towelsim.experiments.bench.convergence_settled`). Coarser pairs are reported too.
  *Agrees* (:func:`agreement`): for both planners, the caught share and the GN = 1
  share each differ from the other condition's by at most 12 points, with the 95 % interval
  of the difference (paired by pile over the piles both ran) including 0; and for each towel
  kind and scene (what the paper's tables are made of) the interval of the difference in
  the caught share, both planners pooled per pile, includes 0: an aggregate that agrees can
  hide kinds that move in opposite directions. Each cloth model is judged on its own
  ladder; the reference and default the report names are those of the cloth that has a
  reference (of two, the coarser reference: :func:`top_cloth`).
* **Default**: the cheapest condition with at least 60 tries that agrees with the
  reference; a try's cost is its wall time and its share of its pile's (:func:`try_costs`),
  timed in one run when ``--cost`` has timed on the same piles every candidate that could be
  the cheapest (:mod:`~towelsim.experiments.bench.convergence_cost`: the campaign's wall
  times were made under other loads in other sessions), else the campaign's. A condition
  whose top towel alone is meshed finer is not a candidate (:attr:`Condition.whole_pile`:
  it is measured on first tries, and the protocols pick a pile on until every towel has
  been on top).

Run it with ``--conditions`` naming what to run (several processes may run different
conditions into the same ``--out`` at once: each condition has its own log,
``DIR/<condition>.jsonl``, one JSON line per try, written per pile). A rerun skips the piles
done, and a pile's drop is saved after each towel (``DIR/piles/``, deleted once the pile is
logged), so a run killed mid-drop resumes from its last towel, bit for bit;
``--stop-after`` ends the run before a pile that would start after the limit (exit status
3; the same command resumes). ``--pile20 CONDITION`` also times tries on a 20-towel
basket pile, resumable too (:mod:`~towelsim.experiments.bench.convergence_pile20`). Every
run ends by writing ``DIR/convergence.json`` (:func:`summary`), ``DIR/summary.md`` and
``DIR/convergence.png`` from all the logs in DIR; ``--report`` only
writes them. Nothing in it is tuned to the paper's success rates: the conditions are mesh
spacings, and the choice of reference and default is made by the rule above.

    MUJOCO_GL=egl towelsim bench convergence --conditions uniform_50mm uniform_30mm \\
        --out experiments/results/convergence --stop-after 2h
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import time
from pathlib import Path

from towelsim.experiments.bench import convergence_cost, convergence_pile20, convergence_settled

from towelsim.sim.multires import RefineConfig
from towelsim.sim.scene import TopLayer
from towelsim.world import make_pile

#: the planners compared (both make one try on each pile)
PLANNERS = ("highest_point", "convex_wrinkle")
#: pile j is PILE_KINDS[j % 8] with seed SEED0 + j: (towels, scene, towel kind)
PILE_KINDS = tuple(
    (n, scene, towel)
    for n in (3, 5)
    for scene in ("table", "basket")
    for towel in ("square_towel", "towel")
)
#: the values each pile attribute takes in the set (for the shares per kind of pile)
KINDS, SCENES, SIZES = ("square_towel", "towel"), ("table", "basket"), ("3", "5")
#: the first seed of the pile set (no committed run used seeds from here on)
SEED0 = 5000
#: the largest difference of two shares (caught, GN = 1) that counts as agreement
MAX_DIFFERENCE = 0.12
#: the tries a condition needs to be a reference or a default
MIN_TRIES = 60
#: the 1 cm condition: the issue asks for a spot check of at least 20 tries; it was run for
#: 10 piles (20 tries) at first and extended to 30 (60 tries, as every other condition)
#: after 18 tries and before the 20th's outcome was known, because at 10 piles the rule's
#: 12-point cap is one pile's difference and the issue asks for 60 tries per condition;
#: the verdict on its first 10 piles is reported as well (``spot_check_first``)
SPOT_CHECK = (
    "the first spot check: a uniform 1 cm mesh, 30 piles (60 tries; 10 piles as first "
    "planned); 1.5 cm does not agree with it"
)
#: the spot check's piles as first planned (its verdict on them is reported)
SPOT_CHECK_FIRST = 10
#: the tries a spot check needs before its verdict may decide (the issue's 20)
SPOT_CHECK_MIN_TRIES = len(PLANNERS) * SPOT_CHECK_FIRST
#: the 1 cm spot check and the mesh it checks (its verdict on its first piles is reported)
FIRST_SPOT, FIRST_CANDIDATE = "uniform_10mm", "uniform_15mm"
#: the 7.5 mm condition: added on 2026-12-24 (sixth session) once 1.5 cm was found not to
#: agree with 1 cm, to say whether 1 cm is converged; planned at 30 piles like every other
#: condition, and decided early once its verdict is settled (``convergence_settled``)
SPOT_CHECK_2 = "the second spot check: a uniform 7.5 mm mesh, 30 piles (60 tries)"
#: the corrected cloth's ladder (added on 2026-12-24, seventh session, before any of its
#: tries): 5, 3, 2 and 1.5 cm and a 1 cm spot check, 30 piles each, the spot check decided
#: early once settled
SPOT_CHECK_BC = (
    "the corrected cloth's spot check: a uniform 1 cm mesh with the bending correction, "
    "30 piles (60 tries), decided once its verdict is settled"
)


@dataclasses.dataclass(frozen=True)
class Condition:
    """A cloth mesh the benchmark tries: the mesh preset of the same name
    (``towelsim.presets.MESH_PRESETS``: ``fast``'s physics on that mesh), and how many
    piles it gets. Its pile is dropped at ``pile_spacing``; the gripper closes on cloth at
    ``grasp_spacing`` (the same for a uniform mesh, the fine patch's for multi-resolution
    cloth, ``refine``)."""

    name: str
    piles: int = MIN_TRIES // len(PLANNERS)
    what: str = ""

    def preset(self):
        """The condition's physics preset (``towelsim.presets``, of its name)."""
        from towelsim.presets import get_preset

        return get_preset(self.name)

    @property
    def description(self) -> str:
        return self.what or self.preset().description

    @property
    def pile_spacing(self) -> float:
        return self.preset().mesh_spacing

    @property
    def refine(self) -> RefineConfig | None:
        return self.preset().pick.refine

    @property
    def top_layer(self) -> TopLayer | None:
        return self.preset().top_layer

    @property
    def grasp_spacing(self) -> float:
        return self.pile_spacing if self.refine is None else self.refine.spacing

    @property
    def uniform(self) -> bool:
        return self.refine is None

    @property
    def cloth(self) -> str:
        """Which cloth model: ``"corrected"`` where its bending is corrected per triangle
        size (``towelsim.sim.bending``, the ``_bc`` conditions), else ``"plain"``. Each
        cloth has its own ladder of uniform meshes, spot check and reference."""
        return "corrected" if self.preset().bending_correction else "plain"

    @property
    def whole_pile(self) -> bool:
        """Whether every towel of a pile is meshed alike, whatever its place. A condition
        whose top towel is meshed apart (``top_layer``) is measured here on a pile's first
        try only: the paper's protocols pick a pile until it is empty (Tables 1-4) or for
        20 tries (Tables 5-6, ``compare``), so every towel comes to the top in turn, and
        from the second try on its top is coarse cloth. Such a condition answers whether
        the planner must see grasp-scale wrinkles; it cannot be the default."""
        return self.top_layer is None


#: every condition by name (each a mesh preset of ``towelsim.presets``)
CONDITIONS: dict[str, Condition] = {
    c.name: c
    for c in (
        Condition("uniform_50mm"),
        Condition("uniform_30mm"),
        Condition("uniform_20mm"),
        Condition("uniform_15mm"),
        Condition("uniform_10mm", what=SPOT_CHECK),
        Condition("uniform_7.5mm", what=SPOT_CHECK_2),
        Condition("multires_50_10"),
        Condition("multires_30_10"),
        Condition("multires_50_15"),
        Condition("multires_50_10_top15"),
        Condition("uniform_50mm_bc"),
        Condition("uniform_30mm_bc"),
        Condition("uniform_20mm_bc"),
        Condition("uniform_15mm_bc"),
        Condition("uniform_10mm_bc", what=SPOT_CHECK_BC),
        Condition("multires_50_15_bc"),
        Condition("multires_50_10_bc"),
        Condition("multires_20_15_bc"),
    )
}

#: the cloth models, each with its own ladder (:attr:`Condition.cloth`), in the order the
#: report shows them
CLOTHS = ("plain", "corrected")


def uniform_ladder(cloth: str = "plain") -> list[str]:
    """The uniform conditions of one cloth model (:data:`CLOTHS`), finest first: the spot
    check, the mesh it rules on, and so on down to the coarsest."""
    return sorted(
        (n for n, c in CONDITIONS.items() if c.uniform and c.cloth == cloth), key=_spacing
    )


def pile_at(j: int) -> tuple[int, int, str, str]:
    """Pile ``j`` of the set: (seed, towels, scene, towel kind)."""
    return (SEED0 + j, *PILE_KINDS[j % len(PILE_KINDS)])


def pile_config(
    name: str,
    seed: int,
    towels: int | None = None,
    scene: str | None = None,
    towel: str | None = None,
):
    """The scene config of pile ``seed`` of the set under condition ``name`` (with the
    robot, as the benchmark drops it); ``towels``, ``scene`` and ``towel`` replace the
    pile's own. The condition and seed are checked first (``ConfigError``)."""
    from towelsim.errors import ConfigError

    if name not in CONDITIONS:
        raise ConfigError(f"unknown condition {name!r}; known: {', '.join(CONDITIONS)}")
    if seed < SEED0:
        raise ConfigError(f"the benchmark's piles start at seed {SEED0}, got {seed}")
    _, n, where, kind = pile_at(seed - SEED0)
    return (
        CONDITIONS[name]
        .preset()
        .scene_config(
            scene=scene or where, towel=towel or kind, num_towels=towels or n, seed=seed,
            robot=True,
        )
    )  # fmt: skip


def pile_set(n: int) -> list[tuple[int, int, str, str]]:
    """The first ``n`` piles: (seed, towels, scene, towel kind)."""
    return [pile_at(j) for j in range(n)]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from towelsim.commands import add_stop_after

    parser.add_argument(
        "--conditions",
        nargs="+",
        default=[],
        metavar="NAME",
        help=f"conditions to run, from {', '.join(CONDITIONS)} (none: only report)",
    )
    parser.add_argument(
        "--piles",
        type=int,
        default=None,
        help="piles per condition (default: the condition's, 30 or 10 for the spot check)",
    )
    parser.add_argument(
        "--pile20",
        default=None,
        metavar="NAME",
        help="also time tries on a 20-towel basket pile under this condition",
    )
    parser.add_argument(
        "--pile20-tries",
        type=int,
        default=10,
        help="tries on the 20-towel pile (three were too few: their median was once an "
        "unreachable try's 2 s)",
    )
    parser.add_argument(
        "--cost",
        nargs="+",
        default=[],
        metavar="NAME",
        help="time these conditions again in one process, on the same piles pile by pile in "
        "turn (DIR/cost/), so that the default is the cheapest by costs that compare",
    )
    parser.add_argument(
        "--cost-piles",
        type=int,
        default=convergence_cost.COST_PILES,
        help="piles of the set --cost times (default: %(default)s, one of each kind)",
    )
    parser.add_argument(
        "--shard",
        type=parse_shard,
        default=(0, 1),
        metavar="K/N",
        help="run only every N-th pile from the K-th (0-based), so that N processes can share "
        "a condition's log (default 0/1: every pile)",
    )
    parser.add_argument(
        "--protocol-run",
        default=None,
        metavar="DIR",
        help="the six-table run made at the default, named in the JSON",
    )
    parser.add_argument(
        "--until-settled",
        action="store_true",
        help="end a uniform condition once its verdict on the next coarser mesh is settled "
        "(the same whatever its remaining piles give): for the spot check",
    )
    parser.add_argument("--report", action="store_true", help="only write the report")
    parser.add_argument("--json", type=Path, default=None, help="also write the JSON here")
    parser.add_argument("--out", type=Path, default=Path("out/convergence"))
    add_stop_after(parser)


# -- running -----------------------------------------------------------------------------------
def pile_rows(
    condition: Condition, seed: int, towels: int, scene: str, towel: str, checkpoint=None
) -> list:
    """Both planners' tries on one seeded pile under ``condition`` (one row each); the
    pile's drop resumes from ``checkpoint`` (``towelsim.sim.scene.settle_pile``).

    A drop that goes unstable or stalls (``SimulationUnstableError``; "stalled": a step of
    the intersection-free contact ran past ``PhysicsConfig.ipc_max_iterations``) gives one
    row instead, ``{"not_droppable": {"reason", "message", "towels_dropped"}, ...}``: the
    pile is counted, never tried, and the condition takes the next seed."""
    from towelsim.experiments.bench.bench_agreement import paired_try

    from towelsim.errors import SimulationUnstableError
    from towelsim.sim.stability import counted_warnings

    preset = condition.preset()
    cfg = preset.scene_config(scene=scene, towel=towel, num_towels=towels, seed=seed, robot=True)
    t0 = time.perf_counter()
    try:
        pile = make_pile(cfg, checkpoint=checkpoint)
    except SimulationUnstableError as err:
        prior, dropped = _saved_drop(checkpoint)
        return [
            {
                "condition": condition.name,
                "seed": seed,
                "towels": towels,
                "scene": scene,
                "towel": towel,
                "pile_s": round(time.perf_counter() - t0 + prior, 2),
                "not_droppable": {
                    "reason": err.reason,
                    "message": str(err),
                    "towels_dropped": dropped,
                },
            }
        ]
    # a resumed drop: the wall time of the earlier runs counts too
    pile_s = time.perf_counter() - t0 + pile.settle_info.get("resumed_wall_time", 0.0)
    # MuJoCo's counted warnings during the drop (since its last resume, for a resumed one)
    drop_warnings = {k: n for k, n in counted_warnings(pile.data).items() if n}
    start, info = pile.snapshot(), dict(pile.settle_info)
    rows = []
    for planner in PLANNERS:
        pile.restore(start)
        pile.settle_info = dict(info)
        r = paired_try(pile, preset, planner, seed, 0)  # the same camera noise for both
        rows.append(
            {
                "condition": condition.name,
                "pile_spacing": condition.pile_spacing,
                "grasp_spacing": condition.grasp_spacing,
                "top_spacing": None if condition.top_layer is None else condition.top_layer.spacing,
                "seed": seed,
                "towels": towels,
                "scene": scene,
                "towel": towel,
                "planner": planner,
                "gn": r.gn,
                "failure": r.failure,
                "caught": bool(r.captured),
                "wall_s": r.wall_s,
                "sim_s": r.sim_time_s,
                "pile_s": round(pile_s, 2),
                "settled": bool(info.get("settled", True)),
                "grasp": None if r.grasp is None else r.grasp.get("position"),
                "warnings": r.mujoco_warnings,
                "pile_warnings": drop_warnings,
                "refinement": r.refinement,
                "frozen": len(r.frozen),
            }
        )
    return rows


def _saved_drop(checkpoint) -> tuple[float, int | None]:
    """What the drop saved in ``checkpoint`` had done: its wall time and how many towels it
    had dropped (0 and None without one); the file is read once."""
    if checkpoint is None or not Path(checkpoint).exists():
        return 0.0, None
    import numpy as np

    with np.load(checkpoint) as f:
        info = json.loads(str(f["settle_info"]))
        return float(info.get("resumed_wall_time", 0.0)), len(np.atleast_1d(f["in_pile"]))


def log_path(out: Path, name: str) -> Path:
    return out / f"{name}.jsonl"


def pile_checkpoint(out: Path, name: str, seed: int) -> Path:
    """Where a pile's drop is saved after each towel (a 1 cm pile can take hours to drop);
    deleted once the pile's tries are logged."""
    return out / "piles" / f"{name}_{seed}.npz"


def _log_lines(out: Path) -> list[dict]:
    from towelsim.runs.checkpoint import read_text

    lines = []
    names = {p.name.split(".jsonl")[0] for p in out.glob("*.jsonl*")}
    for name in sorted(names):
        text = read_text(log_path(out, name)) or ""
        lines += [json.loads(line) for line in text.splitlines() if line.strip()]
    return lines


def by_condition(rows: list[dict]) -> dict[str, list[dict]]:
    """``rows`` grouped by their condition, in order."""
    by_name: dict[str, list[dict]] = {}
    for r in rows:
        by_name.setdefault(r["condition"], []).append(r)
    return by_name


def read_rows(out: Path) -> list[dict]:
    """Every try of every condition's log in ``out`` (plain or packed)."""
    return [r for r in _log_lines(out) if "not_droppable" not in r]


def not_droppable(out: Path) -> list[dict]:
    """The piles of every condition's log in ``out`` that could not be dropped."""
    return [r for r in _log_lines(out) if "not_droppable" in r]


def parse_shard(text: str) -> tuple[int, int]:
    """``"K/N"`` as (K, N), 0 <= K < N."""
    try:
        k, n = (int(v) for v in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--shard wants K/N, got {text!r}") from None
    if not 0 <= k < n:
        raise argparse.ArgumentTypeError(f"--shard K/N needs 0 <= K < N, got {text!r}")
    return k, n


def run_condition(
    out: Path,
    condition: Condition,
    piles: int,
    stop_at: float | None,
    shard: tuple[int, int] = (0, 1),
    until_settled: bool = False,
) -> bool:
    """Run the piles of ``condition`` not yet in its log (only those of ``shard``, (K, N):
    every N-th from the K-th); False if ``stop_at`` came first.

    The condition's piles are the first ``piles`` of the set that drop: a pile whose drop
    goes unstable or stalls (:func:`pile_rows`) is logged as not droppable and the set
    goes on to the next seed, the same for every shard. With ``until_settled``, a uniform
    condition also ends before a pile once its verdict on the next coarser mesh is settled
    (:func:`settled_pair`): its remaining piles could not change it."""
    from towelsim.runs.checkpoint import append_line, unpack_file

    path = log_path(out, condition.name)
    unpack_file(path)  # a packed log is appended to plain
    done = {r["seed"] for r in read_rows(out) if r["condition"] == condition.name}
    skipped = {r["seed"] for r in not_droppable(out) if r["condition"] == condition.name}
    k, n = shard
    j = -1
    while (j := j + 1) < piles + len(skipped):
        seed, towels, scene, towel = pile_at(j)
        if seed in done or seed in skipped or j % n != k:
            continue
        if stop_at is not None and time.time() >= stop_at:
            return False
        if until_settled and (pair := settled_pair(out, condition.name)) is not None:
            print(f"{condition.name}: {pair}; its remaining piles are not run", flush=True)
            return True
        t0 = time.perf_counter()
        saved = pile_checkpoint(out, condition.name, seed)
        rows = pile_rows(condition, seed, towels, scene, towel, checkpoint=saved)
        for row in rows:  # one write per line: shards share the log
            append_line(path, json.dumps(row))
        saved.unlink(missing_ok=True)
        if "not_droppable" in rows[0]:
            skipped.add(seed)
            outcome = f"not droppable ({rows[0]['not_droppable']['message']}); next seed"
        else:
            outcome = ", ".join(
                f"{r['planner']} GN {r['gn']}{' caught' if r['caught'] else ''}" for r in rows
            )
        print(
            f"{condition.name} pile {seed} ({towels} {towel}s, {scene}): {outcome} "
            f"[{time.perf_counter() - t0:.0f} s]",
            flush=True,
        )
    return True


def settled_pair(out: Path, name: str) -> str | None:
    """If uniform condition ``name`` is unfinished and its verdict on the next coarser
    uniform mesh is settled (:func:`_settled_check`), that verdict in words; else None."""
    if name not in CONDITIONS:
        return None
    ladder = uniform_ladder(CONDITIONS[name].cloth)
    if name not in ladder[:-1]:
        return None
    coarser = ladder[ladder.index(name) + 1]
    check = _settled_check(by_condition(read_rows(out)), name, coarser)
    if check is None:
        return None
    return f"settled: `{coarser}` {check['settled']['verdict']} with it"


# -- the report --------------------------------------------------------------------------------
def condition_stats(rows: list[dict]) -> dict:
    """Counts of one condition's rows (the JSON's per-condition entry, intervals added)."""
    from towelsim.reporting.stats import wilson

    def gn(r):
        return "2+" if r["gn"] >= 2 else str(r["gn"])

    n = len(rows)
    caught = sum(r["caught"] for r in rows)
    counts = {g: sum(gn(r) == g for r in rows) for g in ("0", "1", "2+")}
    planners = {}
    for p in PLANNERS:
        sub = [r for r in rows if r["planner"] == p]
        c, g1 = sum(r["caught"] for r in sub), sum(r["gn"] == 1 for r in sub)
        planners[p] = {
            "tries": len(sub),
            "caught": c,
            "gn1": g1,
            "caught_ci": wilson(c, len(sub)).to_dict(),
            "gn1_ci": wilson(g1, len(sub)).to_dict(),
        }
    first = rows[0] if rows else {}
    return {
        "grasp_spacing_mm": round(1000 * first.get("grasp_spacing", float("nan")), 3),
        "pile_spacing_mm": round(1000 * first.get("pile_spacing", float("nan")), 3),
        "top_spacing_mm": (
            round(1000 * first["top_spacing"], 3) if first.get("top_spacing") else None
        ),
        "tries": n,
        "piles": len({r["seed"] for r in rows}),
        "caught": caught,
        "gn": counts,
        "caught_ci": wilson(caught, n).to_dict(),
        "gn1_ci": wilson(counts["1"], n).to_dict(),
        "try_s_median": round(statistics.median(r["wall_s"] for r in rows), 2) if rows else None,
        "cost_s_median": round(statistics.median(try_costs(rows)), 2) if rows else None,
        "pile_s_median": round(
            statistics.median(r["pile_s"] for r in rows if r["planner"] == PLANNERS[0]), 1
        )
        if rows
        else None,
        "planners": planners,
        # the shares per kind of pile: an aggregate that agrees can hide kinds that do not
        "by_kind": {
            f"{key}={value}": {
                "tries": len(sub := [r for r in rows if str(r[key]) == value]),
                "caught": sum(r["caught"] for r in sub),
                "gn1": sum(r["gn"] == 1 for r in sub),
            }
            for key, values in (("towel", KINDS), ("scene", SCENES), ("towels", SIZES))
            for value in values
        },
        # multi-resolution conditions: tries that ran on the fine patch, and those whose
        # patch failed its check and ran coarse (reasons in the rows' "refinement")
        "refined": sum(
            bool(r.get("refinement", {}).get("added_vertices"))
            and r["refinement"].get("fallback") is None
            for r in rows
        ),
        "fallbacks": sum(
            bool(r.get("refinement", {}).get("added_vertices"))
            and r["refinement"].get("fallback") is not None
            for r in rows
        ),
        # MuJoCo's warnings while the piles dropped: per warning, the piles that raised it,
        # of the piles that recorded them (rows before 2026-12-24's seventh session did not)
        "pile_warnings": _pile_warnings(rows),
    }


def _pile_warnings(rows: list[dict]) -> dict:
    piles = {r["seed"]: r["pile_warnings"] for r in rows if "pile_warnings" in r}
    names = sorted({name for w in piles.values() for name in w})
    return {
        "recorded": len(piles),
        "piles_by_name": {n: sum(n in w for w in piles.values()) for n in names},
    }


def try_costs(rows: list[dict]) -> list[float]:
    """What each try cost, its pile included: its wall time and its share of the pile's
    (``pile_s`` over the tries made on that pile). A uniform fine mesh spends most of its
    time dropping the pile, multi-resolution cloth in the try, so the try alone would
    favour the first."""
    per_pile: dict[int, int] = {}
    for r in rows:
        per_pile[r["seed"]] = per_pile.get(r["seed"], 0) + 1
    return [r["wall_s"] + r.get("pile_s", 0.0) / per_pile[r["seed"]] for r in rows]


def agreement(rows_a: list[dict], rows_b: list[dict]) -> dict:
    """Does condition B agree with condition A? Per planner and share (caught, GN = 1):
    B minus A, paired by pile over the piles both ran, and whether it agrees (at most
    :data:`MAX_DIFFERENCE`, and its 95 % interval includes 0, :func:`share_check`); and per
    towel kind and scene, the caught share (:func:`kind_check`)."""
    out, every = {}, True
    for p in PLANNERS:
        out[p] = {share: share_check(rows_a, rows_b, p, share) for share in ("caught", "gn1")}
        every &= all(c["agrees"] for c in out[p].values())
        out[p]["piles"] = len(_paired(rows_a, rows_b, p)[0])
    out["kinds"] = {}
    for key, values in (("towel", KINDS), ("scene", SCENES)):
        for value in values:
            check = kind_check(rows_a, rows_b, key, value)
            out["kinds"][f"{key}={value}"] = check
            every &= check["agrees"]
    out["agrees"] = every
    return out


def _paired(rows_a: list[dict], rows_b: list[dict], planner: str) -> tuple[list, dict, dict]:
    """The piles (seeds) both conditions tried under ``planner``, and each one's try."""
    a = {r["seed"]: r for r in rows_a if r["planner"] == planner}
    b = {r["seed"]: r for r in rows_b if r["planner"] == planner}
    return sorted(set(a) & set(b)), a, b


def share_check(rows_a: list[dict], rows_b: list[dict], planner: str, share: str) -> dict:
    """One rule of :func:`agreement`: ``planner``'s ``share`` ("caught" or "gn1"), B minus
    A paired by pile; it agrees if the difference is at most :data:`MAX_DIFFERENCE` and its
    95 % interval (two piles at least) includes 0."""
    from towelsim.reporting.stats import paired_difference

    both, a, b = _paired(rows_a, rows_b, planner)
    hit = (lambda r: r["caught"]) if share == "caught" else (lambda r: r["gn"] == 1)
    ones = [1] * len(both)
    d = paired_difference(
        [int(hit(a[s])) for s in both], ones, [int(hit(b[s])) for s in both], ones
    )
    ok = bool(
        both
        and abs(d.estimate) <= MAX_DIFFERENCE
        and not d.excludes_zero()
        and d.low == d.low  # an interval (two piles at least)
    )
    return {"difference": d.to_dict(), "agrees": ok}


def kind_check(rows_a: list[dict], rows_b: list[dict], key: str, value: str) -> dict:
    """One rule of :func:`agreement`: the caught share of both planners on the piles whose
    ``key`` ("towel" or "scene") is ``value``, B minus A paired by pile; it agrees unless
    its 95 % interval excludes 0. An aggregate that agrees can hide a towel kind or scene
    that does not, and the paper's tables are made of them; there are too few piles per
    kind for a cap on the difference to be more than noise."""
    from towelsim.reporting.stats import paired_difference

    seeds = sorted({r["seed"] for r in rows_a} & {r["seed"] for r in rows_b})
    pile_of = {r["seed"]: r for r in rows_a}
    caught_a, caught_b = caught_per_pile(rows_a), caught_per_pile(rows_b)
    kind = [s for s in seeds if str(pile_of[s][key]) == value]
    ca = [caught_a[s] for s in kind]
    cb = [caught_b[s] for s in kind]
    d = paired_difference(
        [c for c, _ in ca], [n for _, n in ca], [c for c, _ in cb], [n for _, n in cb]
    )
    ok = not (len(kind) >= 2 and d.excludes_zero())
    return {"difference": d.to_dict(), "agrees": ok, "piles": len(kind)}


def caught_per_pile(rows: list[dict]) -> dict[int, tuple[int, int]]:
    """Per pile (seed): (tries that caught cloth, tries), both planners."""
    out: dict[int, tuple[int, int]] = {}
    for r in rows:
        if r["planner"] in PLANNERS:
            c, n = out.get(r["seed"], (0, 0))
            out[r["seed"]] = (c + bool(r["caught"]), n + 1)
    return out


def planned_tries(name: str) -> int:
    """The tries a condition is run for (its piles, one try per planner)."""
    c = CONDITIONS.get(name)
    return c.piles * len(PLANNERS) if c else MIN_TRIES


def choose(
    by_name: dict[str, list[dict]], timed: dict | None = None, cloth: str = "plain"
) -> tuple[str | None, str | None, dict, dict | None]:
    """(reference, default, the agreements behind the choice, the costs the default was
    chosen by) for one cloth model (:data:`CLOTHS`): its own ladder, and defaults among its
    own conditions; see the module docstring. The costs are those of the timing run ``timed``
    (:func:`convergence_cost.one_run`) if it has every condition that agrees with the
    reference and could be the cheapest (:func:`convergence_cost.costs`), else the
    campaign's.

    Only the finest pair of uniform meshes decides the reference: the finest uniform
    condition defined (the spot check) must have all its tries, or a settled verdict
    (:func:`_settled_check`), and the next coarser one at least :data:`MIN_TRIES`; if they
    agree the coarser is the reference, if not there is none (a finer mesh is needed).
    Until then there is none either, whatever coarser pairs say (they are reported, for
    reading, not for choosing)."""
    defined = uniform_ladder(cloth)
    by_name = {n: rows for n, rows in by_name.items() if _cloth(n) == cloth}
    checks: dict[str, dict] = {}
    for finer, coarser in zip(defined, defined[1:], strict=False):
        if finer in by_name and coarser in by_name:
            if len(by_name[coarser]) >= MIN_TRIES and len(by_name[finer]) >= planned_tries(finer):
                checks[f"{coarser} vs {finer}"] = agreement(by_name[finer], by_name[coarser])
            else:
                settled = _settled_check(by_name, finer, coarser)
                if settled is not None:
                    checks[f"{coarser} vs {finer}"] = settled
    reference = None
    spot, candidate = defined[0], defined[1]
    decisive = checks.get(f"{candidate} vs {spot}")
    if decisive is not None and decisive["agrees"]:
        reference = candidate
    default, basis = None, None
    if reference is not None:
        agreeing, first_tries_only = [], []
        for name, rows in by_name.items():
            if len(rows) < MIN_TRIES:
                continue
            check = agreement(by_name[reference], rows) if name != reference else {"agrees": True}
            checks.setdefault(f"{name} vs {reference}", check)
            if check["agrees"]:
                c = CONDITIONS.get(name)
                (agreeing if c is None or c.whole_pile else first_tries_only).append(name)
        campaign = {n: round(statistics.median(try_costs(by_name[n])), 2) for n in agreeing}
        one_run = convergence_cost.costs(timed, campaign)
        cost = one_run or campaign
        if cost:
            default = min(cost, key=lambda n: (cost[n], n))
        if cost or first_tries_only:
            basis = {
                "source": "one run" if one_run else "campaign",
                "costs": cost,
                "first_tries_only": sorted(first_tries_only),
            }
    return reference, default, checks, basis


def _settled_check(by_name: dict[str, list[dict]], spot: str, candidate: str) -> dict | None:
    """An unfinished uniform condition ``spot`` against the next coarser one, ``candidate``,
    if its verdict is settled whatever its remaining piles give
    (:mod:`~towelsim.experiments.bench.convergence_settled`): the agreement on the piles it
    has, its ``"agrees"`` the settled verdict and ``"settled"`` how it was settled. None
    while it is open, while the candidate has fewer than :data:`MIN_TRIES` tries, or while
    ``spot`` has fewer than the issue's 20 for a spot check."""
    rows_spot, rows_candidate = by_name.get(spot, []), by_name.get(candidate, [])
    if len(rows_candidate) < MIN_TRIES or len(rows_spot) < SPOT_CHECK_MIN_TRIES:
        return None
    verdict = convergence_settled.settled(rows_spot, rows_candidate)
    if verdict is None or verdict["verdict"] is None:
        return None
    check = agreement(rows_spot, rows_candidate)
    check["agrees"] = verdict["verdict"] == "agrees"
    check["settled"] = {**verdict, "tries": len(rows_spot), "planned": planned_tries(spot)}
    return check


def summary(out: Path, protocol_run: str | None = None) -> dict:
    """The JSON of the benchmark, from every log in ``out``."""
    rows = read_rows(out)
    by_name = by_condition(rows)
    timed = convergence_cost.one_run(out, rows)
    cloths = {}
    for cloth in CLOTHS:
        reference, default, checks, basis = choose(by_name, timed, cloth)
        cloths[cloth] = {
            "reference": reference,
            "default": default,
            "agreements": checks,
            "default_chosen_by": basis,
            "provisional": provisional(by_name, cloth),
        }
    top = top_cloth(cloths)
    conditions = {n: condition_stats(by_name[n]) for n in sorted(by_name, key=_order)}
    skipped = not_droppable(out)
    for n, stats in conditions.items():
        c = CONDITIONS.get(n)
        stats["description"] = c.description if c else ""
        stats["planned_piles"] = c.piles if c else None
        # piles that could not be dropped under the condition, replaced by the next seeds
        stats["not_droppable"] = [
            {"seed": r["seed"], **r["not_droppable"]} for r in skipped if r["condition"] == n
        ]
    timings = convergence_pile20.read_pile20(out)
    import mujoco

    from towelsim import presets

    chosen = cloths[top]
    return {
        "reference": chosen["reference"],
        "default": chosen["default"],
        "protocol_run": protocol_run,
        "conditions": conditions,
        "pile20": convergence_pile20.pick(timings, chosen["default"]),
        "pile20_all": timings,
        "cloth": top,
        "agreements": chosen["agreements"],
        "default_chosen_by": chosen["default_chosen_by"],
        "cost_in_one_run": timed,
        "spot_check_first": spot_check_first(by_name),
        "provisional": chosen["provisional"],
        # every cloth model's own choice (the top-level keys are those of ``cloth``)
        "cloths": cloths,
        "rule": (
            f"reference: the finest uniform condition with >= {MIN_TRIES} tries, if it agrees "
            "with the finer spot check (none while either is unfinished, unless the spot "
            f"check has >= {SPOT_CHECK_MIN_TRIES} tries and its verdict is settled: the same "
            "whatever its remaining piles give); default: the "
            "cheapest condition (median cost of a try, its share of its pile's drop included; "
            "timed in one run, --cost, when that run has every candidate that could be the "
            "cheapest, else the campaign's) "
            f"with >= {MIN_TRIES} tries that meshes every towel of a pile alike (a finer top "
            "towel is measured on first tries only) and agrees with the reference; agrees: "
            "for both planners, the caught and GN = 1 shares differ by at most "
            f"{100 * MAX_DIFFERENCE:.0f} points and "
            "the 95 % interval of the difference (paired by pile) includes 0, and for each "
            "towel kind and scene the interval of the difference in the caught share (both "
            "planners, paired by pile) includes 0; each cloth model (plain, and bending "
            "corrected: the _bc conditions) has its own ladder, reference and default, and "
            "the reference and default named are those of the cloth that has a reference "
            "(both: the coarser reference; neither: the plain cloth's)"
        ),
        "mujoco": mujoco.__version__,
        "physics": presets.FAST.name,  # every mesh preset's physics
        "written": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }


def spot_check_first(by_name: dict[str, list[dict]]) -> dict:
    """The spot check as first planned: the next coarser uniform condition against the
    finest's first :data:`SPOT_CHECK_FIRST` piles (20 tries), once it has them; reported
    beside the verdict on all its piles, never used for choosing."""
    spot, candidate = FIRST_SPOT, FIRST_CANDIDATE
    if spot not in by_name or candidate not in by_name:
        return {}
    seeds = sorted({r["seed"] for r in by_name[spot]})[:SPOT_CHECK_FIRST]
    if len(seeds) < SPOT_CHECK_FIRST:
        return {}
    first = [r for r in by_name[spot] if r["seed"] in seeds]
    check = agreement(first, by_name[candidate])
    return {"spot": spot, "candidate": candidate, "seeds": seeds, "check": check}


def provisional(by_name: dict[str, list[dict]], cloth: str = "plain") -> dict:
    """Every condition of one cloth model against its finest uniform one with half its
    tries or more (the spot check aside), for reading while the campaign runs: never used
    for choosing."""
    spot = uniform_ladder(cloth)[0]
    by_name = {n: rows for n, rows in by_name.items() if _cloth(n) == cloth}
    ready = [
        n
        for n in by_name
        if n != spot
        and n in CONDITIONS
        and CONDITIONS[n].uniform
        and len(by_name[n]) >= planned_tries(n) // 2
    ]
    if not ready:
        return {}
    finest = min(ready, key=_spacing)
    return {
        "against": finest,
        "tries": len(by_name[finest]),
        "checks": {
            n: agreement(by_name[finest], rows)
            for n, rows in sorted(by_name.items(), key=lambda kv: _order(kv[0]))
            if n != finest
        },
    }


def top_cloth(cloths: dict[str, dict]) -> str:
    """The cloth model whose reference and default the report names: the one with a
    reference; of two, the one whose reference is coarser (the cheaper converged cloth;
    a tie, the first of :data:`CLOTHS`); of none, the plain cloth."""
    ready = [c for c in CLOTHS if cloths.get(c, {}).get("reference")]
    if not ready:
        return CLOTHS[0]
    return max(ready, key=lambda c: (_spacing(cloths[c]["reference"]), -CLOTHS.index(c)))


def _cloth(name: str) -> str:
    """A logged condition's cloth model (one this code does not know: the plain cloth)."""
    c = CONDITIONS.get(name)
    return c.cloth if c is not None else CLOTHS[0]


def _spacing(name: str) -> float:
    return CONDITIONS[name].grasp_spacing


def _order(name: str) -> tuple:
    c = CONDITIONS.get(name)
    if c is None:
        return (1, 0, 0.0, 0.0, name)
    return (0, CLOTHS.index(c.cloth), -c.grasp_spacing, -c.pile_spacing)


def markdown(s: dict) -> str:
    """``summary.md``: one row per condition and planner, then the choice."""
    from towelsim.reporting.stats import Interval

    def pct(d: dict) -> str:
        return Interval(**{k: (float("nan") if v is None else v) for k, v in d.items()}).percent()

    lines = [
        "# Convergence of the outcome with the cloth mesh (`towelsim bench convergence`)",
        "",
        f"MuJoCo {s['mujoco']}, physics `{s['physics']}`, pinch grasp model; one try per "
        "planner on each seeded pile (3 and 5 towels, table and basket, both towel kinds).",
        "",
        "| condition | pile / grasp mesh | piles | tries | caught | GN 0/1/2+ | GN = 1 | "
        "median try (s) | median pile (s) | median cost of a try (s) | refined / fell back |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, c in s["conditions"].items():
        g = c["gn"]
        lines.append(
            f"| `{name}` | {c['pile_spacing_mm']:g}"
            + (f" (top towel {c['top_spacing_mm']:g})" if c.get("top_spacing_mm") else "")
            + f" / {c['grasp_spacing_mm']:g} mm | "
            f"{c['piles']} | {c['tries']} | {pct(c['caught_ci'])} | {g['0']}/{g['1']}/{g['2+']} | "
            f"{pct(c['gn1_ci'])} | {c['try_s_median']} | {c['pile_s_median']} | "
            f"{c.get('cost_s_median')} | {c['refined']} / {c['fallbacks']} |"
        )
    warned = [
        f"`{n}` "
        + ", ".join(
            f"{w} in {k} of {c['pile_warnings']['recorded']} piles"
            for w, k in c["pile_warnings"]["piles_by_name"].items()
        )
        for n, c in s["conditions"].items()
        if (c.get("pile_warnings") or {}).get("piles_by_name")
    ]
    if warned:
        lines += ["", "MuJoCo warnings while the piles dropped: " + "; ".join(warned) + "."]
    kinds = [k for k in next(iter(s["conditions"].values()), {}).get("by_kind", {})]
    if kinds:
        lines += [
            "",
            "Caught per kind of pile (both planners; an aggregate that agrees can hide kinds "
            "that do not):",
            "",
            "| condition | " + " | ".join(k.replace("=", " = ") for k in kinds) + " |",
            "|---|" + "---|" * len(kinds),
        ]
        for name, c in s["conditions"].items():
            cells = [f"{c['by_kind'][k]['caught']}/{c['by_kind'][k]['tries']}" for k in kinds]
            lines.append(f"| `{name}` | " + " | ".join(cells) + " |")
    lines += ["", "| condition | planner | tries | caught | GN = 1 |", "|---|---|---|---|---|"]
    for name, c in s["conditions"].items():
        for p, q in c["planners"].items():
            lines.append(
                f"| `{name}` | {p} | {q['tries']} | {pct(q['caught_ci'])} | {pct(q['gn1_ci'])} |"
            )
    cloths = s.get("cloths") or {CLOTHS[0]: s}
    shown = [c for c in CLOTHS if c == CLOTHS[0] or any(_cloth(n) == c for n in s["conditions"])]
    for cloth in shown:
        lines += _cloth_section(s, cloth, cloths.get(cloth) or {}, several=len(shown) > 1)
    why = "" if s["reference"] else _no_reference(s, s.get("cloth", CLOTHS[0]))
    lines += [
        "",
        f"**Reference:** {s['reference'] or why}. "
        f"**Default:** {s['default'] or ('none yet' if why.startswith('none yet') else 'none')}.",
        "",
        f"Rule: {s['rule']}.",
    ]
    basis = s.get("default_chosen_by")
    if basis and basis["costs"]:
        costs = ", ".join(f"`{n}` {c} s" for n, c in sorted(basis["costs"].items()))
        lines.append(f"\nThe default was chosen by the {basis['source']}'s costs: {costs}.")
    if basis and basis["first_tries_only"]:
        names = ", ".join(f"`{n}`" for n in basis["first_tries_only"])
        lines.append(
            f"\n{names} agree with the reference on a pile's first try, but only the top "
            "towel is meshed finer there: from a pile's second try on (every protocol picks "
            "a pile on) the top is coarse cloth, so it is not a candidate for the default."
        )
    lines += convergence_cost.markdown(s.get("cost_in_one_run"))
    lines += convergence_pile20.markdown(s.get("pile20_all") or {})
    return "\n".join(lines) + "\n"


#: how the report names each cloth model's section
CLOTH_TITLES = {
    "plain": "the plain cloth",
    "corrected": "the corrected cloth (bending corrected per triangle size, the `_bc` conditions)",
}


def _cloth_section(s: dict, cloth: str, chosen: dict, several: bool) -> list[str]:
    """The agreements of one cloth model's ladder, its provisional verdicts, the power of
    its comparisons and, when the report has several cloths, its own reference."""
    title = "## Agreement" + (f": {CLOTH_TITLES[cloth]}" if several else "")
    lines = ["", title, ""]
    agreements = chosen.get("agreements") or {}
    for pair, check in agreements.items():
        if "highest_point" in check:
            lines.append(f"* {pair}: {_agreement_text(check)}{_settled_text(check)}")
    first = s.get("spot_check_first") or {}
    if first and _cloth(first["spot"]) == cloth:
        lines += [
            "",
            f"The spot check as first planned (`{first['spot']}`'s first {len(first['seeds'])} "
            f"piles, {len(PLANNERS) * len(first['seeds'])} tries; reported, not used for "
            f"choosing): `{first['candidate']}` {_agreement_text(first['check'])}.",
        ]
    gone = [
        (n, d)
        for n, c in s["conditions"].items()
        if _cloth(n) == cloth
        for d in c.get("not_droppable", [])
    ]
    if gone:
        lines += ["", "Piles that could not be dropped (each replaced by the next seed):", ""]
        lines += [
            f"* `{n}` pile {d['seed']}: {d['reason']} after {d['towels_dropped']} towels "
            f"({d['message']})"
            for n, d in gone
        ]
    prov = chosen.get("provisional") or {}
    if prov:
        lines += [
            "",
            f"Provisional, against `{prov['against']}` as it stands ({prov['tries']} tries; "
            "not used for choosing):",
            "",
        ]
        for name, check in prov["checks"].items():
            verdict = "agrees so far" if check["agrees"] else "does not agree"
            off = [k.replace("=", " = ") for k, v in check["kinds"].items() if not v["agrees"]]
            off += [
                f"{p} {share}"
                for p in PLANNERS
                for share in ("caught", "gn1")
                if not check[p][share]["agrees"]
            ]
            c = CONDITIONS.get(name)
            if check["agrees"] and c is not None and not c.whole_pile:
                verdict += " (on first tries: its top towel alone is fine, so not a default)"
            lines.append(f"* `{name}`: {verdict}" + (f" (off: {', '.join(off)})" if off else ""))
    widths = [
        (check[p][share]["difference"]["high"] - check[p][share]["difference"]["low"]) / 2
        for check in agreements.values()
        for p in PLANNERS
        if p in check
        for share in ("caught", "gn1")
        if check[p][share]["difference"].get("low") is not None
    ]
    if widths:
        lines += [
            "",
            f"The power of these comparisons: their 95 % intervals reach "
            f"±{100 * statistics.median(widths):.0f} points (median half-width), so "
            "*agrees* means that no larger difference was seen, not that the shares are "
            "equal.",
        ]
    if several:
        why = "" if chosen.get("reference") else _no_reference(s, cloth)
        ref = chosen.get("reference") or why
        default = chosen.get("default") or ("none yet" if why.startswith("none yet") else "none")
        lines += [
            "",
            f"Of {CLOTH_TITLES[cloth].split(' (')[0]}: reference {ref}; default {default}.",
        ]
    return lines


def _settled_text(check: dict) -> str:
    """What an unfinished spot check's settled verdict rests on, in words ("" if finished)."""
    settled = check.get("settled")
    if not settled:
        return ""
    rules = [
        f"the caught share on {b.replace('=', ' = ')}" if "=" in b else f"{b} share"
        for b in settled["because"]
    ]
    fails = f" ({', '.join(rules)} fails under every outcome)" if rules else ""
    return (
        f"; on {settled['tries']} of its {settled['planned']} tries, and **settled**: "
        f"it {settled['verdict']} whatever its {len(settled['left'])} remaining piles "
        f"({', '.join(map(str, settled['left']))}) give{fails}"
    )


def _no_reference(s: dict, cloth: str = "plain") -> str:
    """Why one cloth model has no reference: its spot check disagrees (finished, or
    settled), or it is not decided yet (and then what the next coarser pair says, if it has
    ruled)."""
    spot, candidate, coarser = uniform_ladder(cloth)[:3]
    agreements = (s.get("cloths") or {}).get(cloth, {}).get("agreements", s["agreements"])
    check = agreements.get(f"{candidate} vs {spot}")
    if check is None:
        text = f"none yet: the spot check `{spot}` has not ruled on `{candidate}`"
        below = agreements.get(f"{coarser} vs {candidate}")
        if below is not None and not below["agrees"]:
            text += (
                f" (`{coarser}` does not agree with `{candidate}`, so no coarser uniform mesh "
                "is converged)"
            )
        return text
    return (
        f"none: `{candidate}` does not agree with the spot check `{spot}`, so no uniform "
        f"mesh down to {CONDITIONS[candidate].grasp_spacing * 1000:g} mm is converged and a "
        "finer spot check is needed"
    )


def _agreement_text(check: dict) -> str:
    """One agreement (:func:`agreement`) in words: the verdict, each difference with its
    interval, and the kinds of pile that do not agree."""
    parts = []
    for p in PLANNERS:
        for share in ("caught", "gn1"):
            d = check[p][share]["difference"]
            interval = ""
            if d.get("low") is not None and d["low"] == d["low"]:
                interval = f" [{100 * d['low']:+.0f}, {100 * d['high']:+.0f}]"
            parts.append(
                f"{p} {share} {100 * (d['estimate'] or 0):+.1f} pt{interval}"
                f"{'' if check[p][share]['agrees'] else ' (no)'}"
            )
    for kind, k in check.get("kinds", {}).items():
        if not k["agrees"]:
            d = k["difference"]
            parts.append(
                f"caught on {kind.replace('=', ' = ')} {100 * d['estimate']:+.1f} pt "
                f"[{100 * d['low']:+.0f}, {100 * d['high']:+.0f}] (no)"
            )
    verdict = "agrees" if check["agrees"] else "does not agree"
    return f"{verdict} ({'; '.join(parts)})"


def figure(s: dict, path: Path) -> None:
    """Caught and GN = 1 shares against the grasp-scale spacing, per planner, the
    reference's intervals as bands; and the caught share per towel kind on the uniform
    meshes (both planners), where an aggregate can hide kinds that move apart."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from towelsim.reporting.stats import wilson

    ladders = {
        cloth: {
            n: c
            for n, c in s["conditions"].items()
            if n in CONDITIONS and CONDITIONS[n].uniform and CONDITIONS[n].cloth == cloth
        }
        for cloth in CLOTHS
    }
    ladders = {cloth: u for cloth, u in ladders.items() if u}
    if not ladders:
        return
    #: each cloth model's line style and marker; its label suffix
    style = {"plain": ("-", "o", ""), "corrected": ("--", "D", ", corrected")}
    fig, axes = plt.subplots(1, 3, figsize=(15, 4), sharey=True)
    for cloth, uniform in ladders.items():
        ls, marker, suffix = style[cloth]
        xs = [c["grasp_spacing_mm"] for c in uniform.values()]
        for kind, colour in zip(KINDS, ("tab:green", "tab:purple"), strict=True):
            counts = [c["by_kind"][f"towel={kind}"] for c in uniform.values()]
            ci = [wilson(k["caught"], k["tries"]) for k in counts]
            axes[2].errorbar(
                xs,
                [100 * d.estimate for d in ci],
                yerr=[
                    [100 * (d.estimate - d.low) for d in ci],
                    [100 * (d.high - d.estimate) for d in ci],
                ],
                marker=marker,
                ls=ls,
                capsize=3,
                color=colour,
                label=kind + suffix,
            )
        for ax, share in zip(axes[:2], ("caught", "gn1"), strict=True):
            for p, colour in zip(PLANNERS, ("tab:blue", "tab:orange"), strict=True):
                ci = [c["planners"][p][f"{share}_ci"] for c in uniform.values()]
                est = [100 * (d["estimate"] or 0) for d in ci]
                err = [
                    [100 * ((d["estimate"] or 0) - (d["low"] or 0)) for d in ci],
                    [100 * ((d["high"] or 0) - (d["estimate"] or 0)) for d in ci],
                ]
                ax.errorbar(
                    xs,
                    est,
                    yerr=err,
                    marker=marker,
                    ls=ls,
                    capsize=3,
                    color=colour,
                    label=p + suffix,
                )
    axes[2].set_title("pads closed on cloth, per towel kind (uniform meshes)")
    axes[2].legend(fontsize=8)
    for ax, share, title in zip(
        axes[:2], ("caught", "gn1"), ("pads closed on cloth", "GN = 1"), strict=True
    ):
        for p, colour in zip(PLANNERS, ("tab:blue", "tab:orange"), strict=True):
            ref = s["reference"]
            if ref in s["conditions"]:
                d = s["conditions"][ref]["planners"][p][f"{share}_ci"]
                ax.axhspan(100 * (d["low"] or 0), 100 * (d["high"] or 0), color=colour, alpha=0.12)
            for name, c in s["conditions"].items():
                if name not in CONDITIONS or CONDITIONS[name].uniform:
                    continue
                d = c["planners"][p][f"{share}_ci"]
                # the top towel dropped fine; the corrected cloth
                marker = "^" if c.get("top_spacing_mm") else "s"
                marker = "P" if _cloth(name) != CLOTHS[0] else marker
                ax.plot(
                    c["grasp_spacing_mm"],
                    100 * (d["estimate"] or 0),
                    marker,
                    color=colour,
                    mfc="none",
                )
        ax.set_title(title)
    for ax in axes:
        ax.set_xlabel("cloth spacing where the pads close (mm)")
        ax.invert_xaxis()
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("share of tries (%)")
    from matplotlib.lines import Line2D

    handles, _ = axes[0].get_legend_handles_labels()
    handles += [
        Line2D([], [], marker="s", ls="", mfc="none", color="grey", label="multi-resolution"),
        Line2D([], [], marker="^", ls="", mfc="none", color="grey", label="… top towel fine"),
        Line2D([], [], marker="P", ls="", mfc="none", color="grey", label="… corrected cloth"),
    ]
    axes[0].legend(handles=handles, fontsize=8)
    ref = s["reference"] or "none yet"
    fig.suptitle(f"Outcome against mesh spacing (bands: reference {ref}, 95 % Wilson)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(out: Path, protocol_run: str | None, json_path: Path | None) -> dict:
    s = summary(out, protocol_run)
    text = json.dumps(s, indent=2) + "\n"
    (out / "convergence.json").write_text(text)
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(text)
    (out / "summary.md").write_text(markdown(s))
    figure(s, out / "convergence.png")
    return s


def run(args: argparse.Namespace) -> int:
    from towelsim.commands import STOPPED, deadline
    from towelsim.errors import ConfigError

    unknown = [n for n in [*args.conditions, *args.cost, args.pile20] if n and n not in CONDITIONS]
    if unknown:
        raise ConfigError(f"unknown conditions {unknown}; choose from {sorted(CONDITIONS)}")
    if args.piles is not None and args.piles < 1:
        raise ConfigError(f"--piles must be at least 1, got {args.piles}")
    if args.cost_piles < 1:
        raise ConfigError(f"--cost-piles must be at least 1, got {args.cost_piles}")
    if args.pile20_tries < 1:
        raise ConfigError(f"--pile20-tries must be at least 1, got {args.pile20_tries}")
    args.out.mkdir(parents=True, exist_ok=True)
    protocol = args.protocol_run
    if protocol is None and (args.out / "convergence.json").exists():
        protocol = json.loads((args.out / "convergence.json").read_text()).get("protocol_run")
    finished = True
    if not args.report:
        stop_at = deadline(args.stop_after)
        for name in args.conditions:
            c = CONDITIONS[name]
            finished &= run_condition(
                args.out, c, args.piles or c.piles, stop_at, args.shard, args.until_settled
            )
            if not finished:
                break
        if finished and args.cost:
            finished = convergence_cost.run_cost(args.out, args.cost, args.cost_piles, stop_at)
        if finished and args.pile20:
            finished = convergence_pile20.run_pile20(
                args.out, CONDITIONS[args.pile20], args.pile20_tries, stop_at
            )
    s = write_report(args.out, protocol, args.json)
    print(markdown(s))
    return 0 if finished else STOPPED
