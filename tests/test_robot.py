"""The UR5e + gripper model, its placement in the scenes, IK and trajectories."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from towelsim.planners import CameraPose, Grasp, Intrinsics

from towelsim.errors import ConfigError
from towelsim.robot import arm as R
from towelsim.robot import names as rn
from towelsim.sim.layouts import LAYOUTS, get_layout
from towelsim.sim.scene import SceneConfig, build_spec
from towelsim.world import build_scene

POS_TOL, ROT_TOL_DEG = 0.002, 2.0  # the tracker: "IK reaches a pose within 2 mm and 2°"


@pytest.fixture(scope="module")
def iks() -> dict[str, R.RobotIK]:
    return {scene: R.RobotIK(scene) for scene in LAYOUTS}


def _standalone_spec() -> mujoco.MjSpec:
    """The robot (arm with the gripper at its flange) alone on a floor, as
    ``assets/ur5e/scene.xml`` shows the arm: its options and floor."""
    spec = R.robot_spec()
    scene = mujoco.MjSpec.from_file(str(R.asset_path("scene.xml")))
    spec.option.timestep, spec.option.integrator = scene.option.timestep, scene.option.integrator
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3.0, 3.0, 0.05])
    return spec


def _standalone() -> tuple[mujoco.MjModel, mujoco.MjData, R.RobotHandle]:
    model = R.compile_spec(_standalone_spec())
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(rn.HOME).id)
    mujoco.mj_forward(model, data)
    return model, data, R.RobotHandle(model, prefix="")


# -- the model ---------------------------------------------------------------------------------
def test_robot_scene_compiles_and_steps_without_warnings():
    model, data, robot = _standalone()
    assert model.njnt == 8 and model.nu == 7
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)
    assert np.abs(robot.arm_q(data) - robot.home_q).max() < 1e-3  # servos hold the pose


def _dh(q: np.ndarray) -> np.ndarray:
    """Standard DH forward kinematics of the UR5e: base to flange, 4x4."""
    d = [R.DH_D1, 0.0, 0.0, R.DH_D4, R.DH_D5, R.DH_D6]
    a = [0.0, R.DH_A2, R.DH_A3, 0.0, 0.0, 0.0]
    alpha = [math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0]
    t = np.eye(4)
    for qi, di, ai, al in zip(q, d, a, alpha, strict=True):
        ct, st, ca, sa = math.cos(qi), math.sin(qi), math.cos(al), math.sin(al)
        t = t @ np.array(
            [
                [ct, -st * ca, st * sa, ai * ct],
                [st, ct * ca, -ct * sa, ai * st],
                [0, sa, ca, di],
                [0, 0, 0, 1],
            ]
        )
    return t


def test_forward_kinematics_is_the_published_dh_chain():
    model, data, robot = _standalone()
    flange = model.site(rn.FLANGE).id
    rng = np.random.default_rng(0)
    for _ in range(10):
        q = rng.uniform(-math.pi, math.pi, 6)
        robot.move_arm(model, data, q)
        t = _dh(q)
        np.testing.assert_allclose(data.site_xpos[flange], t[:3, 3], atol=1e-6)
        np.testing.assert_allclose(data.site_xmat[flange].reshape(3, 3), t[:3, :3], atol=1e-6)
        tcp, rot = robot.tcp_pose(data)
        np.testing.assert_allclose(tcp, t[:3, 3] + R.TOOL_LENGTH * t[:3, 2], atol=1e-6)


def test_tcp_sits_between_the_pad_tips_with_x_along_closing():
    model, data, robot = _standalone()
    robot.set_opening(model, data, 0.030)
    tcp, rot = robot.tcp_pose(data)
    left, right = (data.geom_xpos[g] for g in robot.pads)
    half_len = model.geom_size[robot.pads[0], 2]
    np.testing.assert_allclose(0.5 * (left + right) + half_len * rot[:, 2], tcp, atol=1e-9)
    assert np.dot(left - right, rot[:, 0]) > 0  # left pad on the TCP's +x side
    np.testing.assert_allclose(rot[:, 2], [0, 0, -1], atol=1e-3)  # home points down


def test_home_keyframe_is_collision_free(iks):
    model, data, _ = _standalone()
    assert data.ncon == 0
    for ik in iks.values():
        assert ik.collisions(ik.home_q) == ()


def _spheres(model, data, geom: int) -> list[tuple[np.ndarray, float]]:
    """Spheres covering a geom: along a capsule's (or cylinder's) axis, else its bounding
    sphere."""
    round_ = (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER))
    if int(model.geom_type[geom]) not in round_:
        return [(data.geom_xpos[geom], model.geom_rbound[geom])]
    radius, half = model.geom_size[geom, :2]
    axis = data.geom_xmat[geom].reshape(3, 3)[:, 2]
    spheres = np.linspace(-1, 1, 11)  # 10 gaps: each sphere grows by half a gap
    return [(data.geom_xpos[geom] + s * half * axis, radius + 0.1 * half) for s in spheres]


@pytest.mark.parametrize("scene", sorted(LAYOUTS))
def test_home_is_out_of_the_camera_view(scene, iks):
    ik, layout = iks[scene], get_layout(scene)
    camera = CameraPose.looking_down(layout.camera_height)
    k = Intrinsics.d435()
    tx, ty = 0.5 * k.width / k.fx, 0.5 * k.height / k.fy
    sides = np.array([[1, 0, tx], [-1, 0, tx], [0, 1, ty], [0, -1, ty], [0, 0, 1]], dtype=float)
    sides /= np.linalg.norm(sides, axis=1, keepdims=True)  # inside the frustum: n . p > 0
    ik.forward(ik.home_q)
    for geom in ik.robot.geoms:
        for centre, radius in _spheres(ik.model, ik.data, geom):
            p = camera.to_camera(centre[None])[0]
            assert (sides @ p).min() < -radius, ik.model.body(ik.model.geom_bodyid[geom]).name


# -- gripper -----------------------------------------------------------------------------------
def _pad_gap(model, data, robot: R.RobotHandle) -> float:
    _, rot = robot.tcp_pose(data)
    left, right = (data.geom_xpos[g] for g in robot.pads)
    thickness = model.geom_size[robot.pads, 0].sum()
    return float(np.dot(left - right, rot[:, 0]) - thickness)


def test_gripper_opens_to_the_pre_grasp_opening():
    model, data, robot = _standalone()
    robot.set_opening(model, data, 0.070)
    robot.set_gripper_target(data, R.RobotConfig().opening)
    for _ in range(500):  # 1 s
        mujoco.mj_step(model, data)
    assert _pad_gap(model, data, robot) == pytest.approx(0.030, abs=2e-4)
    assert robot.opening(data) == pytest.approx(0.030, abs=2e-4)


def _with_box(free: bool) -> tuple[mujoco.MjModel, mujoco.MjData, R.RobotHandle]:
    """The standalone robot at home with a 20 mm thick box centred between the pads."""
    model, data, _ = _standalone()
    tcp, rot = data.site(rn.TCP).xpos.copy(), data.site(rn.TCP).xmat.reshape(3, 3).copy()
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    spec = _standalone_spec()
    body = spec.worldbody.add_body(name="box", pos=(tcp - 0.02 * rot[:, 2]).tolist())
    body.quat = quat.tolist()
    if free:
        body.add_freejoint()
        body.gravcomp = 1.0  # held in place until the fingers close
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.01, 0.03, 0.015], mass=0.2)
    model = R.compile_spec(spec)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(rn.HOME).id)
    if free:
        data.qpos[-7:-4] = body.pos
        data.qpos[-4:] = quat
    mujoco.mj_forward(model, data)
    return model, data, R.RobotHandle(model, prefix="")


def test_gripper_closes_on_a_rigid_box_within_the_force_limit():
    model, data, robot = _with_box(free=False)
    limit = R.RobotConfig().grip_force
    robot.set_gripper_target(data, 0.0)
    peak = np.zeros(2)
    for _ in range(500):  # 1 s
        mujoco.mj_step(model, data)
        peak = np.maximum(peak, robot.finger_normal_forces(model, data))
    final = robot.finger_normal_forces(model, data)
    assert np.all(final > 0.95 * limit) and np.all(final < 1.01 * limit)
    assert np.all(peak < 1.05 * limit)  # no impact overshoot beyond the limit
    assert abs(data.actuator_force[robot.gripper_actuator]) <= limit + 1e-9
    assert robot.opening(data) == pytest.approx(0.020, abs=1e-3)  # stopped by the box
    assert all(w.number == 0 for w in data.warning)


def test_gripper_holds_a_free_box_against_gravity():
    model, data, robot = _with_box(free=True)
    box = model.body("box").id
    robot.set_gripper_target(data, 0.0)
    for _ in range(250):
        mujoco.mj_step(model, data)
    start = data.xpos[box].copy()
    model.body_gravcomp[box] = 0.0
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert np.linalg.norm(data.xpos[box] - start) < 2e-3


# -- scenes ------------------------------------------------------------------------------------
@pytest.mark.parametrize("scene", sorted(LAYOUTS))
def test_attach_robot_to_a_towel_scene(scene, iks):
    spec = build_spec(SceneConfig(scene=scene, num_towels=1))
    towels_only = spec.compile()
    R.attach_robot(spec, scene)
    model = R.compile_spec(spec)
    data = mujoco.MjData(model)
    robot = R.RobotHandle(model)
    robot_joints = [model.joint(j).name for j in range(model.njnt)]
    robot_joints = [n for n in robot_joints if n.startswith(rn.PREFIX)]
    assert len(robot_joints) == 6 + 2  # six arm joints and the two finger slides
    assert model.nq == towels_only.nq + 8 and model.nu == 7
    assert not np.isin(robot.bodies, model.flex_vertbodyid).any()
    robot.reset_home(model, data)
    assert robot.contacts(data) == []
    np.testing.assert_allclose(robot.tcp_pose(data)[0], iks[scene].forward(robot.home_q).position)
    for _ in range(20):
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)


def _reachable_box(scene: str) -> tuple[np.ndarray, np.ndarray]:
    """The ROI, for the table limited to |x| <= 0.35 m (its far corners are out of reach)."""
    roi = get_layout(scene).roi
    lo, hi = np.array(roi.lo), np.array(roi.hi)
    if scene == "table":
        lo[0], hi[0], hi[2] = -0.35, 0.35, 1.0
    return lo, hi


@pytest.mark.parametrize("scene", sorted(LAYOUTS))
def test_ik_reaches_random_top_down_poses_within_2mm_and_2deg(scene, iks):
    ik = iks[scene]
    rng = np.random.default_rng(42)
    lo, hi = _reachable_box(scene)
    for _ in range(12):
        target = R.top_down_pose(rng.uniform(lo, hi), rng.uniform(-math.pi / 2, math.pi / 2))
        result = ik.solve(target, symmetric=True)
        assert result.reachable, (target.position, result)
        reached = ik.forward(result.q)
        assert np.linalg.norm(reached.position - target.position) <= POS_TOL
        rot_err = R.rotation_error_deg(reached.rotation, target.rotation)
        flipped = R.rotation_error_deg(reached.rotation, target.flipped().rotation)
        assert min(rot_err, flipped) <= ROT_TOL_DEG
        assert reached.approach @ [0, 0, -1] > math.cos(math.radians(ROT_TOL_DEG))


def test_ik_reports_an_out_of_reach_pose_without_raising(iks):
    ik = iks["basket"]
    far = ik.solve(R.top_down_pose([2.0, 0.0, 0.2], 0.0))
    assert not far.reachable and far.reason == "out_of_workspace" and far.iterations == 0
    corner = iks["table"].solve(R.top_down_pose([0.55, 0.35, 0.76], 0.0), symmetric=True)
    assert not corner.reachable and corner.reason == "out_of_workspace"
    # Within the reach sphere but not top-down: straight above the base axis.
    above_base = iks["table"].solve(R.top_down_pose([0.0, -0.5, 1.3], 0.0), symmetric=True)
    assert not above_base.reachable and above_base.reason == "not_converged"
    assert above_base.iterations > 0 and above_base.pos_error > POS_TOL


def test_ik_solution_is_collision_free_in_the_middle_of_the_basket(iks):
    result = iks["basket"].solve(R.top_down_pose([0.0, 0.0, 0.02], 0.3), symmetric=True)
    assert result.reachable and result.collision_free


# -- poses and paths ----------------------------------------------------------------------------
def test_grasp_pose_follows_the_planner_convention():
    grasp = Grasp(
        position=np.array([0.1, -0.05, 0.2]),
        approach=np.array([0.0, 0.0, -1.0]),
        w=0.4,
        width=0.03,
        planner="test",
        camera_x=np.array([1.0, 0.0, 0.0]),
    )
    pose = R.grasp_pose(grasp.position, grasp.approach, grasp.closing_direction())
    np.testing.assert_allclose(pose.rotation, grasp.rotation_matrix(), atol=1e-12)
    above = R.pre_grasp(pose, height=0.10)
    np.testing.assert_allclose(above.position, grasp.position + [0, 0, 0.10])
    with pytest.raises(ConfigError):
        R.grasp_pose(grasp.position, [0, 0, -1], [0, 0, 1])  # closing along the approach


def test_solve_grasp_takes_a_planner_grasp_either_way_round(iks):
    ik = iks["basket"]
    result = ik.solve_grasp([0.1, -0.05, 0.1], [0, 0, -1], [math.cos(2.0), math.sin(2.0), 0])
    assert result.reachable
    closing = ik.forward(result.q).rotation[:, 0]
    assert abs(closing @ [math.cos(2.0), math.sin(2.0), 0]) > math.cos(math.radians(2.0))


def test_linear_descent_stays_on_the_segment(iks):
    ik = iks["basket"]
    grasp = R.top_down_pose([0.05, 0.02, 0.05], -0.7)
    start = ik.solve(R.pre_grasp(grasp), symmetric=True)
    assert start.reachable
    above = ik.forward(start.q)  # the flip chosen for the pre-grasp
    path = ik.linear_path(above, R.pre_grasp(above, -0.10), start.q, step=0.01)
    assert path.reachable and path.failed_at is None and len(path.q) == 11
    assert path.max_pos_error <= POS_TOL and path.max_rot_error_deg <= ROT_TOL_DEG
    assert np.abs(np.diff(path.q, axis=0)).max() < 0.1
    np.testing.assert_allclose(ik.forward(path.q[-1]).position, grasp.position, atol=POS_TOL)


def test_min_jerk_interpolation():
    q0, q1 = np.zeros(6), np.linspace(-1.0, 1.0, 6)
    traj = R.interpolate(q0, q1, duration=1.0, dt=0.01)
    assert traj.shape == (101, 6)
    np.testing.assert_allclose(traj[0], q0)
    np.testing.assert_allclose(traj[-1], q1)
    np.testing.assert_allclose(traj[50], 0.5 * q1, atol=1e-12)  # symmetric profile
    step = np.diff(traj, axis=0)
    assert np.all(step * np.sign(q1) >= -1e-15)  # monotone
    assert np.abs(step[0]).max() < 1e-4 and np.abs(step[-1]).max() < 1e-4  # starts, ends at rest
    with pytest.raises(ConfigError):
        R.interpolate(q0, q1, duration=0.0, dt=0.01)


def test_config_validation():
    with pytest.raises(ConfigError):
        R.RobotConfig(opening=0.2).validate()
    with pytest.raises(ConfigError):
        R.RobotConfig(grip_force=0.0).validate()
    cfg = dataclasses.replace(R.robot_config("basket"), grip_force=10.0)
    model = R.robot_only_model("basket", cfg, environment=False)
    assert model.actuator(rn.scoped(rn.GRIPPER_ACTUATOR)).forcerange[1] == 10.0


def test_finger_forces_ignore_cloth_contacts_away_from_the_fingers():
    """A flex side of a contact has geom -1; it must not be read as the last geom's body
    (a towel resting on the table once showed up as 8 N on the right finger)."""
    from towelsim.known_cases import lay_flat

    scene = build_scene(SceneConfig(scene="table", towel="square_towel", num_towels=1, robot=True))
    lay_flat(scene)
    m, d = scene.model, scene.data
    assert any(c.flex[0] >= 0 or c.flex[1] >= 0 for c in d.contact[: d.ncon])
    np.testing.assert_array_equal(scene.robot.finger_normal_forces(m, d), [0.0, 0.0])


def test_a_teleport_into_a_sleeping_towel_wakes_the_pile_and_forwards_again(monkeypatch):
    # MuJoCo 4.0.1 stopped a 20-towel basket run with "mj_nc: contact 42 involves sleeping
    # flex 0" in the forward pass after the gripper was teleported (Table 3 e01, try 29):
    # the pass is made again with every tree woken, the sleep flag restored after.
    import mujoco

    model = R.robot_only_model("table", R.robot_config("table"), environment=False)
    data = mujoco.MjData(model)
    model.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    calls = []
    real = mujoco.mj_forward

    def forward(m, d):
        calls.append(bool(m.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_SLEEP)))
        if len(calls) == 1:
            raise mujoco.FatalError("mj_nc: contact 42 involves sleeping flex 0")
        real(m, d)

    monkeypatch.setattr(mujoco, "mj_forward", forward)
    R.forward_after_teleport(model, data)
    assert calls == [True, False]  # the second pass ran with sleep off: everything woken
    assert model.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_SLEEP)  # restored

    def other(m, d):
        raise mujoco.FatalError("mj_stackAlloc: out of memory")

    monkeypatch.setattr(mujoco, "mj_forward", other)
    with pytest.raises(mujoco.FatalError, match="out of memory"):
        R.forward_after_teleport(model, data)


def test_the_arm_and_the_gripper_are_separate_assets_joined_at_the_flange():
    """``assets/ur5e`` holds the arm alone, ``assets/gripper`` the gripper; the robot is the
    gripper attached at the arm's flange, its names unprefixed, without MuJoCo's note."""
    import warnings

    from towelsim.assets import asset_path, gripper_stroke

    arm = mujoco.MjModel.from_xml_path(str(asset_path("ur5e", "ur5e.xml")))
    gripper = mujoco.MjModel.from_xml_path(str(asset_path("gripper", "gripper.xml")))
    assert (arm.nu, gripper.nu) == (6, 1) and arm.nq == 6 and gripper.nq == 2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = R.compile_spec(R.robot_spec())
    assert model.body(rn.GRIPPER).parentid[0] == model.body(rn.WRIST_3_LINK).id
    np.testing.assert_allclose(model.body(rn.GRIPPER).pos, model.site(rn.FLANGE).pos, atol=1e-12)
    act = model.actuator(rn.GRIPPER_ACTUATOR)
    assert act.ctrlrange[1] == gripper_stroke() == R.MAX_OPENING
    assert model.key(rn.HOME).qpos.size == model.nq == 8
