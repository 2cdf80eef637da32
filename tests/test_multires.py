"""Multi-resolution cloth: the towel mesh's refinement (NumPy) and the fine patch in a scene.

The refinement must keep the mesh a conforming, counter-clockwise triangulation of the same
towel, with its coarse vertices and its mass; the patch must carry the state to the fine
model and back exactly, add no interpenetration, settle its transient, and leave the known
cases and the determinism of a try as they are.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from towelsim.errors import ConfigError
from towelsim.sim.multires import FinePatch, RefineConfig
from towelsim.sim.towel_mesh import TowelMesh, coarse_support, lumped_masses, refine
from towelsim.world import make_pile


def _grid(nx: int = 7, ny: int = 5, h: float = 0.05) -> TowelMesh:
    xs, ys = np.meshgrid(np.arange(nx) * h, np.arange(ny) * h, indexing="ij")
    flat = np.column_stack([xs.ravel(), ys.ravel()])
    tris = []
    for i in range(nx - 1):
        for j in range(ny - 1):
            a, b, c, d = i * ny + j, (i + 1) * ny + j, (i + 1) * ny + j + 1, i * ny + j + 1
            tris += [[a, b, c], [a, c, d]]
    return TowelMesh.from_triangles(flat, np.array(tris))


def _near(centre, radius):
    return lambda centroids, _tri: np.linalg.norm(centroids - centre, axis=1) < radius


@pytest.fixture(scope="module")
def refined():
    coarse = _grid()
    return coarse, refine(coarse, _near(np.array([0.12, 0.09]), 0.05), 0.01)


# -- the mesh ------------------------------------------------------------------------------------
def test_refinement_is_a_conforming_triangulation_of_the_same_towel(refined):
    coarse, fine = refined
    assert len(fine.triangles) > 4 * len(coarse.triangles)
    assert (fine.areas() > 0).all()  # counter-clockwise, none degenerate
    assert fine.areas().sum() == pytest.approx(coarse.areas().sum(), rel=1e-12)
    e = np.concatenate(
        [fine.triangles[:, [0, 1]], fine.triangles[:, [1, 2]], fine.triangles[:, [2, 0]]]
    )
    _, uses = np.unique(np.sort(e, axis=1), axis=0, return_counts=True)
    assert uses.max() == 2  # no edge in three triangles, no hanging vertex
    assert len(fine.flat) - len(fine.edges()) + len(fine.triangles) == 1  # a disc
    assert fine.min_angle() >= 0.5 * coarse.min_angle() - 1e-9


def test_the_marked_cloth_reaches_the_spacing_and_coarse_vertices_are_kept(refined):
    coarse, fine = refined
    np.testing.assert_array_equal(fine.flat[: len(coarse.flat)], coarse.flat)
    np.testing.assert_array_equal(fine.coarse[: len(coarse.flat)], np.arange(len(coarse.flat)))
    p = fine.flat[fine.triangles]
    centroids = p.mean(axis=1)
    legs = np.sort(np.linalg.norm(p - np.roll(p, -1, axis=1), axis=2), axis=1)[:, :2]
    inside = np.linalg.norm(centroids - [0.12, 0.09], axis=1) < 0.03
    assert inside.any() and legs[inside].max() <= 0.01 + 1e-12
    far = np.linalg.norm(centroids - [0.12, 0.09], axis=1) > 0.2
    assert np.allclose(legs[far], 0.05)  # the far cloth stays coarse


def test_fields_are_interpolated_linearly_and_masses_conserved(refined):
    coarse, fine = refined
    field = coarse.flat @ np.array([[2.0, -1.0], [0.5, 3.0]]) + [0.3, -0.2]
    expected = fine.flat @ np.array([[2.0, -1.0], [0.5, 3.0]]) + [0.3, -0.2]
    np.testing.assert_allclose(fine.interpolate(field), expected, atol=1e-14)
    masses = np.full(len(coarse.flat), 1e-3)
    lumped = lumped_masses(coarse, fine, masses)
    assert lumped.sum() == pytest.approx(masses.sum(), rel=1e-12)
    far = np.linalg.norm(coarse.flat - [0.12, 0.09], axis=1) > 0.2
    np.testing.assert_allclose(lumped[: len(coarse.flat)][far], masses[far], rtol=1e-12)
    v = len(fine.flat) - 1
    assert 2 <= len(coarse_support(fine, v)) <= 3


def test_positions_at_rest_points_follow_the_cloth_linearly(refined):
    coarse, fine = refined
    affine = np.array([[2.0, -1.0, 0.4], [0.5, 3.0, -0.7]])
    x = coarse.flat @ affine + [0.3, -0.2, 0.8]  # a flat sheet, moved and tilted
    # at the fine vertices (inside) and just outside the towel's edge, the same plane
    points = np.vstack([fine.flat, coarse.flat.min(axis=0) - 1e-6])
    np.testing.assert_allclose(
        coarse.positions_at(x, points), points @ affine + [0.3, -0.2, 0.8], atol=1e-12
    )
    folded = x.copy()
    folded[:, 2] += np.abs(coarse.flat[:, 0] - coarse.flat[:, 0].mean())  # a ridge
    np.testing.assert_allclose(coarse.positions_at(folded, coarse.flat), folded, atol=1e-12)


def test_bad_meshes_and_spacings_are_refused():
    with pytest.raises(ConfigError):
        TowelMesh.from_triangles(np.zeros((3, 3)), np.array([[0, 1, 2]]))
    with pytest.raises(ConfigError):
        TowelMesh.from_triangles(np.zeros((3, 2)), np.array([[0, 1, 5]]))
    with pytest.raises(ConfigError):
        refine(_grid(), _near(np.zeros(2), 1.0), 0.0)
    with pytest.raises(ConfigError):
        RefineConfig(spacing=0.5).validate()


# -- the patch in a scene -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def pile():
    from towelsim.presets import get_preset

    cfg = get_preset("coarse").scene_config(
        scene="table", towel="square_towel", num_towels=2, seed=3, robot=True
    )
    return make_pile(cfg)


def _top(scene) -> np.ndarray:
    v = np.concatenate([scene.vertices(i) for i in scene.in_pile])
    return v[np.argmax(v[:, 2])]


def _patch(scene, **cfg):
    from towelsim.robot import names as rn
    from towelsim.robot.pinch import add_binding_pool

    fingers = (rn.scoped(rn.LEFT_FINGER, rn.PREFIX), rn.scoped(rn.RIGHT_FINGER, rn.PREFIX))
    return FinePatch(
        scene,
        RefineConfig(**cfg),
        extend_spec=lambda spec, names: add_binding_pool(spec, fingers, names),
    )


def test_the_state_goes_to_the_fine_model_and_back_exactly(pile):
    snapshot = pile.snapshot()
    before = {i: pile.vertices(i) for i in pile.in_pile}
    coarse_model = pile.model
    patch = _patch(pile, relax_time=0.0)
    record = patch.begin(_top(pile), [0.0, 0.0, -1.0])
    try:
        assert record["fallback"] is None and record["added_vertices"] > 0
        assert pile.model is not coarse_model and patch.active
        for r in patch.refined:
            kept = r.mesh.is_coarse
            np.testing.assert_array_equal(
                pile.vertices(r.towel)[kept], before[r.towel][r.mesh.coarse[kept]]
            )
        for i in set(pile.in_pile) - set(record["towels"]):
            np.testing.assert_array_equal(pile.vertices(i), before[i])
        assert not any(patch._deep_contacts().values())  # no interpenetration added
        pile.step(20)
        moved = {r.towel: pile.vertices(r.towel)[r.mesh.is_coarse].copy() for r in patch.refined}
        refined = list(patch.refined)
        patch.end()
        assert pile.model is coarse_model and not patch.active
        for r in refined:
            kept = r.mesh.is_coarse
            np.testing.assert_array_equal(
                pile.vertices(r.towel)[r.mesh.coarse[kept]], moved[r.towel]
            )
        pile.step(5)  # the coarse model runs on
    finally:
        patch.abandon()
        pile.restore(snapshot)


def test_bending_yield_is_kept_on_the_coarse_edges(pile):
    from towelsim.sim import multires

    snapshot = pile.snapshot()
    t = pile.towels[pile.in_pile[-1]]
    m = pile.model
    adr = int(m.flex_plasticadr[t.flex_id])
    pile.data.plastic[adr : adr + int(m.flex_edgenum[t.flex_id])] = 0.01 * (
        1 + np.arange(int(m.flex_edgenum[t.flex_id])) % 7
    )
    coarse_values = pile.data.plastic.copy()
    patch = _patch(pile, relax_time=0.0)
    patch.begin(_top(pile), [0.0, 0.0, -1.0])
    try:
        r = next(r for r in patch.refined if r.coarse_index.flex_id == t.flex_id)
        fm, fd = pile.model, pile.data
        owners = multires._edge_owner(r.mesh, multires._edges(fm, r.index.flex_id))
        fine = fd.plastic[multires._plastic_slice(fm, r.index.flex_id)]
        coarse_edges = {tuple(e): k for k, e in enumerate(multires._edges(m, t.flex_id))}
        on_edges = [k for k, o in enumerate(owners) if o is not None]
        inside = [k for k, o in enumerate(owners) if o is None]
        assert on_edges and inside
        for k in on_edges:
            assert fine[k] == coarse_values[adr + coarse_edges[owners[k]]]
        assert not fine[inside].any()
        patch.end()  # no step: every coarse edge gets its value back
        np.testing.assert_allclose(pile.data.plastic, coarse_values, rtol=0, atol=1e-15)
    finally:
        patch.abandon()
        pile.restore(snapshot)


def test_the_fine_clothes_transient_decays(pile):
    snapshot = pile.snapshot()
    patch = _patch(pile, relax_time=0.0)
    patch.begin(_top(pile), [0.0, 0.0, -1.0])
    try:
        dofs = np.concatenate([r.index.dof.ravel() for r in patch.refined])
        kinetic = []
        for _ in range(60):
            pile.step(1)
            kinetic.append(float(np.sum(pile.data.qvel[dofs] ** 2)))
        assert max(kinetic[-10:]) < 0.5 * max(kinetic[:20])
    finally:
        patch.abandon()
        pile.restore(snapshot)


def test_a_refined_try_is_deterministic_and_keeps_the_known_cases():
    from towelsim.known_cases import run_case
    from towelsim.robot.grasp import PickConfig

    pick = PickConfig(refine=RefineConfig(spacing=0.015))
    fold = run_case("fold", pick)
    assert fold.gn == 1 and fold.refinement["fallback"] is None, fold
    again = run_case("fold", pick)
    assert dataclasses.replace(again, phase_wall_s={}) == dataclasses.replace(fold, phase_wall_s={})
    assert run_case("flat", pick).gn == 0


def test_a_saved_pile_resumes_a_refined_try_bit_for_bit(tmp_path):
    from towelsim.known_cases import ACROSS, DOWN, case_scene
    from towelsim.robot.grasp import PickConfig, Picker

    scene, point = case_scene("fold")
    scene.save(tmp_path / "pile.npz")
    loaded, _ = case_scene("fold")
    loaded.load(tmp_path / "pile.npz")
    pick = PickConfig(resettle=False, refine=RefineConfig(spacing=0.015))
    results = [Picker(s, pick).pick(point, DOWN, ACROSS) for s in (scene, loaded)]
    assert results[0].refinement["added_vertices"] > 0
    assert results[0].to_dict() | {"phase_wall_s": {}} == results[1].to_dict() | {
        "phase_wall_s": {}
    }
    np.testing.assert_array_equal(scene.data.qpos, loaded.data.qpos)
    np.testing.assert_array_equal(scene.data.plastic, loaded.data.plastic)


def test_a_towel_that_fails_the_check_is_left_coarse_and_the_rest_refined(pile, monkeypatch):
    snapshot = pile.snapshot()
    patch = _patch(pile, relax_time=0.0)
    real = FinePatch._deep_contacts
    calls = []

    def first_towel_sinks(self):
        deep = real(self)
        if not calls:  # the first attempt: the first refined towel "sank"
            deep[self.refined[0].towel] = 3
        calls.append(dict(deep))
        return deep

    monkeypatch.setattr(FinePatch, "_deep_contacts", first_towel_sinks)
    record = patch.begin(_top(pile), [0.0, 0.0, -1.0])
    try:
        assert len(calls) == 2 and record["fallback"] is None and patch.active
        dropped = record["dropped"]
        assert len(dropped) == 1 and dropped[0] not in record["towels"]
        assert dropped[0] not in {r.towel for r in patch.refined}
        assert pile.towels[dropped[0]].flex_id < len(pile.towels)  # its coarse flex
    finally:
        patch.abandon()
        pile.restore(snapshot)


def test_a_relaxation_with_the_rest_frozen_moves_only_the_refined_cloth(pile):
    snapshot = pile.snapshot()
    before = {i: pile.vertices(i) for i in pile.in_pile}
    contype = pile.model.flex_contype.copy()
    patch = _patch(pile, relax_frozen=True, radius=0.02)
    down = np.array([0.0, 0.0, -1.0])
    # the premise: a grasp point whose patch takes one towel and leaves the other
    top = pile.in_pile[-1]
    centroids = pile.vertices(top)[pile.triangles(top)].mean(axis=1)
    point = next(x for x in centroids if len(patch.towels_near(x, down)) == 1)
    record = patch.begin(point, down)
    try:
        assert record["fallback"] is None and len(record["towels"]) == 1
        rest = sorted(set(pile.in_pile) - set(record["towels"]))
        for i in rest:  # held where it was while the refined cloth relaxed
            np.testing.assert_array_equal(pile.vertices(i), before[i])
        for r in patch.refined:
            assert not np.array_equal(pile.vertices(r.towel)[r.mesh.is_coarse], before[r.towel])
        assert pile.frozen == []  # given back as it was, contacts and all
        flexes = [pile.towels[i].flex_id for i in rest]
        np.testing.assert_array_equal(pile.model.flex_contype[flexes], contype[flexes])
    finally:
        patch.abandon()
        pile.restore(snapshot)


def test_an_intersection_free_relaxation_is_under_the_drops_iteration_budget(pile, monkeypatch):
    import dataclasses

    from towelsim.errors import SimulationUnstableError

    snapshot = pile.snapshot()
    tight = dataclasses.replace(pile.cfg.physics, ipc_max_iterations=0)
    monkeypatch.setattr(pile, "cfg", dataclasses.replace(pile.cfg, physics=tight))
    patch = _patch(pile, relax_intersection_free=True)
    top = pile.in_pile[-1]
    point = pile.vertices(top)[pile.triangles(top)].mean(axis=1)[0]  # a triangle's centre
    try:
        with pytest.raises(SimulationUnstableError) as err:
            patch.begin(point, np.array([0.0, 0.0, -1.0]))
        assert err.value.reason == "stalled"
        assert pile.monitor.max_iterations is None  # the budget ends with the relaxation
    finally:
        patch.abandon()
        monkeypatch.undo()
        pile.restore(snapshot)


def test_a_fine_patch_on_corrected_cloth_is_corrected_per_triangle_size(monkeypatch):
    from towelsim.presets import get_preset
    from towelsim.sim import bending

    cfg = get_preset("coarse").scene_config(
        scene="table", towel="square_towel", num_towels=1, seed=3, robot=True
    )
    scene = make_pile(dataclasses.replace(cfg, bending_correction=True))
    calls = []
    real = bending.correct_model

    def spy(model, flexes, kind):
        out = real(model, flexes, kind)
        calls.append((model, out))
        return out

    monkeypatch.setattr(bending, "correct_model", spy)
    patch = _patch(scene, relax_time=0.0)
    record = patch.begin(_top(scene), [0.0, 0.0, -1.0])
    try:
        assert record["fallback"] is None
        ((model, factors),) = calls  # the fine model, once
        assert model is scene.model
        fine = factors[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_FLEX, "towel0_fine")]
        coarse = bending.uniform_rigidity_factor(scene.kind, cfg.mesh_spacing)
        grasp = bending.uniform_rigidity_factor(scene.kind, patch.cfg.spacing)
        finest = bending.uniform_rigidity_factor(scene.kind, 0.5 * patch.cfg.spacing)
        # the coarse cloth kept its factor, the grasp-scale triangles (legs of at most the
        # patch's spacing) the smaller ones of their sizes
        assert fine.max() == pytest.approx(coarse)
        assert finest <= fine.min() <= grasp < coarse
    finally:
        patch.abandon()
