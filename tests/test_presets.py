"""Named physics presets: lookup, and what the fast preset changes."""

from __future__ import annotations

import dataclasses

import pytest

from towelsim import presets
from towelsim.errors import ConfigError


def test_lookup_and_unknown_name():
    assert presets.get_preset().name == presets.DEFAULT_PRESET
    assert presets.get_preset("reference") is presets.REFERENCE
    assert set(presets.names()) >= {"reference", "fast"}
    with pytest.raises(ConfigError, match="unknown physics preset"):
        presets.get_preset("warp")


def test_reference_is_the_plain_configuration():
    ref = presets.REFERENCE
    assert ref.physics.sleep_tolerance is None
    pick = ref.pick_config()
    assert pick.approach_clearance is None and pick.empty_lift_window is None
    assert pick.freeze_depth is None


def test_fast_keeps_the_mesh_timestep_and_cones():
    """The levers that changed grasp outcomes (timestep, unconverged CG, cones) stay put."""
    fast, ref = presets.FAST, presets.REFERENCE
    assert fast.mesh_spacing == ref.mesh_spacing
    same = ("timestep", "cone", "impratio", "solver")
    assert all(getattr(fast.physics, f) == getattr(ref.physics, f) for f in same)
    cfg = fast.scene_config(scene="table", num_towels=2, seed=4)
    assert cfg.physics == fast.physics and cfg.num_towels == 2
    assert dataclasses.replace(cfg, physics=ref.physics) != cfg


def test_coarse_is_fast_on_a_coarser_mesh():
    """Only the mesh differs: every solver and pick lever is fast's."""
    coarse, fast = presets.get_preset("coarse"), presets.FAST
    assert coarse.mesh_spacing == 0.05 > fast.mesh_spacing
    assert coarse.physics == fast.physics and coarse.pick == fast.pick
    assert coarse.scene_config(num_towels=3).mesh_spacing == 0.05
    assert presets.DEFAULT_PRESET != "coarse"
