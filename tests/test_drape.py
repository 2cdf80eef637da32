"""The simulated drape test: the specimen mesh, the shadow area, the DC's bounds, the cloth.

Cheap by construction: the physics cases run on the coarse (5 cm) mesh or the 3 cm one,
about a second each.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from towelsim.errors import ConfigError
from towelsim.sim.drape import (
    ASTM_D4848,
    DrapeConfig,
    count_nodes,
    drape_coefficient,
    drape_test,
    projected_area,
    specimen_mesh,
    triangle_areas,
)
from towelsim.sim.drape import build_spec as drape_spec
from towelsim.sim.scene import PhysicsConfig, SceneConfig, build_spec
from towelsim.sim.towels import SQUARE_TOWEL, TOWEL

KINDS = [TOWEL, SQUARE_TOWEL]
IDS = [k.name for k in KINDS]


# -- the flat specimen and its area --------------------------------------------------------
@pytest.mark.parametrize("spacing", [0.05, 0.03, 0.015])
def test_specimen_mesh_covers_the_circle(spacing):
    mesh = specimen_mesh(0.30, 0.18, spacing)
    area = triangle_areas(mesh.points, mesh.triangles).sum()
    n = len(mesh.rim)  # the inscribed polygon of the edge ring
    assert area == pytest.approx(0.5 * n * 0.15**2 * math.sin(2 * math.pi / n), rel=1e-9)
    assert mesh.vertex_areas().sum() == pytest.approx(area, rel=1e-12)
    radius = np.hypot(*mesh.points.T)
    assert radius.max() == pytest.approx(0.15)
    assert np.allclose(radius[mesh.rim], 0.15)
    assert radius[mesh.clamped].max() == pytest.approx(0.09)
    spacings = np.linalg.norm(np.diff(mesh.points[mesh.rim], axis=0), axis=1)
    assert spacings == pytest.approx(spacing, rel=0.1)


def test_projected_area_of_a_flat_disc_is_its_area():
    mesh = specimen_mesh(0.30, 0.18, 0.03)
    exact = triangle_areas(mesh.points, mesh.triangles).sum()
    assert projected_area(mesh.points, mesh.triangles, 0.001) == pytest.approx(exact, rel=5e-3)
    assert projected_area(mesh.points, mesh.triangles, 0.0005) == pytest.approx(exact, rel=2e-3)


def test_projected_area_counts_overlaps_once():
    square = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.1, 0.1, 0.0], [0.0, 0.1, 0.0]])
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    folded = np.vstack([square, square + [0.0, 0.0, 0.01]])  # a second layer on top
    both = np.vstack([tris, tris + 4])
    assert projected_area(square, tris) == pytest.approx(0.01, rel=1e-6)
    assert projected_area(folded, both) == pytest.approx(0.01, rel=1e-6)
    tilted = square * [1.0, math.cos(0.5), 1.0] + [[0, 0, 0], [0, 0, 0], [0, 0, 0.05], [0, 0, 0.05]]
    assert projected_area(tilted, tris) == pytest.approx(0.01 * math.cos(0.5), rel=2e-2)


def test_drape_coefficient_formula():
    assert drape_coefficient(0.07, 0.02, 0.07) == 1.0
    assert drape_coefficient(0.02, 0.02, 0.07) == 0.0
    assert drape_coefficient(0.045, 0.02, 0.07) == pytest.approx(0.5)
    with pytest.raises(ConfigError):
        drape_coefficient(0.05, 0.07, 0.02)


def test_nodes_are_the_bulges_of_the_edge():
    phi = np.linspace(0.0, 2.0 * math.pi, 64, endpoint=False)
    for nodes in (4, 5, 7):
        radius = 0.12 + 0.02 * np.cos(nodes * phi + 0.3)
        rim = np.stack([radius * np.cos(phi), radius * np.sin(phi)], axis=1)
        assert count_nodes(rim, 0.005) == nodes
    flat = np.stack([0.15 * np.cos(phi), 0.15 * np.sin(phi)], axis=1)
    assert count_nodes(flat, 0.005) == 0


# -- configuration -------------------------------------------------------------------------
@pytest.mark.parametrize(
    "change",
    [
        {"disc_diameter": 0.30},
        {"disc_diameter": 0.0},
        {"disc_height": 0.05},
        {"settle_speed": 0.0},
        {"pixel": -0.001},
        {"pixel": 0.02},
        {"perturbation": -0.001},
        {"min_time": 30.0},
        {"node_prominence": 0.0},
    ],
)
def test_config_validation(change):
    with pytest.raises(ConfigError):
        dataclasses.replace(DrapeConfig(), **change).validate()


def test_standard_configs_are_valid():
    DrapeConfig().validate()
    ASTM_D4848.validate()
    with pytest.raises(ConfigError, match="spacing"):
        specimen_mesh(0.30, 0.18, 0.2)


# -- the cloth is the scenes' cloth ----------------------------------------------------------
FLEX_FIELDS = ("young", "poisson", "thickness", "damping", "stressyield", "friction", "radius")


@pytest.mark.parametrize("kind", KINDS, ids=IDS)
def test_cloth_is_the_scene_flex(kind):
    scene = build_spec(SceneConfig(towel=kind.name, num_towels=1, mesh_spacing=0.05))
    mesh = specimen_mesh(0.30, 0.18, 0.05)
    ours = drape_spec(kind, mesh, PhysicsConfig(), DrapeConfig())
    theirs, mine = scene.flexes[0], ours.flexes[0]
    for field in FLEX_FIELDS:
        assert np.allclose(getattr(mine, field), getattr(theirs, field)), field
    assert (mine.elastic2d, mine.condim, mine.selfcollide) == (
        theirs.elastic2d,
        theirs.condim,
        theirs.selfcollide,
    )
    assert ours.option.integrator == scene.option.integrator == mujoco.mjtIntegrator.mjINT_DISCRETE
    model = ours.compile()
    vertex_mass = model.body_mass[model.flex_vertbodyid].sum()
    area = triangle_areas(mesh.points, mesh.triangles).sum()
    assert vertex_mass == pytest.approx(kind.mass_per_area * area, rel=1e-9)


# -- physics: bounds, extremes, determinism --------------------------------------------------
@pytest.mark.parametrize("kind", KINDS, ids=IDS)
def test_towel_cloth_dc_is_a_fraction(kind):
    r = drape_test(kind, 0.03)
    assert r.settled and r.warnings == 0
    assert 0.0 <= r.drape_coefficient <= 1.0
    assert r.disc_area < r.shadow_area <= r.flat_area * 1.001
    assert r.vertices > 50


def test_a_stiff_sheet_stays_flat_and_a_limp_one_drapes():
    stiff = drape_test(dataclasses.replace(TOWEL, bending_length=0.3), 0.03)
    limp = drape_test(dataclasses.replace(TOWEL, bending_length=0.002), 0.03)
    towel = drape_test(TOWEL, 0.03)
    assert stiff.drape_coefficient > 0.98 and stiff.nodes == 0
    assert limp.drape_coefficient < towel.drape_coefficient < stiff.drape_coefficient
    assert limp.nodes >= 4


def test_drape_test_is_deterministic_and_seeded():
    a = drape_test(SQUARE_TOWEL, 0.05, cfg=DrapeConfig(seed=3))
    b = drape_test(SQUARE_TOWEL, 0.05, cfg=DrapeConfig(seed=3))
    assert a.drape_coefficient == b.drape_coefficient and a.nodes == b.nodes
    assert a.seed == 3


def test_invalid_config_is_refused_before_building():
    with pytest.raises(ConfigError, match="disc_height"):
        drape_test(TOWEL, 0.05, cfg=DrapeConfig(disc_height=0.02))


def test_drape_study_script_writes_its_table_and_json(tmp_path, capsys):
    import json

    from towelsim.experiments.studies import drape_study

    out = tmp_path / "drape.json"
    argv = ["--meshes", "coarse", "--kinds", "square_towel", "--seeds", "0", "--json", str(out)]
    assert drape_study.main(argv) == 0
    doc = json.loads(out.read_text())
    assert [s["kind"] for s in doc["summary"]] == ["square_towel", "limp_control"]
    assert doc["rows"][0]["mesh_spacing"] == 0.05 and doc["rows"][0]["preset"] == "coarse"
    assert doc["command"].endswith(" ".join(argv))
    assert "| coarse | 5.0 cm | square_towel |" in capsys.readouterr().out
