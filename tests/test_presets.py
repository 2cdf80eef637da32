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


def _cloth(p: presets.Preset) -> presets.Preset:
    """``p`` without its name and description: what it simulates."""
    return dataclasses.replace(p, name="", description="")


def test_the_mesh_presets_are_fast_on_the_convergence_benchmarks_meshes():
    """Each of the benchmark's conditions is a preset of its name, fast's physics on its
    mesh; those that are the older presets' cloth under another name are that cloth."""
    by_name = {p.name: p for p in presets.MESH_PRESETS}
    assert all(presets.get_preset(n) is p for n, p in by_name.items())
    for p in presets.MESH_PRESETS:
        assert p.physics == presets.FAST.physics and p.settle == presets.FAST.settle
        plain = dataclasses.replace(p.pick, refine=None)
        assert plain == presets.FAST.pick
    assert _cloth(by_name["uniform_30mm"]) == _cloth(presets.FAST)
    assert _cloth(by_name["uniform_50mm"]) == _cloth(presets.COARSE)
    assert _cloth(by_name["multires_50_10"]) == _cloth(presets.MULTIRES)
    top = by_name["multires_50_10_top15"]
    assert top.mesh_spacing == 0.05 and top.top_layer.spacing == 0.015
    assert top.top_layer.towels == 1 and top.pick.refine.spacing == 0.01
    assert by_name["uniform_15mm"].mesh_spacing == 0.015
    assert by_name["uniform_15mm"].pick.refine is None
    assert by_name["multires_30_10"].scene_config(num_towels=3).mesh_spacing == 0.03


def test_every_condition_of_the_convergence_benchmark_is_a_mesh_preset():
    from towelsim.experiments.bench.bench_convergence import CONDITIONS

    assert set(CONDITIONS) == {p.name for p in presets.MESH_PRESETS}
    for name, c in CONDITIONS.items():
        p = presets.get_preset(name)
        assert c.preset() is p and c.pile_spacing == p.mesh_spacing
        assert c.grasp_spacing == (p.pick.refine.spacing if p.pick.refine else p.mesh_spacing)
