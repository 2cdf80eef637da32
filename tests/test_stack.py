"""One spec and one builder (``towelsim.runs.stack``), and the run identity that holds it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from towelsim import planners, presets
from towelsim.errors import ConfigError
from towelsim.runs import campaign
from towelsim.runs.stack import StackSpec, differences
from towelsim.runs.trial import ReplanConfig, TrialRunner, drive
from towelsim.sensing.sensor import D435Config
from towelsim.world import build_scene

PILE = {"scene": "table", "towel": "square_towel", "num_towels": 2, "seed": 3}


def test_a_spec_from_a_preset_holds_the_presets_settings():
    spec = StackSpec.from_preset("coarse", planner="highest_point", **PILE)
    coarse = presets.get_preset("coarse")
    assert spec.scene == coarse.scene_config(**{**PILE, "robot": True})
    assert spec.pick == coarse.pick and spec.preset == "coarse"
    assert spec.replan == ReplanConfig() and spec.sensor == D435Config()
    assert StackSpec.from_preset(None, **PILE).preset == presets.DEFAULT_PRESET


def test_bad_settings_are_refused_before_anything_is_built():
    with pytest.raises(ConfigError, match="unknown planner"):
        StackSpec.from_preset(planner="no_such_planner", **PILE)
    with pytest.raises(ConfigError):
        StackSpec.from_preset(planner="highest_point", planner_overrides={"nope": 1}, **PILE)
    with pytest.raises(ConfigError, match="unknown grasp model"):
        StackSpec.from_preset(grasp_model="glue", **PILE)
    with pytest.raises(ConfigError, match="without a planner"):
        StackSpec.from_preset(planner_overrides={"k": 1.0}, **PILE)


def test_the_tree_resolves_what_the_names_stand_for():
    spec = StackSpec.from_preset(planner="convex_wrinkle", planner_overrides={"k": 1.0}, **PILE)
    tree = spec.tree()
    assert tree["towel_kind"]["name"] == "square_towel" and tree["layout"]["name"] == "table"
    assert tree["planner_config"]["k"] == 1.0 and "robot" in tree
    assert tree["scene"]["seed"] == 3 and "seed" not in spec.tree(seed=False)["scene"]
    # the digest follows every leaf, the seedless one only the settings
    other = spec.with_seed(4)
    assert other.digest() != spec.digest() and other.digest(False) == spec.digest(False)
    finer = dataclasses.replace(spec, sensor=D435Config(width=640))
    assert differences(spec.tree(), finer.tree()) == ["sensor.width"]


def test_a_resumed_run_refuses_a_setting_resolved_otherwise(tmp_path, monkeypatch):
    """Not only the presets: any default of the resolved stack (here a planner's) that
    changed between sessions is refused on resume, and named."""
    from towelsim.paper.protocols import ReproduceConfig, table_specs

    specs = table_specs(ReproduceConfig(tables=(6,), experiments=1, towels=2, tries=1))
    campaign.claim_run_dir(tmp_path, campaign.identity("reproduce", specs), {})
    assert campaign.claim_run_dir(tmp_path, campaign.identity("reproduce", specs), {})
    entry = planners.registry.spec(specs[0].planner)
    changed = dataclasses.replace(entry, config=dataclasses.replace(entry.config, k=9.0))
    monkeypatch.setitem(planners.registry._REGISTRY, entry.name, changed)
    with pytest.raises(ConfigError, match="planner_config.k"):
        campaign.claim_run_dir(tmp_path, campaign.identity("reproduce", specs), {})


def test_a_run_from_before_the_whole_record_is_refused_with_its_revision(tmp_path):
    from towelsim.paper.protocols import ReproduceConfig, table_specs
    from towelsim.runs import checkpoint

    specs = table_specs(ReproduceConfig(tables=(6,), experiments=1, towels=2, tries=1))
    ident = campaign.identity("reproduce", specs)
    old = {k: v for k, v in ident.items() if k != "stacks"}
    checkpoint.write_json(tmp_path / campaign.RUN_FILE, {"identity": old, "git_revision": "abc"})
    with pytest.raises(ConfigError, match=r"revision it began under \(abc\)"):
        campaign.claim_run_dir(tmp_path, ident, {})


class _Counting:
    """A stand-in runner for :func:`drive`."""

    def __init__(self):
        self.made = []

    def one_try(self, k):
        self.made.append(k)
        return k


def test_drive_makes_tries_until_told_to_stop_and_resumes_from_start():
    runner = _Counting()
    assert list(drive(runner, lambda k: k >= 3)) == [0, 1, 2]
    assert list(drive(runner, lambda k: k >= 5, start=3)) == [3, 4]


def test_the_runners_default_picker_is_the_default_presets(monkeypatch):
    """No second set of defaults: a runner built without a picker uses the default preset's
    pick settings (the builder's), not the reference ones."""
    import towelsim.runs.trial as trial

    made = {}

    class Recorder:
        def __init__(self, scene, cfg):
            made["cfg"] = cfg

    class Scene:
        model = None
        cfg = type("C", (), {"seed": 0})()

    monkeypatch.setattr(trial, "Picker", Recorder)
    monkeypatch.setattr(trial, "D435", lambda model, cfg: None)
    TrialRunner(Scene(), "highest_point", rng=np.random.default_rng(0))
    assert made["cfg"] == presets.get_preset().pick_config()


def test_a_planner_registered_from_outside_is_taken_by_name_everywhere():
    from towelsim.planners.highest_point import HighestPointConfig, HighestPointPlanner

    planners.register("my_highest", HighestPointPlanner, HighestPointConfig(), "test copy")
    try:
        assert "my_highest" in planners.names()
        spec = StackSpec.from_preset(planner="my_highest", **PILE)  # validated by name
        assert spec.tree()["planner_config"] == dataclasses.asdict(HighestPointConfig())
        assert planners.get("my_highest").plan is not None
        with pytest.raises(ConfigError, match="registered already"):
            planners.register("my_highest", HighestPointPlanner, HighestPointConfig())
        with pytest.raises(ConfigError, match="dataclass instance"):
            planners.register("bad", HighestPointPlanner, {"k": 1})
    finally:
        planners.unregister("my_highest")
    assert "my_highest" not in planners.names()
    with pytest.raises(ConfigError, match="built-in"):
        planners.unregister("highest_point")


def test_the_robot_is_a_setting_of_the_stack():
    """The mount and the gripper come from the spec (``arm``), down to the compiled model
    and the IK, and into the resolved tree."""
    from towelsim.robot.arm import RobotConfig, robot_config
    from towelsim.robot.names import GRIPPER_ACTUATOR, scoped
    from towelsim.runs.stack import build

    default = robot_config("table")
    arm = dataclasses.replace(default, base_pos=(0.05, -0.5, 0.9), grip_force=12.0)
    spec = StackSpec.from_preset(arm=arm, **{**PILE, "num_towels": 1})
    assert spec.tree()["robot"]["grip_force"] == 12.0
    assert StackSpec.from_preset(**PILE).tree()["robot"]["base_pos"] == list(default.base_pos)
    stack = build(spec, scene=_unsettled(spec))
    model = stack.scene.model
    act = model.actuator(scoped(GRIPPER_ACTUATOR)).id
    assert list(model.actuator_forcerange[act]) == [-12.0, 12.0]
    assert stack.picker.ik.cfg == arm
    with pytest.raises(ConfigError):
        StackSpec.from_preset(arm=RobotConfig(grip_force=-1.0), **PILE)


def _unsettled(spec):
    """The spec's scene without dropping the pile (enough to look at the model)."""

    return build_scene(spec.scene)


def test_a_state_saved_before_the_arm_setting_keeps_its_signature():
    """``SceneConfig.arm`` came after states were first saved: at its default it is left
    out of the recorded config, so those piles and checkpoints still load."""
    from towelsim.robot import robot_config
    from towelsim.sim.scene import SceneConfig, _config_text

    assert "arm=" not in _config_text(SceneConfig())
    plain = repr(SceneConfig()).replace(
        ", arm=None, hang=None, top_layer=None, bending_correction=False)", ")"
    )
    assert _config_text(SceneConfig()) == plain  # and hang, top_layer, bending_correction
    assert "arm=RobotConfig" in _config_text(SceneConfig(arm=robot_config("basket")))


def test_build_runs_a_planner_object_of_the_users():
    """A planner need not be registered to be run: ``build(spec, planner=obj)``."""
    from towelsim.planners.base import NoGrasp

    from towelsim.runs.stack import build

    class Nothing:
        name = "nothing"

        def plan(self, cloud, camera):
            return NoGrasp("never grasps", self.name, code="test")

    spec = StackSpec.from_preset(**{**PILE, "num_towels": 1})  # no planner named

    stack = build(spec, scene=build_scene(spec.scene), planner=Nothing())
    record = stack.runner.one_try(0)
    stack.close()
    assert (record.planner, record.failure, record.no_grasp_reason) == (
        "nothing",
        "no_grasp",
        "never grasps",
    )
