"""Crumpling by a hanging grasp (``towelsim.sim.hang``): the hanging start, the hang, and
piles of hung towels (seeded, bit for bit; a pile identity of their own)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from towelsim.errors import ConfigError
from towelsim.presets import get_preset
from towelsim.sim.hang import HangConfig, hanging_start
from towelsim.world import build_scene, make_pile


def test_the_hanging_start_holds_its_vertex_on_top_tilted_as_asked():
    rng = np.random.default_rng(0)
    shape = np.column_stack([rng.uniform(-0.2, 0.2, (50, 2)), np.zeros(50)])
    start = hanging_start(shape, 7, tilt=0.3, azimuth=1.0)
    np.testing.assert_allclose(start[7], 0.0, atol=1e-12)
    up = -start.mean(axis=0) / np.linalg.norm(start.mean(axis=0))
    assert math.acos(up[2]) == pytest.approx(0.3)
    assert math.atan2(up[1], up[0]) == pytest.approx(1.0)
    d0 = np.linalg.norm(shape[:, None] - shape[None], axis=-1)
    d1 = np.linalg.norm(start[:, None] - start[None], axis=-1)
    np.testing.assert_allclose(d0, d1, atol=1e-12)  # rigid


@pytest.mark.parametrize(
    "bad", [{"min_time": 0.0}, {"max_time": 0.1}, {"speed": 0.0}, {"max_tilt": 2.0}]
)
def test_bad_hang_settings_are_refused(bad):
    with pytest.raises(ConfigError):
        dataclasses.replace(HangConfig(), **bad).validate()


def _cfg(hang, seed=4):
    return get_preset("coarse").scene_config(
        scene="table", towel="square_towel", num_towels=1, seed=seed, hang=hang
    )


def test_a_hung_towel_hangs_below_its_held_vertex_and_is_seeded():

    a, b = build_scene(_cfg(HangConfig())), build_scene(_cfg(HangConfig()))
    pa, pb = a.drop_pose(0), b.drop_pose(0)
    np.testing.assert_array_equal(pa, pb)  # bit for bit
    flat = build_scene(_cfg(None)).drop_pose(0)
    # a towel hanging from one vertex is far taller than it is wide; the pre-deformed
    # one lies nearly flat
    assert np.ptp(pa[:, 2]) > 0.15 > np.ptp(flat[:, 2])
    assert a._pinned is None  # let go after hanging


def test_a_hanging_pile_is_another_pile():

    assert build_scene(_cfg(None)).signature() != build_scene(_cfg(HangConfig())).signature()
    assert "hang" not in build_scene(_cfg(None)).signature()  # old piles still load


def test_a_pile_saved_and_loaded_drops_its_next_towel_as_the_pile_in_memory(tmp_path):
    """The intersection-free contact's vertex memory (``CONTACT_MEMORY``) is saved with the
    state: a run resumed from a checkpoint refills its pile as the run that went on does."""

    cfg = _cfg(HangConfig(), seed=5)
    kept = make_pile(cfg)
    kept.save(tmp_path / "pile.npz")
    loaded = build_scene(cfg)
    loaded.load(tmp_path / "pile.npz")
    for scene in (kept, loaded):
        scene.park(0)
        scene.drop_all()
    np.testing.assert_array_equal(kept.vertices(0), loaded.vertices(0))


@pytest.mark.parametrize("intersection_free", [True, False])
def test_a_hung_towel_drops_whichever_contact_it_was_hung_under(intersection_free, caplog):
    """Hung under the constraint contact, this 3 cm towel rests with layers of itself 0.6 mm
    apart. Under MuJoCo 4.1 the intersection-free drop could not start from that shape (the
    continuous collision check stalled from the first step, and the towel stood still);
    under 4.2 it drops from either shape, as from the one hung under the drop's contact."""
    import logging

    from towelsim.sim import mujoco_log

    hang = HangConfig(intersection_free=intersection_free)
    cfg = get_preset("fast").scene_config(
        scene="basket", towel="towel", num_towels=1, seed=296076971, hang=hang
    )
    scene = build_scene(cfg)
    pose = scene.drop_pose(0)
    with caplog.at_level(logging.WARNING, logger=mujoco_log.LOGGER.name):
        with scene.intersection_free():
            scene.place(0, pose)
            scene.step(10)
    stalled = sum("CCD stalled" in r.getMessage() for r in caplog.records)
    assert stalled == 0
    assert np.abs(scene.data.qvel[scene.towels[0].dof]).max() > 0.5  # falling, not stuck
