"""A drop whose intersection-free solve runs past its iteration budget is stalled: a typed
error, not a day of stepping; the benchmark counts the pile and takes the next seed."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from towelsim.experiments.bench import bench_convergence as bc

from towelsim.errors import ConfigError, SimulationUnstableError
from towelsim.presets import get_preset
from towelsim.sim import scene as scene_module
from towelsim.world import build_scene, make_pile

CFG = get_preset("coarse").scene_config(scene="table", towel="square_towel", num_towels=2, seed=3)


def _budget(cfg, budget):
    return dataclasses.replace(
        cfg, physics=dataclasses.replace(cfg.physics, ipc_max_iterations=budget)
    )


def _stall_after_first_towel(monkeypatch):
    """From the first towel's checkpoint on, no step of the drop is within budget."""
    save = scene_module.TowelScene.save

    def save_then_tighten(scene, path):
        save(scene, path)
        scene.monitor.max_iterations = 0

    monkeypatch.setattr(scene_module.TowelScene, "save", save_then_tighten)


def test_a_step_over_the_budget_stalls_the_drop():
    with pytest.raises(SimulationUnstableError, match="iterations, over the budget") as err:
        make_pile(_budget(CFG, 1))
    assert err.value.reason == "stalled" and err.value.seed == 3
    scene = make_pile(_budget(CFG, None))  # no budget: the drop runs to its end
    assert scene.in_pile == [0, 1] and scene.monitor.max_iterations is None  # tries: none


def test_the_budget_changes_no_step_and_no_signature(tmp_path):
    a, b = make_pile(CFG), make_pile(_budget(CFG, 10**6))
    np.testing.assert_array_equal(a.data.qpos, b.data.qpos)
    assert build_scene(_budget(CFG, 5)).signature() == a.signature()
    with pytest.raises(ConfigError, match="ipc_max_iterations"):
        build_scene(_budget(CFG, 0))


def test_a_stalled_drop_keeps_its_checkpoint_up_to_the_last_towel(tmp_path, monkeypatch):
    path = tmp_path / "pile.npz"
    _stall_after_first_towel(monkeypatch)
    with pytest.raises(SimulationUnstableError, match="over the budget"):
        make_pile(CFG, checkpoint=path)
    monkeypatch.undo()
    partial = build_scene(CFG)
    partial.load(path)
    assert partial.in_pile == [0]


def test_the_benchmark_logs_a_stalled_pile_as_not_droppable(tmp_path, monkeypatch):
    condition = bc.CONDITIONS["uniform_50mm"]
    path = bc.pile_checkpoint(tmp_path, condition.name, bc.SEED0)
    _stall_after_first_towel(monkeypatch)
    (row,) = bc.pile_rows(condition, bc.SEED0, 2, "table", "square_towel", checkpoint=path)
    assert row["seed"] == bc.SEED0 and row["pile_s"] > 0
    assert row["not_droppable"]["reason"] == "stalled"
    assert row["not_droppable"]["towels_dropped"] == 1


def test_the_drop_iterations_study_records_every_step_of_a_drop(tmp_path):
    import argparse
    import json

    from towelsim.experiments.studies import drop_iterations

    parser = argparse.ArgumentParser()
    drop_iterations.add_arguments(parser)
    out = tmp_path / "steps.json"
    args = ["--condition", "uniform_50mm", "--seed", str(bc.SEED0), "--towels", "1"]
    assert drop_iterations.run(parser.parse_args([*args, "--out", str(out)])) == 0
    steps = json.loads(out.read_text())["steps"]
    # the first towel's drop, step by step: at least its minimum drop time of 5 ms steps
    assert len(steps) >= round(CFG.settle.drop_min_time / CFG.physics.timestep)
    assert {s["towel"] for s in steps} == {0} and max(s["iterations"] for s in steps) >= 1
    times = [s["t"] for s in steps]
    assert times == sorted(times) and len(set(times)) == len(times)
    with pytest.raises(ConfigError, match="--steps needs --checkpoint"):
        drop_iterations.run(parser.parse_args([*args, "--steps", "2"]))
    with pytest.raises(ConfigError, match="unknown condition"):
        drop_iterations.run(parser.parse_args(["--condition", "uniform_7mm"]))


def test_a_run_begun_under_another_budget_has_the_same_identity():
    import json

    from towelsim.paper.protocols import ReproduceConfig, table_specs
    from towelsim.runs.campaign import identity
    from towelsim.runs.stack import settings_dict
    from towelsim.sim.scene import PhysicsConfig

    tight = PhysicsConfig(ipc_max_iterations=5)
    assert settings_dict(tight) == settings_dict(PhysicsConfig(ipc_max_iterations=None))
    assert settings_dict(tight) == {
        k: v for k, v in dataclasses.asdict(tight).items() if k != "ipc_max_iterations"
    }
    ident = identity("reproduce", table_specs(ReproduceConfig(tables=(5,), physics="coarse")))
    assert "ipc_max_iterations" not in json.dumps(ident)  # a run from before it resumes
