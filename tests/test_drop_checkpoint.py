"""A long drop is resumable: killed after a towel, it goes on from its checkpoint bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from towelsim.errors import ConfigError
from towelsim.presets import get_preset
from towelsim.sim import scene as scene_module
from towelsim.world import build_scene, make_pile

CFG = get_preset("coarse").scene_config(scene="table", towel="square_towel", num_towels=2, seed=3)


def test_a_drop_killed_after_its_first_towel_resumes_bit_for_bit(tmp_path, monkeypatch):
    whole = make_pile(CFG)
    path = tmp_path / "pile.npz"
    save = scene_module.TowelScene.save

    def save_then_die(scene, p):
        save(scene, p)
        raise KeyboardInterrupt

    monkeypatch.setattr(scene_module.TowelScene, "save", save_then_die)
    with pytest.raises(KeyboardInterrupt):
        make_pile(CFG, checkpoint=path)
    monkeypatch.undo()
    partial = build_scene(CFG)
    partial.load(path)
    assert partial.in_pile == [0]  # killed after the first towel's drop

    resumed = make_pile(CFG, checkpoint=path)
    np.testing.assert_array_equal(resumed.data.qpos, whole.data.qpos)
    np.testing.assert_array_equal(resumed.data.qvel, whole.data.qvel)
    assert resumed.data.time == whole.data.time
    info = resumed.settle_info
    assert info["settled"] == whole.settle_info["settled"]
    assert info["total_wall_time"] > info["resumed_wall_time"] > 0

    again = make_pile(CFG, checkpoint=path)  # saved settled: handed back, not stepped
    np.testing.assert_array_equal(again.data.qpos, whole.data.qpos)
    spent = info["total_wall_time"]  # all of it by the earlier calls now
    assert again.settle_info == {**info, "resumed_wall_time": spent}


def test_a_checkpoint_of_another_pile_is_refused(tmp_path):
    path = tmp_path / "pile.npz"
    make_pile(CFG, checkpoint=path)
    other = get_preset("coarse").scene_config(scene="table", towel="square_towel", num_towels=3)
    with pytest.raises(ConfigError, match="saved for another scene"):
        make_pile(other, checkpoint=path)
