"""GN scoring on hand-built configurations whose answer is known."""

from __future__ import annotations

import numpy as np

from towelsim.robot.outcome import Failure, carried_towels, footprint, gn_column, lifted_towels

SUPPORT = 0.75


def sheet(z_low: float, z_high: float, n: int = 20) -> np.ndarray:
    """A towel whose vertices span heights z_low..z_high."""
    z = np.linspace(z_low, z_high, n)
    return np.column_stack([np.zeros(n), np.zeros(n), z])


def test_pile_at_rest_has_nothing_lifted():
    towels = [sheet(0.752, 0.760), sheet(0.756, 0.790)]
    assert lifted_towels(towels, SUPPORT) == []


def test_one_hanging_towel_is_lifted():
    towels = [sheet(0.752, 0.760), sheet(0.90, 1.20), sheet(0.756, 0.790)]
    assert lifted_towels(towels, SUPPORT) == [1]


def test_towel_touching_the_pile_is_not_lifted():
    # hangs from the gripper but its hem still lies on the pile (top 0.79): dragged, not lifted
    towels = [sheet(0.752, 0.790), sheet(0.785, 1.20)]
    assert lifted_towels(towels, SUPPORT) == []


def test_towel_hanging_from_a_lifted_towel_counts():
    towels = [sheet(0.752, 0.76), sheet(1.0, 1.3), sheet(0.85, 1.05)]
    assert lifted_towels(towels, SUPPORT) == [1, 2]


def test_fixed_point_removes_towels_resting_on_lower_lifted_ones():
    # towel 2 is clear of the support but rests on towel 1, which rests on the pile
    towels = [sheet(0.752, 0.80), sheet(0.79, 0.85), sheet(0.84, 0.9)]
    assert lifted_towels(towels, SUPPORT) == []


def test_empty_scene_and_margin():
    assert lifted_towels([], SUPPORT) == []
    towels = [sheet(0.765, 0.80)]
    assert lifted_towels(towels, SUPPORT, margin=0.02) == []
    assert lifted_towels(towels, SUPPORT, margin=0.01) == [0]


def test_gn_columns_and_failure_names():
    assert [gn_column(g) for g in (0, 1, 2, 5)] == [0, 1, 2, 2]
    assert Failure("unreachable") is Failure.UNREACHABLE
    assert Failure.NONE.value == "none"


# -- the paper's reading: carried out of the pile's footprint ----------------------------------
def _sheet(x: float, y: float, z: float) -> np.ndarray:
    return np.array([[x - 0.1, y, z], [x + 0.1, y, z], [x, y + 0.1, z - 0.2]])


PILE = footprint([_sheet(0.0, 0.0, 0.76), _sheet(0.1, 0.05, 0.77)])


def test_a_towel_beside_the_pile_touching_nothing_is_carried():
    towels = [_sheet(0.0, 0.0, 0.76), _sheet(0.45, -0.6, 1.2)]
    assert carried_towels(towels, PILE, grounded={0}, touching=set()) == [1]


def test_a_towel_still_over_the_pile_or_touching_the_scene_is_not():
    over = [_sheet(0.05, 0.0, 0.9)]  # lifted but not carried out of the footprint
    assert carried_towels(over, PILE, grounded=set(), touching=set()) == []
    dragged = [_sheet(0.45, -0.6, 0.76)]  # beside the pile, but on the support
    assert carried_towels(dragged, PILE, grounded={0}, touching=set()) == []


def test_a_clump_counts_every_towel_and_a_tie_to_the_pile_counts_none():
    towels = [_sheet(0.0, 0.0, 0.76), _sheet(0.45, -0.6, 1.2), _sheet(0.46, -0.6, 1.19)]
    assert carried_towels(towels, PILE, grounded={0}, touching={(1, 2)}) == [1, 2]
    # the hanging pair still touches a towel lying in the pile: held by the pile
    assert carried_towels(towels, PILE, grounded={0}, touching={(1, 2), (0, 2)}) == []
