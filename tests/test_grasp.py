"""The contact grasp model (friction only) with the UR5e: a fold lifts one towel, a flat towel
nothing, a fold of two towels both; an unreachable grasp is classified, not a crash. These
are the contact model's tests, kept as they were (``CONTACT``); the pinch model, the
default, has its own (``tests/test_pinch.py``).

The test towels are built where the answer is known (``experiments/studies/grasp_lab.md``): a square
towel folded about the line x = 0 lies on the table with its rolled crease standing ~3 cm;
the gripper comes down on the crease's outer edge and closes across it.
"""

from __future__ import annotations

import numpy as np
import pytest

from towelsim.known_cases import ACROSS, DOWN, crease_apex, crease_edge, lay_flat, lay_folded
from towelsim.robot.arm import grasp_pose
from towelsim.robot.grasp import PickConfig, Picker
from towelsim.robot.outcome import Failure
from towelsim.sim.scene import SceneConfig, TowelScene
from towelsim.world import build_scene

TABLE = 0.75
#: the grasp model these tests are about
CONTACT = "contact"


def table_scene(num_towels: int) -> TowelScene:
    return build_scene(
        SceneConfig(scene="table", towel="square_towel", num_towels=num_towels, robot=True)
    )


@pytest.fixture(scope="module")
def fold_result():
    scene = table_scene(1)
    lay_folded(scene, [0])
    return Picker(scene, PickConfig(resettle=False, grasp_model=CONTACT)).pick(
        crease_edge(scene), DOWN, ACROSS
    )


def test_grasp_across_a_fold_lifts_one_towel(fold_result):
    assert fold_result.gn == 1, fold_result
    assert fold_result.failure is Failure.NONE and fold_result.pinched_after_close


def test_grasp_on_a_flat_towel_lifts_nothing():
    scene = table_scene(1)
    lay_flat(scene)
    result = Picker(scene, PickConfig(resettle=False, grasp_model=CONTACT)).pick(
        [0.0, 0.0, TABLE + 0.003], DOWN, ACROSS
    )
    assert result.gn == 0 and result.failure in (Failure.EMPTY_GRASP, Failure.SLIPPED)


def test_grasp_across_two_towels_folded_together_lifts_both():
    scene = table_scene(2)
    lay_folded(scene, [0, 1])
    result = Picker(scene, PickConfig(resettle=False, grasp_model=CONTACT)).pick(
        crease_apex(scene), DOWN, ACROSS
    )
    assert result.gn == 2 and result.failure is Failure.DOUBLE_GRASP, result


def test_out_of_reach_grasp_is_classified_unreachable():
    scene = table_scene(1)
    result = Picker(scene, PickConfig(grasp_model=CONTACT)).pick(
        [1.5, 1.5, TABLE + 0.01], DOWN, ACROSS
    )
    assert result.failure is Failure.UNREACHABLE and result.gn == 0
    assert "workspace" in result.detail


def test_lifted_towel_is_carried_out_of_the_pile(fold_result):
    assert fold_result.lifted == [0]
    assert set(fold_result.phase_wall_s) >= {"pre_grasp", "descend", "close", "lift", "hold"}


def test_unstable_try_is_counted_and_the_scene_restored(monkeypatch):
    scene = table_scene(1)
    flat = scene.towels[0].flat
    scene.place(0, np.column_stack([flat, np.full(len(flat), TABLE + scene.kind.radius + 0.001)]))
    before = scene.data.qpos.copy()
    picker = Picker(scene, PickConfig(resettle=False, grasp_model=CONTACT))

    def diverge(*_):
        scene.data.qvel[scene.towels[0].dof[0, 2]] = np.nan
        scene.step(1)

    monkeypatch.setattr(picker, "_close", diverge)
    result = picker.pick([0.0, 0.0, TABLE + 0.003], DOWN, ACROSS)
    assert result.failure is Failure.UNSTABLE and "seed=" in result.detail
    np.testing.assert_array_equal(scene.data.qpos, before)
    assert scene.in_pile == [0]
    scene.step(5)  # the restored scene steps on without raising


# -- the fast preset's levers (physics throughput) ---------------------------------------------
def test_fold_grasp_gives_the_same_result_with_the_fast_levers(fold_result):
    """Kinematic approach through free air and the early end of an empty lift leave a
    successful grasp as it was, in less simulated time."""
    scene = table_scene(1)
    lay_folded(scene, [0])
    cfg = PickConfig(
        resettle=False, approach_clearance=0.02, empty_lift_window=0.1, grasp_model=CONTACT
    )
    fast = Picker(scene, cfg).pick(crease_edge(scene), DOWN, ACROSS)
    assert fast.gn == fold_result.gn == 1 and fast.failure is Failure.NONE
    assert fast.sim_time_s < fold_result.sim_time_s - 1.0  # most of the 2 s descent skipped


def test_kinematic_approach_stops_short_of_the_cloth():
    scene = table_scene(1)
    lay_folded(scene, [0])
    picker = Picker(scene, PickConfig(approach_clearance=0.02, grasp_model=CONTACT))
    target = grasp_pose(picker._tcp_target(crease_edge(scene), DOWN), DOWN, ACROSS)
    plan, why = picker._plan(target)
    assert plan is not None, why
    first = picker._first_near_cloth(plan["descend"])
    assert 0 < first < len(plan["descend"])
    top = max(scene.vertices(0)[:, 2])
    tcp = [picker.ik.forward(q).position[2] for q in plan["descend"][first - 1 : first + 1]]
    assert tcp[0] > top + 0.02 - 1e-3  # the last kinematic waypoint is clear ...
    assert tcp[1] < top + 0.02 + scene.kind.radius + 0.006  # ... the next one is near


def test_empty_lift_ends_early_with_gn_zero():
    scene = table_scene(1)
    lay_flat(scene)
    ref = Picker(scene, PickConfig(resettle=False, grasp_model=CONTACT)).pick(
        [0.0, 0.0, TABLE + 0.003], DOWN, ACROSS
    )
    lay_flat(scene)
    cfg = PickConfig(resettle=False, empty_lift_window=0.1, grasp_model=CONTACT)
    fast = Picker(scene, cfg).pick([0.0, 0.0, TABLE + 0.003], DOWN, ACROSS)
    assert ref.gn == fast.gn == 0
    assert "lift ended early" in fast.detail and "hold" not in fast.phase_wall_s
    assert fast.sim_time_s < ref.sim_time_s


def test_deep_towels_are_frozen_for_the_try_and_thawed_after():
    scene = table_scene(2)
    lay_folded(scene, [0, 1])
    contype = scene.model.flex_contype.copy()
    dof_m0 = scene.model.dof_M0.copy()
    cfg = PickConfig(
        resettle=False, freeze_depth=0.0, grasp_model=CONTACT
    )  # both towels lie below the grasp point
    frozen_during = []
    picker = Picker(scene, cfg)
    picker.observer = lambda phase: frozen_during.append(list(scene.frozen))
    result = picker.pick(crease_apex(scene) + np.array([0.0, 0.0, 0.05]), DOWN, ACROSS)
    assert any(f == [0, 1] for f in frozen_during), frozen_during
    assert scene.frozen == [] and result.gn == 0 and result.frozen == [0, 1]
    np.testing.assert_array_equal(scene.model.flex_contype, contype)
    np.testing.assert_array_equal(scene.model.dof_M0, dof_m0)  # the inertia given back


def test_resettle_frozen_thaws_the_deep_towels_after_the_resettle_where_they_were():
    scene = table_scene(2)
    lay_folded(scene, [0, 1])
    qpos = np.concatenate([scene.towels[i].qpos.ravel() for i in (0, 1)])
    before = scene.data.qpos[qpos].copy()
    cfg = PickConfig(
        freeze_depth=0.0, resettle_frozen=True, grasp_model=CONTACT
    )  # both lie below the grasp
    frozen_at = {}
    picker = Picker(scene, cfg)
    picker.observer = lambda phase: frozen_at.setdefault(phase, list(scene.frozen))
    result = picker.pick(crease_apex(scene) + np.array([0.0, 0.0, 0.05]), DOWN, ACROSS)
    assert result.gn == 0 and "resettle" in result.phase_wall_s
    assert frozen_at["resettle"] == [0, 1] and scene.frozen == []
    np.testing.assert_array_equal(scene.data.qpos[qpos], before)  # pinned through it all


@pytest.mark.xfail(
    strict=True,
    reason="mass-scaled soft contact: a 0.2 g towel vertex cannot push back on the pads, so a "
    "20 N grip carries 1-2 N across a fold (experiments/studies/grasp_lab.md, 'Pinch force'); "
    "fix the cloth-cloth contact, do not tune the pads to pass this",
)
def test_a_pinched_fold_carries_the_grip_force():
    import mujoco

    scene = table_scene(1)
    lay_folded(scene, [0])
    m, d = scene.model, scene.data
    pads = [int(p) for p in scene.robot.pads]
    held = []

    def pad_forces(phase: str) -> None:
        if phase != "hold":
            return
        wrench, total = np.zeros(6), np.zeros(2)
        for i in range(d.ncon):
            c = d.contact[i]
            for k, pad in enumerate(pads):
                if pad in (c.geom[0], c.geom[1]) and max(c.flex) >= 0:
                    mujoco.mj_contactForce(m, d, i, wrench)
                    total[k] += wrench[0]
        held.append(total)

    picker = Picker(scene, PickConfig(resettle=False, grasp_model=CONTACT))
    picker.observer = pad_forces
    result = picker.pick(crease_edge(scene), DOWN, ACROSS)
    assert result.gn == 1
    grip = m.actuator_forcerange[scene.robot.gripper_actuator, 1]  # 20 N
    assert np.all(held[-1] >= 0.5 * grip), held[-1]


def test_a_grasp_deep_on_the_near_side_of_the_basket_is_planned_from_the_bottom():
    # Chosen at the pre-grasp, the arm branch's forearm meets the near rim on the way down
    # (experiments/results/basket_reach); chosen at the grasp pose, the path clears it.
    scene = build_scene(SceneConfig(scene="basket", num_towels=0, robot=True))
    picker = Picker(scene)
    target = grasp_pose([0.0, -0.12, 0.04], DOWN, ACROSS)
    q0 = picker.robot.arm_q(scene.data)
    old, why = picker._plan_from_pre_grasp(target, q0)
    assert old is None and "descent collides" in why and "forearm" in why
    plan, why = picker._plan(target)
    assert plan is not None, why
    path = plan["descend"]
    assert all(not picker.ik.collisions(q) for q in path)
    np.testing.assert_allclose(plan["pre"], path[0])
    start, end = picker.ik.forward(path[0]), picker.ik.forward(path[-1])
    np.testing.assert_allclose(end.position, [0.0, -0.12, 0.04], atol=2e-3)
    np.testing.assert_allclose(start.position, [0.0, -0.12, 0.04 + 0.10], atol=2e-3)
    assert abs(end.rotation[:, 0] @ ACROSS) > 0.999  # fingers close across, either way round
    np.testing.assert_allclose(picker.ik.forward(plan["lift"][0]).position, end.position, atol=2e-3)


def test_where_the_first_plan_works_it_is_the_plan():
    # The fallback must leave every grasp that was executable as it was (same joint path).
    scene = table_scene(0)
    picker = Picker(scene)
    target = grasp_pose([0.05, 0.02, TABLE + 0.01], DOWN, ACROSS)
    first, _ = picker._plan_from_pre_grasp(target, picker.robot.arm_q(scene.data))
    plan, _ = picker._plan(target)
    for key in ("pre", "descend", "lift"):
        np.testing.assert_array_equal(plan[key], first[key])


def test_the_reach_map_writes_its_summary_and_figure(tmp_path):
    from towelsim.experiments.studies import basket_reach

    args = ["--nx", "2", "--ny", "2", "--angles", "1", "--heights", "0.14", "--out", str(tmp_path)]
    assert basket_reach.main(args) == 0
    assert "| 14 cm | Picker |" in (tmp_path / "summary.md").read_text()
    assert (tmp_path / "reach.png").stat().st_size > 0
