"""Shared piles: built once per run, loaded by the other experiments, bit for bit the same."""

from __future__ import annotations

import dataclasses
import json

import mujoco
import numpy as np

from towelsim.presets import get_preset
from towelsim.runs import piles
from towelsim.runs.study import FIXED_TRIES, ExperimentSpec

SPEC = ExperimentSpec(
    arm="highest_point",
    experiment=1,
    scene="table",
    towel="square_towel",
    planner="highest_point",
    towels=2,
    protocol=FIXED_TRIES,
    tries=1,
    pile_seed=11,
    camera_seed=12,
    physics="coarse",
)


def _cfg(spec):
    return get_preset(spec.physics).scene_config(
        scene=spec.scene, towel=spec.towel, num_towels=spec.towels, seed=spec.pile_seed, robot=True
    )


def test_only_piles_of_several_experiments_are_shared(tmp_path):
    other_planner = dataclasses.replace(SPEC, arm="convex_wrinkle", planner="convex_wrinkle")
    own_pile = dataclasses.replace(SPEC, experiment=2, pile_seed=13)
    assert piles.mark_shared(tmp_path, [SPEC, other_planner, own_pile]) == [piles.pile_id(SPEC)]
    assert piles.is_shared(tmp_path, other_planner)
    assert not piles.is_shared(tmp_path, own_pile)
    assert piles.mark_shared(tmp_path / "alone", [own_pile]) == []
    assert not (tmp_path / "alone").exists()  # nothing to share, nothing written


def test_a_loaded_pile_goes_on_exactly_as_the_built_one(tmp_path):
    built, reused = piles.settled_pile(tmp_path, SPEC, _cfg(SPEC))
    loaded, reused_again = piles.settled_pile(tmp_path, SPEC, _cfg(SPEC))
    assert (reused, reused_again) == (False, True)
    assert loaded.settle_info == built.settle_info
    for scene in (built, loaded):
        for _ in range(100):
            mujoco.mj_step(scene.model, scene.data)
    np.testing.assert_array_equal(loaded.data.qpos, built.data.qpos)
    np.testing.assert_array_equal(loaded.data.qvel, built.data.qvel)


def test_released_when_every_experiment_that_uses_it_finished(tmp_path):
    other = dataclasses.replace(SPEC, arm="convex_wrinkle", planner="convex_wrinkle")
    piles.mark_shared(tmp_path, [SPEC, other])
    piles.settled_pile(tmp_path, SPEC, _cfg(SPEC))
    saved = tmp_path / piles.PILES / piles.pile_id(SPEC) / "pile.npz"
    piles.release(tmp_path, [SPEC, other], finished={SPEC.key})
    assert saved.exists()  # the other planner still needs it
    piles.release(tmp_path, [SPEC, other], finished={SPEC.key, other.key})
    assert not (tmp_path / piles.PILES).exists()


def test_a_comparison_builds_each_pile_once_and_leaves_none_behind(tmp_path):
    from towelsim.cli import main

    argv = ["compare", "--planners", "highest_point,convex_wrinkle", "--tries", "1"]
    argv += ["--tries-per-pile", "1", "--towels", "1", "--workers", "1", "--quiet"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    results = {
        p.parent.name: json.loads(p.read_text())
        for p in (tmp_path / "experiments").glob("*/result.json")
    }
    reused = {k: r["pile"]["reused"] for k, r in results.items()}
    assert reused == {"highest_point_e01": False, "convex_wrinkle_e01": True}
    first, second = (r["pile"] for r in results.values())
    assert {**first, "reused": None} == {**second, "reused": None}
    assert not (tmp_path / piles.PILES).exists()


def test_every_experiment_of_a_shared_pile_takes_the_same_first_picture(tmp_path, monkeypatch):
    import hashlib

    from towelsim.paper.protocols import CompareConfig, compare_specs
    from towelsim.runs.experiment import run_experiment
    from towelsim.sensing import sensor

    pictures = []
    capture = sensor.D435.capture

    def spy(self, data, rng=None):
        frame = capture(self, data, rng)
        pictures.append(hashlib.sha1(np.ascontiguousarray(frame.depth).tobytes()).hexdigest())
        return frame

    monkeypatch.setattr(sensor.D435, "capture", spy)
    specs = compare_specs(CompareConfig(tries=1, tries_per_pile=1, towels=2, physics="coarse"))
    piles.mark_shared(tmp_path, specs)
    results = [run_experiment(s, tmp_path) for s in specs]
    assert [r.pile["reused"] for r in results] == [False, True]
    assert len(pictures) == 2 and pictures[0] == pictures[1]


def test_killed_in_its_first_try_an_experiment_resumes_with_the_same_result(tmp_path):
    """The checkpoint before the first try is a saved pile too: resumed from it, the first
    try must be the one an uninterrupted experiment makes."""
    from towelsim.paper.protocols import CompareConfig, compare_specs
    from towelsim.runs.experiment import _Job, experiment_dir, run_experiment

    # a convex-wrinkle grasp on this pile moves by centimetres for a 5 ms older picture
    cfg = CompareConfig(tries=1, tries_per_pile=1, towels=2, physics="coarse")
    spec = compare_specs(cfg)[1]
    assert spec.planner == "convex_wrinkle"
    whole = run_experiment(spec, tmp_path / "whole")
    killed = tmp_path / "killed"
    job = _Job(spec, killed, experiment_dir(killed, spec), None)  # commits before try 0
    job.runner.camera.close()
    assert not (job.exp_dir / "drop.npz").exists()  # the drop's checkpoint gave way to it
    resumed = run_experiment(spec, killed)

    def outcome(result):
        return [(r["gn"], r["failure"], r["grasp"]["position"]) for r in result.records]

    assert outcome(resumed) == outcome(whole)
