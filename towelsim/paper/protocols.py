"""The paper's protocols (§4) as experiment specs for ``towelsim reproduce`` and ``compare``.

* Tables 1–4: the convex-wrinkle planner on {table, basket} × {towel, square_towel}, ten
  experiments each, every one a freshly dropped pile of 20 towels picked until no towel
  is left; every try counts. A cap of ``max_tries`` tries (default three per towel; the
  paper's longest experiment took 29 tries for 20 towels) stops a planner that cannot
  empty the pile.
* Tables 5–6: square towels on the table, highest point (5) versus convex wrinkle (6),
  five piles × 20 tries. Both tables use the *same* five seeded piles and camera noise
  (they share a pile key), so the comparison is paired. The paper does not say how many
  towels these piles had; the default is the 20 of Tables 1–4. When a pile empties before
  its 20 tries, the lifted towels are dropped again (a refill, reported in the tables).
* ``towelsim compare``: the Table 5/6 protocol for any planners and any number of tries,
  on the same pile key, so its first five piles are those of Tables 5 and 6.
"""

from __future__ import annotations

import dataclasses
import math

from towelsim.errors import ConfigError
from towelsim.paper.tables import (
    FIXED_TRIES as PAPER_FIXED,
)
from towelsim.paper.tables import (
    PAIRED_TABLES,
    PAPER_EXPERIMENTS,
    PAPER_PILE_SIZE,
    PAPER_TRIES_PER_PILE,
    paper_tables,
)
from towelsim.runs.study import FIXED_TRIES, UNTIL_EMPTY, ExperimentSpec, experiment_seeds

TABLES = tuple(sorted(PAPER_EXPERIMENTS))
#: the pile key of the paired Tables 5 and 6 (and of ``towelsim compare``)
PAIRED_PILE_KEY = 56
#: grasp pictures are kept for the first experiments of each table only
GALLERY_EXPERIMENTS = 2


@dataclasses.dataclass(frozen=True)
class ReproduceConfig:
    """What ``towelsim reproduce`` runs (defaults: the paper's protocol).

    Attributes:
        tables: table numbers (1–6).
        experiments: experiments per table (``None``: the paper's 10 or 5).
        towels: towels per pile.
        tries: tries per pile in Tables 5–6.
        max_tries: most tries per pile in Tables 1–4 (``None``: three per towel).
        seed: seed of the whole run; every pile's seeds derive from it.
        physics: physics preset name (``None``: ``presets.DEFAULT_PRESET``).
        grasp_model: how cloth is held, ``pinch`` (the default) or ``contact``.
        generator: how the towels are crumpled (``towelsim.presets.GENERATORS``;
            ``None``: the physics preset's).
        gallery: grasp pictures kept per outcome (success, failure) per experiment, in the
            first :data:`GALLERY_EXPERIMENTS` experiments of each table.
    """

    tables: tuple[int, ...] = TABLES
    experiments: int | None = None
    towels: int = PAPER_PILE_SIZE
    tries: int = PAPER_TRIES_PER_PILE
    max_tries: int | None = None
    seed: int = 0
    physics: str | None = None
    gallery: int = 1
    grasp_model: str = "pinch"
    generator: str | None = None

    def validate(self) -> None:
        unknown = sorted(set(self.tables) - set(TABLES))
        if unknown or not self.tables:
            raise ConfigError(f"unknown table(s) {unknown}; choose from {list(TABLES)} or all")
        if self.experiments is not None and self.experiments < 1:
            raise ConfigError(f"--experiments must be at least 1, got {self.experiments}")
        if self.towels < 1 or self.tries < 1 or (self.max_tries or 1) < 1:
            raise ConfigError("--towels, --tries and --max-tries must be at least 1")


#: ``--quick``: the smoke variant, a few minutes on two cores
QUICK = {"experiments": 1, "towels": 2, "tries": 3, "max_tries": 4}


def table_specs(cfg: ReproduceConfig) -> list[ExperimentSpec]:
    """Every experiment of the chosen tables, seeded from (seed, pile key, experiment).

    They run experiment by experiment (experiment 1 of every table, then 2, ...): a long run
    stopped part-way, or looked at with ``--report``, has something of every table, and
    Tables 5 and 6 hold whole pairs.
    """
    cfg.validate()
    physics = _preset_name(cfg.physics)
    generator = _generator(cfg.generator, physics)
    specs = []
    for number in cfg.tables:
        table = paper_tables()[number]
        fixed = table.protocol == PAPER_FIXED
        count = cfg.experiments or PAPER_EXPERIMENTS[number]
        key = PAIRED_PILE_KEY if number in PAIRED_TABLES else number
        for e in range(1, count + 1):
            pile_seed, camera_seed = experiment_seeds(cfg.seed, key, e)
            specs.append(
                ExperimentSpec(
                    arm=f"table_{number}",
                    experiment=e,
                    scene=table.scene,
                    towel=table.towel,
                    planner=table.planner,
                    towels=cfg.towels,
                    protocol=FIXED_TRIES if fixed else UNTIL_EMPTY,
                    tries=cfg.tries if fixed else (cfg.max_tries or 3 * cfg.towels),
                    pile_seed=pile_seed,
                    camera_seed=camera_seed,
                    physics=physics,
                    gallery=cfg.gallery if e <= GALLERY_EXPERIMENTS else 0,
                    grasp_model=cfg.grasp_model,
                    generator=generator,
                )
            )
    specs.sort(key=lambda s: s.experiment)  # stable: table order within an experiment
    return specs


@dataclasses.dataclass(frozen=True)
class CompareConfig:
    """What ``towelsim compare`` runs: the Table 5/6 protocol for several planners.

    Attributes:
        planners: registered planner names (at least two).
        tries: tries per planner in all, split into piles of ``tries_per_pile``.
        generator: as in :class:`ReproduceConfig`; the rest as there and in ``towelsim pick``.
    """

    planners: tuple[str, ...] = ("highest_point", "convex_wrinkle")
    tries: int = 100
    tries_per_pile: int = PAPER_TRIES_PER_PILE
    towels: int = PAPER_PILE_SIZE
    scene: str = "table"
    towel: str = "square_towel"
    seed: int = 0
    physics: str | None = None
    gallery: int = 1
    grasp_model: str = "pinch"
    generator: str | None = None

    def validate(self) -> None:
        from towelsim.planners import registry

        if len(self.planners) < 2 or len(set(self.planners)) != len(self.planners):
            raise ConfigError(f"--planners needs two or more distinct names, got {self.planners}")
        for name in self.planners:
            registry.spec(name)
        if min(self.tries, self.tries_per_pile, self.towels) < 1:
            raise ConfigError("--tries, --tries-per-pile and --towels must be at least 1")


def compare_specs(cfg: CompareConfig) -> list[ExperimentSpec]:
    """Pile j of every planner shares its seeds: the comparison is paired by pile.

    The experiments run pile by pile (pile 1 of every planner, then pile 2, ...), so a long
    comparison that is stopped part-way, or looked at with ``--report``, holds whole pairs.
    """
    cfg.validate()
    physics = _preset_name(cfg.physics)
    generator = _generator(cfg.generator, physics)
    piles = math.ceil(cfg.tries / cfg.tries_per_pile)
    specs = []
    for j in range(1, piles + 1):
        pile_seed, camera_seed = experiment_seeds(cfg.seed, PAIRED_PILE_KEY, j)
        tries = min(cfg.tries_per_pile, cfg.tries - (j - 1) * cfg.tries_per_pile)
        for planner in cfg.planners:
            specs.append(
                ExperimentSpec(
                    arm=planner,
                    experiment=j,
                    scene=cfg.scene,
                    towel=cfg.towel,
                    planner=planner,
                    towels=cfg.towels,
                    protocol=FIXED_TRIES,
                    tries=tries,
                    pile_seed=pile_seed,
                    camera_seed=camera_seed,
                    physics=physics,
                    gallery=cfg.gallery if j <= GALLERY_EXPERIMENTS else 0,
                    grasp_model=cfg.grasp_model,
                    generator=generator,
                )
            )
    return specs


def _generator(name: str | None, physics: str) -> str:
    """The pile generator by name: ``name``, or the preset's."""
    from towelsim.presets import get_preset, hang_config

    if name is None:
        return get_preset(physics).generator
    hang_config(name)  # refuses an unknown name
    return name


def _preset_name(name: str | None) -> str:
    from towelsim.presets import get_preset

    return get_preset(name).name
