"""A try whose grasp the arm cannot execute asks the planner again, without that spot."""

from __future__ import annotations

import numpy as np
import pytest
from towelsim.planners.base import CameraPose, Grasp

from towelsim.errors import ConfigError
from towelsim.known_cases import lay_flat
from towelsim.robot.grasp import PickResult
from towelsim.robot.outcome import Failure
from towelsim.runs.trial import ReplanConfig, TrialRunner, without_axis
from towelsim.sim.scene import SceneConfig
from towelsim.world import build_scene


def test_without_axis_removes_the_points_near_the_grasp_axis_only():
    cloud = np.array([[0.0, 0.0, 1.0], [0.04, 0.0, 0.5], [0.06, 0.0, 1.0], [0.0, -0.2, 0.9]])
    grasp = Grasp(np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.0, 0.03, "test")
    kept = without_axis(cloud, CameraPose.identity(), grasp, 0.05)
    np.testing.assert_array_equal(kept, cloud[[2, 3]])  # distance to the axis, not the point


def test_replan_config_is_checked():
    with pytest.raises(ConfigError):
        ReplanConfig(max_replans=-1)
    with pytest.raises(ConfigError):
        ReplanConfig(exclusion_radius=0.0)


class FencedPicker:
    """A stand-in for ``Picker``: grasps with x < ``fence`` are unreachable, others GN 1."""

    def __init__(self, fence: float):
        self.fence = fence
        self.asked: list[np.ndarray] = []

    def pick(self, position, approach, closing, width):
        self.asked.append(np.asarray(position))
        if position[0] < self.fence:
            return PickResult(0, [], Failure.UNREACHABLE, detail=f"fence at x = {self.fence}")
        return PickResult(1, [0], Failure.NONE, pinched_after_close=True)


@pytest.fixture(scope="module")
def flat_towel():
    scene = build_scene(SceneConfig(scene="table", towel="square_towel", num_towels=1, robot=True))
    lay_flat(scene)
    return scene


def runner(scene, picker, **replan) -> TrialRunner:
    rng = np.random.default_rng(0)
    return TrialRunner(
        scene, "highest_point", rng=rng, picker=picker, replan=ReplanConfig(**replan)
    )


def test_an_unreachable_grasp_is_replanned_elsewhere_and_the_executed_one_scored(flat_towel):
    picker = FencedPicker(fence=0.0)
    trial = runner(flat_towel, picker)
    # The runner's camera noise comes from default_rng(0): the same capture gives the
    # planner's first choice, which is then fenced off.
    frame = trial.camera.capture(flat_towel.data, np.random.default_rng(0))
    first = trial.planner.plan(frame.roi_cloud(flat_towel.layout.roi), frame.camera)
    picker.fence = first.position[0] + 1e-6
    record = trial.one_try(0)
    assert record.gn == 1 and record.failure == "none"
    assert record.replans == len(picker.asked) - 1 >= 1
    gaps = [np.linalg.norm((p - picker.asked[0])[:2]) for p in picker.asked[1:]]
    assert min(gaps) >= 0.05
    np.testing.assert_allclose(record.grasp["position"], picker.asked[-1])
    trial.camera.close()


def test_with_no_reachable_grasp_the_try_is_unreachable_after_the_allowed_replans(flat_towel):
    picker = FencedPicker(fence=np.inf)
    trial = runner(flat_towel, picker, max_replans=3)
    record = trial.one_try(0)
    assert record.gn == 0 and record.failure == "unreachable"
    assert len(picker.asked) == 4 and record.replans == 3
    assert record.detail.startswith("4 grasps unreachable")
    np.testing.assert_allclose(record.grasp["position"], picker.asked[-1])
    trial.camera.close()


def test_without_replans_an_unreachable_grasp_ends_the_try_as_before(flat_towel):
    picker = FencedPicker(fence=np.inf)
    record = runner(flat_towel, picker, max_replans=0).one_try(0)
    assert record.failure == "unreachable" and record.replans == 0
    assert len(picker.asked) == 1 and record.detail == "fence at x = inf"


def test_replans_are_counted_in_the_reports_and_old_records_count_none():
    from towelsim.reporting.tally import replan_counts, replans_text

    records = [{"replans": 2}, {"replans": 0}, {}, {"replans": 1}]  # {}: before the field
    counts = replan_counts(records)
    assert counts == {"tries": 2, "grasps": 3}
    assert replans_text(counts).startswith("2 tries replanned")


class WarningPicker(FencedPicker):
    """Executes every grasp; MuJoCo warns ``inertia`` twice during the pick."""

    def __init__(self, scene):
        super().__init__(fence=-np.inf)
        self.scene = scene

    def pick(self, position, approach, closing, width):
        import mujoco

        self.scene.data.warning[mujoco.mjtWarning.mjWARN_INERTIA].number += 2
        return super().pick(position, approach, closing, width)


def test_mujoco_warnings_raised_during_a_try_are_counted_in_its_record_and_the_reports(
    flat_towel,
):
    from towelsim.reporting.tally import warning_counts, warnings_text

    trial = runner(flat_towel, WarningPicker(flat_towel))
    warned = trial.one_try(0)  # the counter already stood at any earlier warnings
    quiet = runner(flat_towel, FencedPicker(fence=-np.inf)).one_try(1)
    assert warned.mujoco_warnings == {"inertia": 2} and quiet.mujoco_warnings == {}
    records = [warned.__dict__, quiet.__dict__, {}]  # {}: before the field
    counts = warning_counts(records)
    assert counts == {"recorded": 2, "tries": 1, "warnings": {"inertia": 2}}
    assert warnings_text(counts).startswith("1 of 2 tries raised MuJoCo warnings")
    assert "not recorded" in warnings_text(warning_counts([{}]))
    trial.camera.close()
