"""``towelsim.sim.bending``: the bending correction per triangle size."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from towelsim.errors import ConfigError
from towelsim.sim import bending, material_tests
from towelsim.sim.scene import SceneConfig, TowelScene
from towelsim.sim.towels import SQUARE_TOWEL, TOWEL

STUDY = Path(__file__).parents[1] / "experiments/results/bending_correction/bending_correction.json"


def test_the_factor_is_the_table_between_its_rows_and_fades_at_first_order():
    n = np.array([row[0] for row in bending.CANTILEVER_CALIBRATION], dtype=float)
    g = np.array([row[1] for row in bending.CANTILEVER_CALIBRATION])
    np.testing.assert_allclose(bending.bending_length_factor(n), g)
    fine = np.array([8.0, 16.0, 32.0, 1e6])
    excess = bending.bending_length_factor(fine) - 1.0
    np.testing.assert_allclose(excess * fine, excess[0] * 8.0)  # g - 1 goes as 1 / N
    assert bending.bending_length_factor(0.25) == pytest.approx(g[0])  # held below one cell
    dense = bending.bending_length_factor(np.linspace(0.5, 40.0, 400))
    assert np.all(np.diff(dense) <= 0) and np.all(dense >= 1.0)
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(ValueError, match="positive"):
            bending.bending_length_factor(bad)


def test_the_table_is_the_studys_and_predicts_the_other_kinds_cells():
    rows = json.loads(STUDY.read_text())["rows"]

    def cells(r):
        kind = TOWEL if r["kind"] == "towel" else SQUARE_TOWEL
        return max(1, round(2.0 * kind.bending_length / (r["spacing_mm"] / 1000)))

    towel = {cells(r): r["c_in_over_cited"] for r in rows if r["kind"] == "towel"}
    for n, g in bending.CANTILEVER_CALIBRATION:
        assert towel[n] == pytest.approx(g, abs=1e-4)
    square = [r for r in rows if r["kind"] == "square_towel"]
    assert {cells(r) for r in square} - set(towel)  # cells the table does not hold
    finest = bending.CANTILEVER_CALIBRATION[-1][0]
    for r in square:  # another cloth (c, weight, thickness): the same function of N
        predicted = float(bending.bending_length_factor(cells(r)))
        within = 2e-3 if cells(r) <= finest else 6e-3  # interpolated; at first order beyond
        assert predicted == pytest.approx(r["c_in_over_cited"], rel=within)
    for r in rows:  # the scenes' correction read by the cantilever: the cited value
        assert r["module_ratio"] == pytest.approx(1.0, abs=0.006)


def test_a_grid_triangles_size_is_its_spacing_and_a_degenerate_one_is_refused():
    rest = np.array([[0, 0, 0], [0.02, 0, 0], [0, 0.02, 0], [0.02, 0.02, 0]], dtype=float)
    tri = np.array([[0, 1, 3], [0, 3, 2]])
    np.testing.assert_allclose(bending.element_spacing(rest, tri), 0.02)
    np.testing.assert_allclose(
        bending.rigidity_factors(TOWEL, rest, tri), bending.uniform_rigidity_factor(TOWEL, 0.02)
    )
    with pytest.raises(ValueError, match="degenerate"):
        bending.element_spacing(rest, np.array([[0, 1, 1]]))
    with pytest.raises(ValueError, match="positive"):
        bending.uniform_rigidity_factor(TOWEL, 0.0)


def _square_strip(kind, spacing, corrected):
    overhang = 2.0 * TOWEL.bending_length
    cfg = material_tests.square_cells(overhang, spacing, bending_correction=corrected, max_time=2.0)
    return material_tests._build_strip(kind, overhang, cfg)


def test_the_correction_is_the_cloth_given_the_bending_length_the_cantilever_needs():
    # per triangle on the compiled model, or through the shell's thickness: the same cloth
    g = float(bending.bending_length_factor(3))
    stiff = dataclasses.replace(TOWEL, bending_length=TOWEL.bending_length * g)
    runs = []
    for kind, corrected in ((TOWEL, True), (stiff, False), (TOWEL, False)):
        strip = _square_strip(kind, 0.02, corrected)
        data = mujoco.MjData(strip.model)
        for _ in range(60):
            mujoco.mj_step(strip.model, data)
        runs.append(data.qpos.copy())
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=1e-12)
    assert np.abs(runs[0] - runs[2]).max() > 1e-4  # and not the plain cloth


def test_the_corrected_cantilever_reads_the_cited_bending_length():
    cfg = material_tests.square_cells(
        2.0 * TOWEL.bending_length, 2.0 * TOWEL.bending_length / 3, bending_correction=True
    )
    plain = material_tests.cantilever_test(
        TOWEL, config=dataclasses.replace(cfg, bending_correction=False)
    )
    corrected = material_tests.cantilever_test(TOWEL, config=cfg)
    assert corrected.settled and plain.settled
    assert corrected.bending_length == pytest.approx(TOWEL.bending_length, rel=0.01)
    assert plain.bending_length < 0.85 * TOWEL.bending_length


def _bending_blocks(model, f):
    start = model.flex_bendingadr[f] + model.flex_edgenum[f]
    n = model.flex_elemnum[f]
    return model.flex_bending[start : start + 6 * n].reshape(n, 6).copy()


def test_a_scene_with_the_correction_stiffens_every_towel_by_its_mesh_and_nothing_else():
    base = SceneConfig(scene="table", towel="square_towel", num_towels=2, mesh_spacing=0.05)
    plain = TowelScene(base)
    corrected = TowelScene(dataclasses.replace(base, bending_correction=True))
    factor = bending.uniform_rigidity_factor(SQUARE_TOWEL, 0.05)
    assert factor > 3.0
    for t in plain.towels:
        f = t.flex_id
        np.testing.assert_allclose(
            _bending_blocks(corrected.model, f), factor * _bending_blocks(plain.model, f)
        )
        edges = slice(
            plain.model.flex_bendingadr[f],
            plain.model.flex_bendingadr[f] + plain.model.flex_edgenum[f],
        )
        np.testing.assert_array_equal(
            corrected.model.flex_bending[edges], plain.model.flex_bending[edges]
        )  # the rest angles
    for name in ("body_mass", "flex_young", "flex_damping", "flex_stiffness", "flex_yield"):
        if hasattr(plain.model, name):
            np.testing.assert_array_equal(
                getattr(corrected.model, name), getattr(plain.model, name)
            )
    # models derived from the scene's spec (the fine patch's) are corrected once each
    derived = corrected.compile_spec(corrected.spec.copy())
    np.testing.assert_allclose(derived.flex_bending, corrected.model.flex_bending)
    assert not SceneConfig().bending_correction  # off unless asked for


def test_a_pile_saved_without_the_correction_does_not_load_into_a_scene_with_it(tmp_path):
    base = SceneConfig(scene="table", towel="square_towel", num_towels=1, mesh_spacing=0.05)
    TowelScene(base).save(tmp_path / "pile.npz")
    with pytest.raises(ConfigError, match="another scene"):
        TowelScene(dataclasses.replace(base, bending_correction=True)).load(tmp_path / "pile.npz")


def test_the_mesh_presets_name_the_correction():
    from towelsim.presets import mesh_preset

    p = mesh_preset(15, bending_correction=True)
    assert p.name == "uniform_15mm_bc" and "bending corrected" in p.description
    assert p.scene_config(scene="table").bending_correction
    assert not mesh_preset(15).scene_config(scene="table").bending_correction
    assert mesh_preset(50, 10, bending_correction=True).name == "multires_50_10_bc"
