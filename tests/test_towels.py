"""Towel kinds: the derived shell parameters, the registry, and a simulated ASTM D1388 test.

The cantilever tests check the MuJoCo cloth against the bending length each kind cites.
At the scenes' default mesh spacing (3 cm) the D1388 overhang (2c = 5-6 cm) spans two grid
cells, and the discrete hinge bending of the shell droops far more than the continuum
(c reads about 0.76 of the cited value under MuJoCo 4.2, 0.70 under 4.1); the error falls
steadily as the mesh is refined (0.91 at 1 cm, 0.96 at 5 mm under 4.2), so the mapping
from ``G`` to ``(E, t)`` is right in the continuum limit and the shortfall is
discretisation. That case is kept as a strict xfail so that it is seen, not hidden; see
``SCENE_SPACING_REASON``.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from towelsim.errors import ConfigError
from towelsim.sim.material_tests import (
    ASTM_D1388_ANGLE,
    CantileverConfig,
    cantilever_test,
    elastica_bending_length,
    elastica_tip_angle,
    peirce_bending_length,
    square_cells,
)
from towelsim.sim.towels import GRAVITY, SQUARE_TOWEL, TOWEL, TOWEL_KINDS, get_towel_kind

KINDS = [TOWEL, SQUARE_TOWEL]
IDS = [k.name for k in KINDS]
TOLERANCE = 0.15
#: A mesh fine enough to resolve the D1388 overhang (10-12 cells along it).
FINE = CantileverConfig(spacing=0.005)
SCENE_SPACING_REASON = (
    "discretisation: at 3 cm spacing the 2c overhang is two cells and the discrete hinge "
    "shell reads c ~ 0.76 of the cited value (0.96 at 5 mm, MuJoCo 4.2); refine the mesh or "
    "add a documented spacing-dependent correction, do not tune the fabric parameters (the "
    "plain cloth, SceneConfig's default; the correction, which the default preset turns on, is "
    "SceneConfig.bending_correction, below)"
)


# -- derived quantities --------------------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS, ids=IDS)
def test_mass_is_area_times_areal_density(kind):
    assert kind.area == pytest.approx(kind.size[0] * kind.size[1])
    assert kind.mass == pytest.approx(kind.area * kind.mass_per_area)


@pytest.mark.parametrize("kind", KINDS, ids=IDS)
def test_flexural_rigidity_is_peirce(kind):
    assert kind.flexural_rigidity == pytest.approx(
        kind.mass_per_area * GRAVITY * kind.bending_length**3
    )


@pytest.mark.parametrize("kind", KINDS, ids=IDS)
def test_shell_matches_membrane_and_bending_stiffness(kind):
    e, t, nu = kind.young, kind.shell_thickness, kind.poisson
    assert e * t == pytest.approx(kind.membrane_stiffness, rel=1e-12)
    plate = e * t**3 / (12.0 * (1.0 - nu**2))  # MuJoCo's shell rigidity D
    assert plate == pytest.approx(kind.flexural_rigidity, rel=1e-12)


@pytest.mark.parametrize("kind", KINDS, ids=IDS)
def test_shell_is_thinner_than_the_fabric(kind):
    """Cloth bends far more easily than a plate of its own thickness and tensile stiffness."""
    assert 0.0 < kind.shell_thickness < kind.thickness
    assert kind.radius == pytest.approx(0.5 * kind.thickness)


def test_bending_yield_strain_is_outer_fibre_strain():
    kind = TOWEL
    expected = 0.5 * kind.bending_yield_curvature * kind.shell_thickness
    assert kind.bending_yield_strain == pytest.approx(expected)


def test_grid_count_and_bad_spacing():
    assert TOWEL.grid_count(0.03) == (18, 11)
    assert SQUARE_TOWEL.grid_count(1.0) == (2, 2)
    with pytest.raises(ValueError, match="spacing must be positive"):
        TOWEL.grid_count(0.0)


# -- registry ------------------------------------------------------------------------------
def test_registry_round_trip():
    for name, kind in TOWEL_KINDS.items():
        assert get_towel_kind(name) is kind
        assert kind.name == name


def test_unknown_kind_is_config_error_listing_known_ones():
    with pytest.raises(ConfigError, match="unknown towel kind 'bath_towel'") as info:
        get_towel_kind("bath_towel")
    assert all(name in str(info.value) for name in TOWEL_KINDS)
    assert isinstance(info.value, ValueError)


# -- the D1388 formulas against the elastica ---------------------------------------------
def test_d1388_angle_is_the_elastica_at_twice_the_bending_length():
    assert elastica_tip_angle(2.0) == pytest.approx(ASTM_D1388_ANGLE, abs=0.05)


@pytest.mark.parametrize("ratio", [1.2, 1.6, 2.0, 2.4, 3.0])
def test_peirce_formula_tracks_the_elastica(ratio):
    """Peirce's fit reads high by at most a few percent over the usual range of droops."""
    angle = elastica_tip_angle(ratio)
    c = peirce_bending_length(ratio, angle)
    assert 1.0 <= c <= 1.07
    assert elastica_bending_length(ratio, angle) == pytest.approx(1.0, rel=1e-6)


def test_peirce_at_the_d1388_angle_is_half_the_overhang():
    assert peirce_bending_length(1.0, ASTM_D1388_ANGLE) == pytest.approx(0.5, rel=0.02)
    with pytest.raises(ValueError, match="tip angle"):
        peirce_bending_length(1.0, 90.0)


# -- simulated cantilever ------------------------------------------------------------------
@pytest.fixture(scope="module")
def fine_results():
    return {k.name: cantilever_test(k, config=FINE) for k in KINDS}


@pytest.mark.parametrize("kind", KINDS, ids=IDS)
def test_cantilever_reads_cited_bending_length(kind, fine_results):
    r = fine_results[kind.name]
    assert r.settled and r.warnings == 0
    assert r.overhang == pytest.approx(2.0 * kind.bending_length)
    assert r.bending_length == pytest.approx(kind.bending_length, rel=TOLERANCE)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=SCENE_SPACING_REASON)
@pytest.mark.parametrize("kind", KINDS, ids=IDS)
def test_cantilever_at_scene_spacing(kind):
    r = cantilever_test(kind, config=CantileverConfig(spacing=0.03))
    assert r.settled and r.warnings == 0
    assert r.bending_length == pytest.approx(kind.bending_length, rel=TOLERANCE)


@pytest.mark.parametrize("kind", KINDS, ids=IDS)
def test_cantilever_at_scene_spacing_with_the_bending_correction(kind):
    """The documented correction (``towelsim.sim.bending``) on the 3 cm scene mesh: on
    square cells, as a towel's grid has them, the cited bending length is read."""
    cfg = square_cells(2.0 * kind.bending_length, 0.03, bending_correction=True)
    r = cantilever_test(kind, config=cfg)
    assert r.settled and r.warnings == 0
    assert r.bending_length == pytest.approx(kind.bending_length, rel=0.01)


@pytest.mark.parametrize("kind", KINDS, ids=IDS)
def test_crease_plasticity_leaves_the_bending_length_alone(kind):
    """Only creases tighter than 1/kappa_y set; the D1388 cantilever stays elastic."""
    assert kind.bending_yield_curvature > 2.0 / kind.bending_length  # clamp curvature ~ 2/c
    cfg = dataclasses.replace(FINE, bending_yield_strain=kind.bending_yield_strain)
    r = cantilever_test(kind, config=cfg)
    assert r.settled
    assert r.bending_length == pytest.approx(kind.bending_length, rel=TOLERANCE)


def test_cantilever_converges_with_mesh_refinement():
    ratios = [
        cantilever_test(TOWEL, config=CantileverConfig(spacing=h)).bending_length
        / TOWEL.bending_length
        for h in (0.03, 0.015, 0.0075)
    ]
    assert ratios[0] < ratios[1] < ratios[2] < 1.0
    assert 1.0 - ratios[2] < 0.5 * (1.0 - ratios[0])


def test_cantilever_equilibrium_does_not_depend_on_drag(fine_results):
    slow = dataclasses.replace(FINE, drag_time=0.5, settle_speed=5e-6, max_time=40.0)
    r = cantilever_test(TOWEL, config=slow)
    assert r.settled
    assert r.angle == pytest.approx(fine_results[TOWEL.name].angle, abs=0.3)


def test_cantilever_is_deterministic(fine_results):
    again = cantilever_test(SQUARE_TOWEL, config=FINE)
    assert again == fine_results[SQUARE_TOWEL.name]


def test_cantilever_geometry():
    r = cantilever_test(TOWEL, overhang=0.05, config=CantileverConfig(spacing=0.03))
    assert (r.cells_along, r.cells_across) == (2, 1)
    assert math.isfinite(r.bending_length)
    with pytest.raises(ValueError, match="bad cantilever geometry"):
        cantilever_test(TOWEL, overhang=-0.01)
