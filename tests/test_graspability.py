"""The geometric ground truth of a grasp (``towelsim.robot.graspability``) on the known
cases, and its pad geometry against the gripper's model."""

from __future__ import annotations

import numpy as np
import pytest

from towelsim.known_cases import ACROSS, DOWN, case_scene
from towelsim.robot.graspability import DOUBLE, HIT, MISS, label_grasp, pad_box


@pytest.mark.parametrize(("name", "outcome"), [("fold", HIT), ("flat", MISS), ("two_fold", DOUBLE)])
def test_the_known_cases_are_labelled_as_the_pinch_model_scores_them(name, outcome):
    scene, point = case_scene(name)
    label = label_grasp(scene, point, DOWN, ACROSS, 0.030)
    assert label.outcome == outcome
    assert len(label.towels) == {"hit": 1, "miss": 0, "double": 2}[outcome]


def test_a_grasp_beside_the_fold_is_a_miss():
    scene, point = case_scene("fold")
    assert label_grasp(scene, point + [0.0, 0.25, 0.0], DOWN, ACROSS, 0.030).outcome == MISS


def test_the_pad_box_is_the_gripper_models():
    """Half width and length of the pads as compiled (the constants must agree with the
    gripper asset)."""
    import mujoco
    from towelsim.assets import asset_path

    from towelsim.robot import names as rn

    model = mujoco.MjModel.from_xml_path(str(asset_path("gripper", "gripper.xml")))
    half = model.geom(rn.LEFT_PAD).size
    box = pad_box(0.030)
    assert box.half_width == pytest.approx(half[1]) and box.length == pytest.approx(2 * half[2])
    np.testing.assert_allclose([box.x_lo, box.x_hi], [-0.015, 0.015])
