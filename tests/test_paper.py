"""The paper's tables as packaged data, and the protocols built from them."""

from __future__ import annotations

import dataclasses

import pytest
from towelsim.experiments import protocols

from towelsim import presets
from towelsim.errors import ConfigError
from towelsim.paper.tables import overall, paper_tables
from towelsim.runs.study import FIXED_TRIES, UNTIL_EMPTY, experiment_seeds


def test_paper_totals_are_the_published_ones():
    tables = paper_tables()
    assert overall().gn1 == 692 and overall().tries == 868
    assert [tables[n].total.tries for n in (1, 2, 3, 4)] == [225, 223, 215, 205]
    assert (tables[5].total.gn1, tables[5].total.tries) == (64, 100)
    assert (tables[6].total.gn1, tables[6].total.tries) == (75, 100)
    assert tables[3].experiments[2].tries == 24  # printed as 18 in the article


def test_paper_settings():
    tables = paper_tables()
    assert {(t.scene, t.towel) for n, t in tables.items() if n <= 4} == {
        ("table", "towel"),
        ("table", "square_towel"),
        ("basket", "towel"),
        ("basket", "square_towel"),
    }
    assert tables[5].planner == "highest_point" and tables[6].planner == "convex_wrinkle"


def test_table_specs_follow_the_paper_by_default():
    specs = protocols.table_specs(protocols.ReproduceConfig())
    by_table = {n: [s for s in specs if s.arm == f"table_{n}"] for n in range(1, 7)}
    assert [len(by_table[n]) for n in range(1, 7)] == [10, 10, 10, 10, 5, 5]
    assert all(s.towels == 20 for s in specs)
    assert {s.protocol for n in (1, 2, 3, 4) for s in by_table[n]} == {UNTIL_EMPTY}
    assert {(s.protocol, s.tries) for n in (5, 6) for s in by_table[n]} == {(FIXED_TRIES, 20)}
    assert by_table[1][0].tries == 60  # the cap: three tries per towel


def test_tables_5_and_6_share_their_piles_and_others_do_not():
    specs = protocols.table_specs(protocols.ReproduceConfig())
    seeds = {(s.arm, s.experiment): (s.pile_seed, s.camera_seed) for s in specs}
    for e in range(1, 6):
        assert seeds[("table_5", e)] == seeds[("table_6", e)]
    others = [v for (arm, _), v in seeds.items() if arm not in ("table_5", "table_6")]
    assert len(set(others)) == len(others) == 40


def test_an_experiments_seeds_do_not_depend_on_the_other_tables():
    alone = protocols.table_specs(protocols.ReproduceConfig(tables=(2,), experiments=3))
    every = protocols.table_specs(protocols.ReproduceConfig(experiments=3))
    assert alone == [s for s in every if s.arm == "table_2"]
    assert experiment_seeds(0, 2, 1) != experiment_seeds(1, 2, 1)


def test_compare_specs_pair_piles_across_planners_and_split_tries():
    cfg = protocols.CompareConfig(planners=("highest_point", "convex_wrinkle"), tries=45)
    specs = protocols.compare_specs(cfg)
    for planner in cfg.planners:
        mine = [s for s in specs if s.arm == planner]
        assert [s.tries for s in mine] == [20, 20, 5]
    hp = [s.pile_seed for s in specs if s.arm == "highest_point"]
    cw = [s.pile_seed for s in specs if s.arm == "convex_wrinkle"]
    assert hp == cw
    table5 = protocols.table_specs(protocols.ReproduceConfig(tables=(5,)))
    assert hp == [s.pile_seed for s in table5][:3]


def test_the_protocols_name_the_pile_generator_the_preset_or_the_option_chose():
    """A run's identity says how its piles were made: the preset's generator, or the one
    asked for, by name in every experiment and in its stack's scene settings."""
    hung = protocols.ReproduceConfig(tables=(1,), physics="coarse", generator="hang")
    fast = protocols.compare_specs(protocols.CompareConfig(tries=20, physics="fast"))
    asked = protocols.CompareConfig(tries=20, physics="coarse", generator="hang")
    assert {s.generator for s in protocols.table_specs(hung)} == {"hang"}
    assert {s.generator for s in fast} == {presets.get_preset("fast").generator}
    assert {s.generator for s in protocols.compare_specs(asked)} == {"hang"}
    assert protocols.table_specs(hung)[0].stack().scene.hang is not None
    assert fast[0].stack().scene.hang is None


@pytest.mark.parametrize(
    "change",
    [{"tables": (7,)}, {"experiments": 0}, {"towels": 0}, {"physics": "nope"}, {"generator": "x"}],
)
def test_bad_reproduce_settings_are_config_errors(change):
    with pytest.raises(ConfigError):
        protocols.table_specs(dataclasses.replace(protocols.ReproduceConfig(), **change))


def test_bad_compare_settings_are_config_errors():
    with pytest.raises(ConfigError):
        protocols.compare_specs(protocols.CompareConfig(planners=("highest_point",)))
    with pytest.raises(ConfigError):
        protocols.compare_specs(protocols.CompareConfig(planners=("highest_point", "nope")))
