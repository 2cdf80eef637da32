"""Scenes compile and step cleanly, piles are reproducible, instability is caught."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from towelsim.errors import ConfigError, SimulationUnstableError
from towelsim.sim.layouts import LAYOUTS
from towelsim.sim.scene import SceneConfig, SettleConfig, asset_path
from towelsim.sim.stability import FATAL_WARNINGS
from towelsim.sim.towels import TOWEL_KINDS
from towelsim.world import build_scene, make_pile

QUICK = SettleConfig(max_time=1.0, drop_max_time=0.6)


@pytest.mark.parametrize("scene", sorted(LAYOUTS))
@pytest.mark.parametrize("towel", sorted(TOWEL_KINDS))
def test_scene_compiles_and_steps_without_warnings(scene, towel):
    s = build_scene(SceneConfig(scene=scene, towel=towel, num_towels=2, seed=0, settle=QUICK))
    s.drop_all()
    s.step(20)
    assert all(w.number == 0 for w in s.data.warning)
    assert s.in_pile == [0, 1]
    for i in s.in_pile:
        v = s.vertices(i)
        assert LAYOUTS[scene].bounds.contains(v).all()
        assert v[:, 2].min() > LAYOUTS[scene].support_height - 0.005  # nothing fell through


def test_static_scene_xml_loads_from_package_data():
    for layout in LAYOUTS.values():
        xml = asset_path(layout.asset, "scene.xml")
        assert xml.is_file()
        model = mujoco.MjModel.from_xml_path(str(xml))
        assert model.ngeom > 1


def _pile_state(seed: int) -> np.ndarray:
    cfg = SceneConfig(scene="table", towel="square_towel", num_towels=2, seed=seed, settle=QUICK)
    scene = make_pile(cfg)
    return np.concatenate([scene.data.qpos, scene.data.qvel])


def test_same_seed_gives_the_same_pile_bit_for_bit():
    a, b = _pile_state(7), _pile_state(7)
    assert a.tobytes() == b.tobytes()


def test_different_seed_gives_a_different_pile():
    assert not np.allclose(_pile_state(7), _pile_state(8))


def test_parked_towels_stay_put():
    s = build_scene(SceneConfig(num_towels=3, seed=1))
    s.place(0, s.drop_pose(0))
    s.step(40)
    for i in (1, 2):
        np.testing.assert_allclose(s.vertices(i), s.towels[i].rest, atol=1e-9)


def test_park_removes_a_towel_from_the_pile():
    s = build_scene(SceneConfig(num_towels=2, seed=1))
    s.place(0, s.drop_pose(0))
    s.park(0)
    assert s.in_pile == []
    np.testing.assert_allclose(s.vertices(0), s.towels[0].rest, atol=1e-12)


def test_nan_state_raises_with_the_seed():
    s = build_scene(SceneConfig(num_towels=1, seed=42))
    s.place(0, s.drop_pose(0))
    s.data.qvel[s.towels[0].dof[0, 0]] = np.nan
    with pytest.raises(SimulationUnstableError, match="seed=42") as info:
        s.step(10)
    assert info.value.reason in {"nan", "warning"}
    assert info.value.seed == 42


def test_escaped_vertices_raise():
    s = build_scene(SceneConfig(num_towels=1, seed=3))
    pose = s.drop_pose(0)
    pose[0] += [0.0, 0.0, 10.0]  # one vertex far above the scene bounds
    s.place(0, pose)
    with pytest.raises(SimulationUnstableError, match="escaped"):
        s.step(1)


def test_fatal_warning_raises():
    s = build_scene(SceneConfig(num_towels=1, seed=5))
    s.place(0, s.drop_pose(0))
    warning = next(iter(FATAL_WARNINGS))
    s.data.warning[warning].number = 1  # as if MuJoCo had just warned
    with pytest.raises(SimulationUnstableError, match="MuJoCo warning"):
        s.step(1)


def test_settle_detects_rest_and_motion():
    s = build_scene(SceneConfig(scene="table", towel="square_towel", num_towels=1, seed=2))
    flat = np.column_stack([s.towels[0].flat, np.full(len(s.towels[0].flat), 0.7525)])
    s.place(0, flat)  # already lying on the table: settles almost at once
    info = s.settle()
    assert info["settled"] and info["settle_sim_time"] < 1.0
    s.place(0, flat + [0.0, 0.0, 0.3])  # 30 cm above the table: not still while falling
    settled, elapsed = s.run_until_still(0.01, 0.25, 0.0, 0.2)
    assert not settled and elapsed == pytest.approx(0.2, abs=0.01)


@pytest.mark.parametrize(
    "change",
    [{"scene": "bathtub"}, {"towel": "bath_mat"}, {"num_towels": -1}, {"mesh_spacing": 0.0}],
)
def test_bad_config_raises(change):
    with pytest.raises(ConfigError):
        dataclasses.replace(SceneConfig(), **change).validate()


def test_saved_pile_continues_bit_for_bit(tmp_path):
    cfg = SceneConfig(scene="table", towel="square_towel", num_towels=2, seed=1)
    first = make_pile(cfg)
    first.save(tmp_path / "pile.npz")
    second = build_scene(cfg)
    second.load(tmp_path / "pile.npz")
    assert second.in_pile == first.in_pile
    assert second.settle_info == first.settle_info
    first.step(20)
    second.step(20)
    np.testing.assert_array_equal(first.data.qpos, second.data.qpos)
    assert first.rng.integers(1 << 30) == second.rng.integers(1 << 30)


def test_saved_pile_refuses_another_config(tmp_path):
    cfg = SceneConfig(scene="table", towel="square_towel", num_towels=1, seed=1)
    build_scene(cfg).save(tmp_path / "pile.npz")
    other = build_scene(dataclasses.replace(cfg, seed=2))
    with pytest.raises(ConfigError, match="saved for another scene"):
        other.load(tmp_path / "pile.npz")


def test_saved_pile_of_another_mujoco_names_the_version(tmp_path, monkeypatch):
    cfg = SceneConfig(scene="table", towel="square_towel", num_towels=1, seed=1)
    scene = build_scene(cfg)
    scene.save(tmp_path / "pile.npz")
    monkeypatch.setattr(mujoco, "__version__", "0.0.1")
    with pytest.raises(ConfigError, match=r"this is MuJoCo 0\.0\.1.*pip install -e . \"mujoco=="):
        scene.load(tmp_path / "pile.npz")


def test_frozen_towel_holds_still_and_carries_the_towel_above():
    scene = build_scene(SceneConfig(scene="table", towel="square_towel", num_towels=2, seed=3))
    scene.drop_all()
    scene.settle()
    below = int(np.argmin([scene.vertices(i)[:, 2].mean() for i in scene.in_pile]))
    above = 1 - below
    before = [scene.vertices(i) for i in (below, above)]
    start = scene.snapshot()
    scene.step(100)
    free = scene.vertices(above)  # where it goes with nothing frozen
    scene.restore(start)
    scene.freeze([below])
    scene.step(100)
    assert np.abs(scene.vertices(below) - before[0]).max() < 1e-4  # immovable
    # carried as the towel below would carry it, not sinking into it (both directions of
    # the flex-flex contact: with one, 3 mm in 10 steps)
    assert np.abs(scene.vertices(above) - free).max() < 5e-4
    d = scene.data
    pair = np.asarray(d.contact.flex)[: d.ncon]
    dist = np.asarray(d.contact.dist)[: d.ncon][(pair >= 0).all(axis=1)]
    assert dist.min() > -scene.kind.thickness
    contype = scene.model.flex_contype.copy()
    scene.unfreeze()
    assert scene.frozen == [] and not np.array_equal(contype, scene.model.flex_contype)
    assert scene.model.body_gravcomp[scene.towels[below].body].max() == 0.0


def test_settled_pile_sleeps_only_with_a_sleep_tolerance(tmp_path):
    physics = dataclasses.replace(SceneConfig().physics, sleep_tolerance=0.1)
    cfg = SceneConfig(scene="table", towel="square_towel", num_towels=1, seed=0, physics=physics)
    scene = make_pile(cfg)
    scene.step(30)
    assert (scene.data.tree_asleep >= 0).sum() > 0
    scene.set_sleep(False)
    scene.step(1)
    assert (scene.data.tree_asleep >= 0).sum() == 0
    scene.set_sleep(True)
    scene.save(tmp_path / "pile.npz")
    again = build_scene(cfg)
    again.load(tmp_path / "pile.npz")
    assert again.sleep_enabled  # whether the pile may sleep is saved with it
    plain = make_pile(dataclasses.replace(cfg, physics=SceneConfig().physics))
    plain.step(30)
    assert (plain.data.tree_asleep >= 0).sum() == 0


def test_mujoco_warnings_go_to_logging_and_write_no_file(tmp_path, monkeypatch, caplog):
    """MuJoCo's default handler appends to MUJOCO_LOG.TXT in the working directory;
    towelsim routes its warnings to the ``towelsim.mujoco`` logger instead."""
    import logging

    import towelsim.sim.scene  # noqa: F401  (installs the handler)
    from towelsim.sim import mujoco_log

    assert mujoco.get_mju_user_warning() is not None
    monkeypatch.chdir(tmp_path)
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><freejoint/><geom size='0.1'/></body></worldbody></mujoco>"
    )
    data = mujoco.MjData(model)
    data.qpos[0] = float("nan")
    with caplog.at_level(logging.WARNING, logger=mujoco_log.LOGGER.name):
        mujoco.mj_step(model, data)
    assert any("QPOS" in r.getMessage() for r in caplog.records)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.parametrize("fmt", ["obj", "ply", "glb"])
def test_the_towels_export_as_meshes_with_their_ids(tmp_path, fmt):
    """Ground truth for perception: each towel's triangles where they lie, one file each."""
    import trimesh

    from towelsim.sim.meshes import export_meshes, towel_meshes

    scene = build_scene(SceneConfig(scene="table", towel="square_towel", num_towels=2, seed=0))
    for i in range(2):
        scene.place(
            i,
            scene.towels[i].rest
            + np.array([0.0, 0.0, 0.76 - scene.towels[i].rest[:, 2].mean() + 0.01 * i]),
        )
    meshes = towel_meshes(scene)
    assert sorted(meshes) == [0, 1] and meshes[0].metadata["towel_id"] == 0
    np.testing.assert_array_equal(meshes[1].vertices, scene.vertices(1))
    written = export_meshes(scene, tmp_path, fmt)
    assert written == {0: f"towel_00.{fmt}", 1: f"towel_01.{fmt}"}
    back = trimesh.load(tmp_path / written[1], force="mesh", process=False)
    assert len(back.faces) == len(scene.triangles(1))
    np.testing.assert_allclose(back.bounds, meshes[1].bounds, atol=1e-6)


def test_the_top_layer_is_meshed_at_its_own_spacing():
    from towelsim.sim.scene import TopLayer
    from towelsim.sim.towels import get_towel_kind

    top = TopLayer(towels=1, spacing=0.02)
    cfg = SceneConfig(
        scene="table",
        towel="square_towel",
        num_towels=3,
        seed=1,
        mesh_spacing=0.05,
        robot=True,
        top_layer=top,
    )
    scene = build_scene(cfg)
    counts = [len(scene.towels[i].flat) for i in range(3)]
    kind = get_towel_kind("square_towel")
    assert counts[:2] == [int(np.prod(kind.grid_count(0.05)))] * 2  # the last dropped: on top
    assert counts[2] == int(np.prod(kind.grid_count(0.02))) > counts[0]
    assert [cfg.spacing_of(i) for i in range(3)] == [0.05, 0.05, 0.02]
    for bad in (TopLayer(towels=4), TopLayer(spacing=0.001)):
        with pytest.raises(ConfigError, match="top_layer"):
            dataclasses.replace(cfg, top_layer=bad).validate()
    # a pile saved without a top layer keeps the signature it had before there was one
    from towelsim.sim.scene import _config_text

    assert "top_layer" not in _config_text(dataclasses.replace(cfg, top_layer=None))
    assert "bending_correction" not in _config_text(dataclasses.replace(cfg, top_layer=None))
    assert "bending_correction=True" in _config_text(
        dataclasses.replace(cfg, bending_correction=True)
    )


def test_a_towel_that_fits_the_basket_under_no_yaw_is_crumpled_again_not_crushed():
    """Pile 5007 of the convergence benchmark at 1.5 cm: its third towel's crumpled shape
    fits the basket's drop region under no yaw. Clipped to the region, as it was, the edges
    beyond it were crushed to half their length (max strain 0.51); crumpled again, the
    start shape keeps the crumple's own strain bound and lies inside the region."""
    import numpy as np

    from towelsim.presets import get_preset
    from towelsim.sim.crumple import max_strain

    cfg = get_preset("fast").scene_config(
        scene="basket", towel="towel", num_towels=5, seed=5007, mesh_spacing=0.015
    )
    s = build_scene(cfg)
    half = np.asarray(s.layout.drop_half_extent)
    for i in range(cfg.num_towels):
        pose, t = s.drop_pose(i), s.towels[i]
        assert max_strain(t.flat, pose, np.asarray(t.edges)) <= cfg.crumple.max_strain
        assert (np.abs(pose[:, :2]) <= half + 1e-9).all()  # the jitter keeps it inside


def test_a_shape_that_never_fits_is_compressed_evenly_into_the_region(monkeypatch):
    import dataclasses

    import numpy as np

    from towelsim.sim import scene as scene_module
    from towelsim.sim.crumple import max_strain

    s = build_scene(SceneConfig(scene="basket", towel="towel", num_towels=1, seed=1))
    small = dataclasses.replace(s.layout, drop_half_extent=(0.2, 0.12), drop_jitter=(0.0, 0.0))
    monkeypatch.setattr(s, "layout", small)
    calls = []
    crumple = scene_module.crumple
    monkeypatch.setattr(
        scene_module, "crumple", lambda *a, **k: calls.append(1) or crumple(*a, **k)
    )
    pose, t = s.drop_pose(0), s.towels[0]
    assert len(calls) == 1 + scene_module.FIT_REDRAWS  # crumpled again, then compressed
    assert (np.abs(pose[:, :2]) <= np.asarray(small.drop_half_extent) + 1e-9).all()
    # compressed evenly: no edge shorter than the squeeze and the crumple allow
    rest = np.linalg.norm(t.flat[t.edges[:, 0]] - t.flat[t.edges[:, 1]], axis=1)
    now = np.linalg.norm(pose[t.edges[:, 0]] - pose[t.edges[:, 1]], axis=1)
    assert (now / rest).min() > 0.5 and max_strain(t.flat, pose, t.edges) < 0.5
