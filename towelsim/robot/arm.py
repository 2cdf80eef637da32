"""The UR5e with its parallel gripper: placing it in a scene, inverse kinematics, trajectories,
and reading and writing its state by name.

Frames. World: z up (see :mod:`towelsim.sim.layouts`). The tool centre point ``tcp`` sits midway
between the two pad tips; its **z axis is the approach direction** (out of the gripper, toward
the object: world ``-z`` for a top-down grasp) and its **x axis is the finger closing axis**;
``y = z × x``. This is the frame of :meth:`towelsim.planners.Grasp.rotation_matrix`, so a
planner's grasp is the TCP target as it is (:func:`grasp_pose`). The gripper is symmetric:
a rotation by pi about the TCP z axis is the same grasp (``RobotIK.solve(symmetric=True)``).

Placement (:data:`ROBOT_CONFIGS`): the base stands on a pedestal beside the workspace,
on the world ``-y`` side, turned so that the UR's zero pose (the arm stretched along the
base ``-x`` axis) points to world ``+y``:

* basket: base at (0, -0.55, 0.30), 0.34 m from the basket's near wall; the whole ROI
  (floor to rim) is reachable top-down, but not every pose there is collision-free: the
  gripper cannot go down beside a wall, and deep on the near side only the arm branch
  chosen at the grasp pose clears the near rim (``towelsim.robot.grasp.Picker._plan``;
  ``experiments/studies/basket_reach.py`` maps it).
* table: base at (0, -0.50, 0.90), beside the middle of the long edge, 15 cm above the
  table top. A UR5e (0.85 m reach) cannot cover the whole 1.2 m x 0.8 m top pointing down
  from any fixed base beside it (the far corners are 1.0 m away, and a base above the table
  leaves an unreachable cylinder of radius d4 = 0.133 m under it); |x| <= 0.35 m is
  reachable over the whole depth, so the table's ROI and drop region
  (:mod:`towelsim.sim.layouts`) are that 0.70 m x 0.60 m working area.

The IK runs on a **robot-only** model (the robot, its pedestal and, for collision checks, the
static scene; never the towels), compiled from the same MJCF with the same prefix, so its
joint names and the world frame are those of the towel scene.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import sys
import warnings
from collections.abc import Sequence
from importlib import resources

import mink
import mujoco
import numpy as np

from towelsim.assets import asset_path as scene_asset_path
from towelsim.assets import gripper_stroke
from towelsim.errors import ConfigError
from towelsim.robot import names as rn
from towelsim.sim.layouts import LAYOUTS, Layout, get_layout

# -- geometry of the model (must agree with assets/ur5e/ur5e.xml) ---------------------------
#: UR5e standard DH parameters (m).
DH_D1, DH_A2, DH_A3, DH_D4, DH_D5, DH_D6 = 0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996
#: Flange to TCP along the approach axis (m).
TOOL_LENGTH = 0.152
#: Pad length along the approach axis, upward from the TCP (m).
PAD_LENGTH = 0.040
#: Half the pads' width, across the closing axis and the approach (m).
PAD_HALF_WIDTH = 0.010
#: Largest opening between the pads (m): the gripper asset's stroke.
MAX_OPENING = gripper_stroke()
#: How far past closed the gripper servo may be commanded (m): commanded there, the
#: position servo (kp 5000 N/m) exerts its force limit whenever the fingers are blocked, at
#: their stop or on an object, as a force-controlled gripper does (``grip``).
OVERCLOSE = 0.005
#: IK start poses in the other two arm branches than ``home`` (top-down tool, "wrist
#: forward": the wrist beyond the TCP), tried when ``home``'s branch gives no collision-free
#: solution (deep in the basket, the forearm of ``home``'s branch meets the near wall).
BRANCH_SEEDS: tuple[tuple[float, ...], ...] = (
    (-1.5052, -1.6454, 1.7340, 1.4822, 1.5708, -4.6468),
    (-3.6971, -1.4962, -1.7340, 1.6594, -1.5708, -3.6971),
)
#: Upper bound of the distance from the shoulder (DH frame 1) to the wrist centre (frame 5).
WRIST_REACH = math.hypot(abs(DH_A2) + abs(DH_A3), DH_D4) + DH_D5


@dataclasses.dataclass(frozen=True)
class IKConfig:
    """Tolerances and iteration settings of :class:`RobotIK`.

    A pose counts as reached when the TCP is within ``pos_tol`` and ``rot_tol_deg`` of it;
    the solver iterates further, down to ``stop_pos``/``stop_rot_deg``, to leave margin.
    """

    pos_tol: float = 0.002
    rot_tol_deg: float = 2.0
    stop_pos: float = 1e-4
    stop_rot_deg: float = 0.05
    max_iterations: int = 100
    #: Levenberg-Marquardt damping of the frame task (scaled by the squared error).
    lm_damping: float = 1.0
    damping: float = 1e-6
    solver: str = "daqp"
    #: Cartesian paths: largest joint change between consecutive waypoints (rad).
    max_joint_step: float = 0.25

    def validate(self) -> None:
        if not (self.pos_tol > 0 and self.rot_tol_deg > 0 and self.max_iterations >= 1):
            raise ConfigError(f"IK tolerances and max_iterations must be positive, got {self}")


@dataclasses.dataclass(frozen=True)
class RobotConfig:
    """Where the robot stands in a scene and how its gripper is used.

    Attributes:
        base_pos: world position of the robot base (the bottom of the base, on the pedestal).
        base_yaw: rotation of the base about world z (rad); ``-pi/2`` turns the UR's zero
            pose (along base ``-x``) toward world ``+y``.
        pedestal_radius: radius of the cylindrical pedestal from the floor to ``base_pos``;
            0 for no pedestal.
        opening: pre-grasp opening between the pads (m); 30 mm in the paper (§3.2).
        grip_force: limit of the pinch force of each pad (N), the gripper actuator's
            force range.
        ik: IK tolerances.
        prefix: name prefix of every robot element in the scene.
    """

    base_pos: tuple[float, float, float] = (0.0, -0.55, 0.30)
    base_yaw: float = -math.pi / 2
    pedestal_radius: float = 0.08
    opening: float = 0.030
    grip_force: float = 20.0
    ik: IKConfig = dataclasses.field(default_factory=IKConfig)
    prefix: str = rn.PREFIX

    def validate(self) -> None:
        if not 0.0 <= self.opening <= MAX_OPENING:
            raise ConfigError(f"opening must be within 0..{MAX_OPENING} m, got {self.opening}")
        if not self.grip_force > 0.0:
            raise ConfigError(f"grip_force must be positive, got {self.grip_force}")
        if self.base_pos[2] < 0.0 or self.pedestal_radius < 0.0:
            raise ConfigError("base_pos z and pedestal_radius must be >= 0")
        self.ik.validate()

    @property
    def base_quat(self) -> np.ndarray:
        return np.array([math.cos(self.base_yaw / 2), 0.0, 0.0, math.sin(self.base_yaw / 2)])

    @property
    def shoulder(self) -> np.ndarray:
        """World position of the shoulder (DH frame 1 origin; fixed whatever the joints)."""
        return np.asarray(self.base_pos) + np.array([0.0, 0.0, DH_D1])


#: Default placement per scene (see the module docstring): the scene asset's
#: ``robot_mount`` site (``Layout.robot_mount``).
ROBOT_CONFIGS: dict[str, RobotConfig] = {
    name: RobotConfig(base_pos=layout.robot_mount) for name, layout in LAYOUTS.items()
}


def robot_config(scene: str | Layout) -> RobotConfig:
    """The default :class:`RobotConfig` of a scene (its asset's robot mount)."""
    layout = scene if isinstance(scene, Layout) else get_layout(scene)
    return ROBOT_CONFIGS.get(layout.name) or RobotConfig(base_pos=layout.robot_mount)


# -- building ---------------------------------------------------------------------------------
def asset_path(*parts: str):
    """Path of a file of the robot model in ``towelsim.assets``."""
    return scene_asset_path("ur5e", *parts)


#: the arm's and the gripper's asset folders, and the arm's site the gripper is attached to
ARM_ASSET, GRIPPER_ASSET, FLANGE_SITE = "ur5e", "gripper", "flange"


def robot_spec(cfg: RobotConfig | None = None) -> mujoco.MjSpec:
    """The arm (``assets/ur5e/ur5e.xml``) with the gripper (``assets/gripper/gripper.xml``)
    attached at its flange, the gripper's force limit and the stand-by opening from
    ``cfg``. The two are separate assets: another gripper is another folder with the same
    element names (``towelsim.robot.names``)."""
    cfg = cfg or RobotConfig()
    with resources.as_file(scene_asset_path(ARM_ASSET, "ur5e.xml")) as xml:
        spec = mujoco.MjSpec.from_file(str(xml))
    with resources.as_file(scene_asset_path(GRIPPER_ASSET, "gripper.xml")) as xml:
        gripper = mujoco.MjSpec.from_file(str(xml))
    key = spec.key(rn.HOME)
    arm_qpos, arm_ctrl = list(key.qpos), list(key.ctrl)
    with no_empty_prefix_warning():  # its names stay the robot's own (towelsim.robot.names)
        spec.attach(gripper, site=spec.site(FLANGE_SITE), prefix="")
    spec.actuator(rn.GRIPPER_ACTUATOR).forcerange = [-cfg.grip_force, cfg.grip_force]
    key = spec.key(rn.HOME)
    key.qpos = arm_qpos + [cfg.opening / 2, cfg.opening / 2]
    key.ctrl = arm_ctrl + [cfg.opening]
    key.act = [cfg.opening]
    return spec


_EMPTY_PREFIX = "Attaching a spec with an empty prefix"


@contextlib.contextmanager
def no_empty_prefix_warning():
    """Silence MuJoCo's note that a spec attached with an empty prefix may not save to XML
    (towelsim never saves the robot's model; its gripper keeps unprefixed names), and only
    that note: any other MuJoCo warning meanwhile is printed as MuJoCo prints it. Wrap the
    attach and the compile of a spec holding the robot in it (:func:`compile_spec`)."""
    previous = mujoco.get_mju_user_warning()

    def handler(message: str) -> None:
        if _EMPTY_PREFIX not in message:
            print(f"WARNING: {message}", file=sys.stderr)

    mujoco.set_mju_user_warning(handler)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", _EMPTY_PREFIX)
            yield
    finally:
        mujoco.set_mju_user_warning(previous)


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """``spec.compile()`` of a spec holding the robot, without the empty-prefix note."""
    with no_empty_prefix_warning():
        return spec.compile()


def attach_robot(spec: mujoco.MjSpec, layout: Layout | str, cfg: RobotConfig | None = None) -> None:
    """Add the pedestal, the arm and the gripper to a scene spec (names prefixed).

    The robot's bodies hang from a world frame at ``cfg.base_pos``; none of them touches a
    towel's bodies or joints. ``cfg`` defaults to the scene's :func:`robot_config`. After
    compiling, call :meth:`RobotHandle.reset_home` to put the arm in its stand-by pose (the
    model's default pose is the UR's zero pose, the arm stretched out).
    """
    layout = get_layout(layout) if isinstance(layout, str) else layout
    cfg = cfg or robot_config(layout)
    cfg.validate()
    if cfg.pedestal_radius > 0.0 and cfg.base_pos[2] > 0.0:
        _add_pedestal(spec, cfg)
    frame = spec.worldbody.add_frame(pos=list(cfg.base_pos), quat=list(cfg.base_quat))
    spec.attach(robot_spec(cfg), frame=frame, prefix=cfg.prefix)


def _add_pedestal(spec: mujoco.MjSpec, cfg: RobotConfig) -> None:
    half = 0.5 * cfg.base_pos[2]
    spec.worldbody.add_geom(
        name=rn.scoped(rn.PEDESTAL, cfg.prefix),
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[cfg.pedestal_radius, half, 0.0],
        pos=[cfg.base_pos[0], cfg.base_pos[1], half],
        rgba=[0.35, 0.35, 0.38, 1.0],
    )


def robot_only_model(
    layout: Layout | str, cfg: RobotConfig | None = None, environment: bool = True
) -> mujoco.MjModel:
    """The robot placed as in ``layout``'s scene, with the static scene if ``environment``
    (basket or table and floor; no towels, no camera)."""
    layout = get_layout(layout) if isinstance(layout, str) else layout
    if environment:
        with resources.as_file(scene_asset_path(layout.asset, "scene.xml")) as xml:
            spec = mujoco.MjSpec.from_file(str(xml))
    else:
        spec = mujoco.MjSpec()
    attach_robot(spec, layout, cfg)
    return compile_spec(spec)


# -- state in a scene -------------------------------------------------------------------------
class RobotHandle:
    """The robot's addresses in a compiled model (a towel scene or a robot-only model).

    Everything is looked up by name (with the prefix), so the towels' joints before or after
    the robot's in ``qpos`` do not matter.
    """

    def __init__(self, model: mujoco.MjModel, prefix: str = rn.PREFIX):
        self.model = model
        self.prefix = prefix
        arm = [self._id(mujoco.mjtObj.mjOBJ_JOINT, j) for j in rn.ARM_JOINTS]
        fingers = [self._id(mujoco.mjtObj.mjOBJ_JOINT, j) for j in rn.FINGER_JOINTS]
        self.arm_qpos = model.jnt_qposadr[arm].copy()
        self.arm_dof = model.jnt_dofadr[arm].copy()
        self.finger_qpos = model.jnt_qposadr[fingers].copy()
        self.finger_dof = model.jnt_dofadr[fingers].copy()
        self.arm_range = model.jnt_range[arm].copy()
        self.arm_actuators = np.array(
            [self._id(mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in rn.ARM_ACTUATORS]
        )
        self.gripper_actuator = self._id(mujoco.mjtObj.mjOBJ_ACTUATOR, rn.GRIPPER_ACTUATOR)
        self.gripper_act = int(model.actuator_actadr[self.gripper_actuator])
        self.opening_tendon = self._id(mujoco.mjtObj.mjOBJ_TENDON, rn.OPENING_TENDON)
        self.tcp_site = self._id(mujoco.mjtObj.mjOBJ_SITE, rn.TCP)
        self.pads = np.array([self._id(mujoco.mjtObj.mjOBJ_GEOM, p) for p in rn.PADS])
        #: the pads' contact dimension and friction in the model (condim 3: with friction)
        self.pad_condim = model.geom_condim[self.pads].copy()
        self.pad_friction = model.geom_friction[self.pads].copy()
        self.fingers = np.array(
            [self._id(mujoco.mjtObj.mjOBJ_BODY, b) for b in (rn.LEFT_FINGER, rn.RIGHT_FINGER)]
        )
        self.bodies = self._subtree(self._id(mujoco.mjtObj.mjOBJ_BODY, rn.BASE))
        self.geoms = np.flatnonzero(np.isin(model.geom_bodyid, self.bodies))
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, self.name(rn.HOME))
        self.home_key = int(key)

    def name(self, name: str) -> str:
        return rn.scoped(name, self.prefix)

    def _id(self, kind: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(self.model, kind, self.name(name))
        if i < 0:
            raise ConfigError(f"the model has no robot element {self.name(name)!r}")
        return int(i)

    def _subtree(self, root: int) -> np.ndarray:
        ids = [root]
        for b in range(root + 1, self.model.nbody):
            if self.model.body_parentid[b] in ids:
                ids.append(b)
        return np.array(ids)

    # -- reading ------------------------------------------------------------------------
    def arm_q(self, data: mujoco.MjData) -> np.ndarray:
        return data.qpos[self.arm_qpos].copy()

    def opening(self, data: mujoco.MjData) -> float:
        """Current opening between the pads (m): the tendon ``left + right``."""
        return float(data.ten_length[self.opening_tendon])

    def tcp_pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and rotation (3, 3) of the TCP (after a forward pass)."""
        return data.site_xpos[self.tcp_site].copy(), data.site_xmat[self.tcp_site].reshape(3, 3)

    @property
    def home_q(self) -> np.ndarray:
        """Arm joint angles of the ``home`` (stand-by) keyframe."""
        return self.model.key_qpos[self.home_key, self.arm_qpos].copy()

    # -- writing ------------------------------------------------------------------------
    def set_arm_target(self, data: mujoco.MjData, q: np.ndarray) -> None:
        """Position-servo targets of the six arm joints."""
        data.ctrl[self.arm_actuators] = np.asarray(q, dtype=float)

    def set_gripper_target(self, data: mujoco.MjData, opening: float) -> None:
        """Target opening between the pads (m); 0 closes with the force limit.

        The servo's set point follows the target through the actuator's 0.1 s filter, so the
        fingers move at about 0.1 m/s and a grasp builds its force without overshoot.
        """
        data.ctrl[self.gripper_actuator] = float(np.clip(opening, 0.0, MAX_OPENING))

    def grip(self, data: mujoco.MjData) -> None:
        """Close under force control: the servo is commanded :data:`OVERCLOSE` past closed,
        so once the fingers are blocked it presses with its force limit (20 N), as a real
        parallel gripper commanded shut stops on the part at its force setting (a Robotiq
        2F-85's grip). :meth:`set_gripper_target` with 0 instead stops pressing once the
        servo error is gone, i.e. about 3 N at the fingers' stop."""
        data.ctrl[self.gripper_actuator] = -OVERCLOSE

    def move_arm(self, model: mujoco.MjModel, data: mujoco.MjData, q: np.ndarray) -> None:
        """Teleport the arm to ``q`` at rest, servos holding it there (no cloth contact phases)."""
        data.qpos[self.arm_qpos] = q
        data.qvel[self.arm_dof] = 0.0
        self.set_arm_target(data, q)
        forward_after_teleport(model, data)

    def set_opening(self, model: mujoco.MjModel, data: mujoco.MjData, opening: float) -> None:
        """Teleport the fingers to an opening (m) at rest, the servo holding it."""
        opening = float(np.clip(opening, 0.0, MAX_OPENING))
        self._teleport_fingers(data, opening)
        forward_after_teleport(model, data)

    def reset_home(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Arm in its stand-by pose and gripper at the keyframe's opening, at rest."""
        self._teleport_fingers(data, float(model.key_ctrl[self.home_key, self.gripper_actuator]))
        self.move_arm(model, data, self.home_q)

    def _teleport_fingers(self, data: mujoco.MjData, opening: float) -> None:
        data.qpos[self.finger_qpos] = 0.5 * opening
        data.qvel[self.finger_dof] = 0.0
        self.set_gripper_target(data, opening)
        data.act[self.gripper_act] = data.ctrl[self.gripper_actuator]

    def set_pad_friction(self, model: mujoco.MjModel, mu: float | None) -> None:
        """The pads' sliding friction: ``mu`` (0: frictionless contacts), or the model's
        own (``None``)."""
        model.geom_condim[self.pads] = self.pad_condim
        model.geom_friction[self.pads] = self.pad_friction
        if mu is not None:
            model.geom_friction[self.pads, 0] = mu
            if mu <= 0.0:
                model.geom_condim[self.pads] = 1

    # -- contacts -----------------------------------------------------------------------
    def contacts(self, data: mujoco.MjData) -> list[tuple[int, int]]:
        """(robot geom, other geom) of every active contact of the robot (-1: a flex)."""
        pairs = []
        mine = set(self.geoms.tolist())
        for c in data.contact[: data.ncon]:
            g1, g2 = int(c.geom[0]), int(c.geom[1])
            if g1 in mine and g2 not in mine:
                pairs.append((g1, g2))
            elif g2 in mine and g1 not in mine:
                pairs.append((g2, g1))
        return pairs

    def finger_normal_forces(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """Total contact normal force (N) on the left and the right finger (pad included)."""
        forces = np.zeros(2)
        wrench = np.zeros(6)
        for i in range(data.ncon):
            geoms = data.contact[i].geom
            # a flex side of a contact has geom -1: not a body (indexing would wrap around)
            bodies = [int(model.geom_bodyid[g]) for g in geoms if g >= 0]
            for k, finger in enumerate(self.fingers):
                if finger in bodies:
                    mujoco.mj_contactForce(model, data, i, wrench)
                    forces[k] += wrench[0]
        return forces


# -- poses -------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class TcpPose:
    """A TCP target: world position (3,) and rotation (3, 3) whose columns are the TCP axes
    (x = closing axis, y = z × x, z = approach)."""

    position: np.ndarray
    rotation: np.ndarray

    def se3(self) -> mink.SE3:
        return mink.SE3.from_rotation_and_translation(
            mink.SO3.from_matrix(self.rotation), self.position
        )

    def flipped(self) -> TcpPose:
        """The same grasp with the fingers swapped (pi about the approach axis)."""
        return TcpPose(self.position, self.rotation @ np.diag([-1.0, -1.0, 1.0]))

    @property
    def approach(self) -> np.ndarray:
        return self.rotation[:, 2].copy()


def forward_after_teleport(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """``mj_forward`` after the robot was teleported, waking the pile if it must.

    After the gripper was teleported home above a sleeping 20-towel basket pile, MuJoCo
    4.0.1's ``mj_forward`` stopped once with ``mj_nc: contact 42 involves sleeping flex 0``
    (Table 3 e01, try 29; which contact it was is not known). Then every sleeping tree is
    woken (sleep disabled for one forward pass, which MuJoCo documents as waking them) and
    the pass is made again; the pile may fall asleep again once it is still. Where the
    error does not arise, nothing changes.
    """
    try:
        mujoco.mj_forward(model, data)
    except mujoco.FatalError as err:
        if "sleeping" not in str(err):
            raise
        flags = model.opt.enableflags
        model.opt.enableflags = flags & ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        try:
            mujoco.mj_forward(model, data)
        finally:
            model.opt.enableflags = flags


def grasp_pose(
    position: Sequence[float], approach: Sequence[float], closing: Sequence[float]
) -> TcpPose:
    """The TCP target of a grasp: at ``position``, moving along ``approach``, the fingers
    closing along ``closing`` (projected perpendicular to ``approach``).

    Raises:
        ConfigError: non-finite input, or ``closing`` parallel to ``approach``.
    """
    p = _vector(position, "position")
    z = _unit(_vector(approach, "approach"), "approach")
    c = _vector(closing, "closing")
    x = c - np.dot(c, z) * z
    x = _unit(x, "closing (perpendicular to approach)")
    return TcpPose(p, np.stack([x, np.cross(z, x), z], axis=1))


def top_down_pose(position: Sequence[float], w: float) -> TcpPose:
    """A top-down grasp (approach = world -z) closing along ``(cos w, sin w, 0)``."""
    return grasp_pose(position, (0.0, 0.0, -1.0), (math.cos(w), math.sin(w), 0.0))


def pre_grasp(pose: TcpPose, height: float = 0.10) -> TcpPose:
    """The pose ``height`` back along the approach axis (straight above a top-down grasp)."""
    return TcpPose(pose.position - height * pose.approach, pose.rotation)


def _vector(v: Sequence[float], name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} must be 3 finite numbers, got {v!r}")
    return a


def _unit(v: np.ndarray, name: str) -> np.ndarray:
    n = float(np.linalg.norm(v))
    if n < 1e-9:
        raise ConfigError(f"{name} must not be zero")
    return v / n


def rotation_error_deg(r: np.ndarray, target: np.ndarray) -> float:
    """Angle (degrees) of the rotation between two rotation matrices."""
    cos = 0.5 * (np.trace(r.T @ target) - 1.0)
    return math.degrees(math.acos(min(1.0, max(-1.0, cos))))


# -- inverse kinematics -------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class IKResult:
    """The outcome of an IK query; never an exception for an unreachable pose.

    Attributes:
        q: (6,) arm joint angles, the best found (also when unreachable).
        pos_error: TCP position error at ``q`` (m).
        rot_error_deg: TCP orientation error at ``q`` (degrees).
        reachable: within the tolerances (2 mm, 2 degrees by default).
        iterations: IK iterations spent, over all starts.
        reason: ``""`` when reachable, else ``"out_of_workspace"`` (no iteration: the wrist
            centre is beyond the arm's reach) or ``"not_converged"``.
        collisions: (robot body, scene geom) names in contact at ``q`` in the
            robot-only model with the static scene (empty when none or not checked).
    """

    q: np.ndarray
    pos_error: float
    rot_error_deg: float
    reachable: bool
    iterations: int
    reason: str = ""
    collisions: tuple[tuple[str, str], ...] = ()

    @property
    def collision_free(self) -> bool:
        return not self.collisions


class RobotIK:
    """mink IK of the TCP on a robot-only model placed as in a scene.

    Args:
        layout: the scene (name or :class:`Layout`) whose placement and static geometry to use.
        cfg: placement and tolerances; the scene's :func:`robot_config` by default.
        environment: include the static scene to report collisions of solutions.
    """

    def __init__(
        self, layout: Layout | str, cfg: RobotConfig | None = None, environment: bool = True
    ):
        self.layout = get_layout(layout) if isinstance(layout, str) else layout
        self.cfg = cfg or robot_config(self.layout)
        self.cfg.validate()
        self.model = robot_only_model(self.layout, self.cfg, environment)
        self.data = mujoco.MjData(self.model)
        self.robot = RobotHandle(self.model, self.cfg.prefix)
        self.configuration = mink.Configuration(self.model)
        self.task = mink.FrameTask(
            self.robot.name(rn.TCP),
            "site",
            position_cost=1.0,
            orientation_cost=1.0,
            lm_damping=self.cfg.ik.lm_damping,
        )
        self.limits = [mink.ConfigurationLimit(self.model)]
        self._q_full = self.model.key_qpos[self.robot.home_key].copy()

    @property
    def home_q(self) -> np.ndarray:
        return self.robot.home_q

    # -- forward --------------------------------------------------------------------------
    def forward(self, q: np.ndarray) -> TcpPose:
        """TCP pose at arm angles ``q``."""
        self._set(q)
        p, r = self.robot.tcp_pose(self.data)
        return TcpPose(p, r.copy())

    def _set(self, q: np.ndarray) -> None:
        self.data.qpos[:] = self._q_full
        self.data.qpos[self.robot.arm_qpos] = q
        mujoco.mj_kinematics(self.model, self.data)

    def collisions(self, q: np.ndarray) -> tuple[tuple[str, str], ...]:
        """(robot body, scene geom) names in contact at ``q``, each pair once."""
        self._set(q)
        mujoco.mj_fwdPosition(self.model, self.data)
        m = self.model
        pairs = {
            (m.body(m.geom_bodyid[a]).name, m.geom(b).name or f"geom{b}")
            for a, b in self.robot.contacts(self.data)
        }
        return tuple(sorted(pairs))

    def in_workspace(self, pose: TcpPose) -> bool:
        """Necessary condition: the wrist centre is within the arm's reach of the shoulder."""
        flange = pose.position - TOOL_LENGTH * pose.approach
        wrist = flange - DH_D6 * pose.approach
        return float(np.linalg.norm(wrist - self.cfg.shoulder)) <= WRIST_REACH

    # -- inverse --------------------------------------------------------------------------
    def solve(
        self,
        target: TcpPose,
        q_init: np.ndarray | None = None,
        symmetric: bool = False,
    ) -> IKResult:
        """Arm angles putting the TCP at ``target``.

        Starts from ``q_init`` (default: home), then, if that does not converge, from the home
        pose turned toward the target. With ``symmetric``, the flipped grasp (fingers swapped)
        is solved too and the reachable, collision-free solution nearest ``q_init`` is kept.
        """
        _check_rotation(target.rotation)
        q0 = self.home_q if q_init is None else np.asarray(q_init, dtype=float)
        targets = [target, target.flipped()] if symmetric else [target]
        results = [self._solve_one(t, q0) for t in targets]
        return min(results, key=lambda r: _rank(r, q0))

    def solve_grasp(
        self,
        position: Sequence[float],
        approach: Sequence[float],
        closing: Sequence[float],
        q_init: np.ndarray | None = None,
    ) -> IKResult:
        """:meth:`solve` for a grasp given as position, approach and closing direction (e.g. a
        planner's ``Grasp`` in the world: ``position, approach, closing_direction()``), either
        finger on either side."""
        return self.solve(grasp_pose(position, approach, closing), q_init, symmetric=True)

    def _solve_one(self, target: TcpPose, q0: np.ndarray, restarts: bool = True) -> IKResult:
        if not self.in_workspace(target):
            return self._result(target, q0, 0, "out_of_workspace")
        iterations = 0
        best: IKResult | None = None
        for start in self._starts(target, q0) if restarts else [q0]:
            q, n = self._iterate(target, start)
            iterations += n
            result = self._result(target, q, iterations)
            if best is None or _rank(result, q0) < _rank(best, q0):
                best = result
            if result.reachable and result.collision_free:
                break
        assert best is not None
        return dataclasses.replace(best, iterations=iterations)

    def _starts(self, target: TcpPose, q0: np.ndarray) -> list[np.ndarray]:
        """``q0``, then each branch seed with its base turned toward the target."""
        starts = [q0]
        for seed in (self.home_q, *BRANCH_SEEDS):
            toward = np.array(seed, dtype=float)
            turn = self._pan_toward(target.position) - self._pan_toward(
                self.forward(toward).position
            )
            toward[0] += math.remainder(turn, 2.0 * math.pi)
            starts.append(toward)
        return starts

    def _pan_toward(self, point: np.ndarray) -> float:
        d = point - np.asarray(self.cfg.base_pos)
        return math.atan2(d[1], d[0])

    def _iterate(self, target: TcpPose, q: np.ndarray) -> tuple[np.ndarray, int]:
        ik = self.cfg.ik
        q_full = self._q_full.copy()
        q_full[self.robot.arm_qpos] = np.clip(q, *self.robot.arm_range.T)
        self.configuration.update(q_full)
        self.task.set_target(target.se3())
        n = 0
        while n < ik.max_iterations:
            n += 1
            try:
                v = mink.solve_ik(
                    self.configuration,
                    [self.task],
                    dt=1.0,
                    solver=ik.solver,
                    damping=ik.damping,
                    limits=self.limits,
                )
            except mink.NoSolutionFound:
                break
            self.configuration.integrate_inplace(v, 1.0)
            pos_err, rot_err = self._errors(target, self.configuration.q)
            if pos_err <= ik.stop_pos and rot_err <= ik.stop_rot_deg:
                break
        return self.configuration.q[self.robot.arm_qpos].copy(), n

    def _errors(self, target: TcpPose, q_full: np.ndarray) -> tuple[float, float]:
        pose = self.forward(q_full[self.robot.arm_qpos])
        return (
            float(np.linalg.norm(pose.position - target.position)),
            rotation_error_deg(pose.rotation, target.rotation),
        )

    def _result(self, target: TcpPose, q: np.ndarray, n: int, reason: str = "") -> IKResult:
        full = self._q_full.copy()
        full[self.robot.arm_qpos] = q
        pos_err, rot_err = self._errors(target, full)
        ok = not reason and pos_err <= self.cfg.ik.pos_tol and rot_err <= self.cfg.ik.rot_tol_deg
        return IKResult(
            q=np.asarray(q, dtype=float).copy(),
            pos_error=pos_err,
            rot_error_deg=rot_err,
            reachable=ok,
            iterations=n,
            reason="" if ok else (reason or "not_converged"),
            collisions=self.collisions(q) if ok else (),
        )

    # -- paths ----------------------------------------------------------------------------
    def linear_path(
        self, start: TcpPose, end: TcpPose, q_init: np.ndarray, step: float = 0.005
    ) -> CartesianPath:
        """IK along the straight segment ``start -> end`` (rotation slerped), one solution
        every ``step`` metres, each warm-started from the previous one.

        The path is reachable when every waypoint is and no joint moves more than
        ``max_joint_step`` between waypoints (no branch flip). Only the first waypoint may
        restart from other arm branches; the others stay on the branch of their predecessor.
        """
        n = max(1, math.ceil(np.linalg.norm(end.position - start.position) / step - 1e-9))
        qs, worst_pos, worst_rot, hits = [], 0.0, 0.0, set()
        q = np.asarray(q_init, dtype=float)
        for k, pose in enumerate(_segment(start, end, n)):
            result = self._solve_one(pose, q, restarts=k == 0)
            jump = float(np.max(np.abs(result.q - q))) if k else 0.0
            worst_pos = max(worst_pos, result.pos_error)
            worst_rot = max(worst_rot, result.rot_error_deg)
            if not result.reachable or jump > self.cfg.ik.max_joint_step:
                q_path = np.array(qs).reshape(-1, 6)
                return CartesianPath(q_path, False, k, worst_pos, worst_rot, tuple(sorted(hits)))
            hits.update(result.collisions)
            q = result.q
            qs.append(q)
        return CartesianPath(np.array(qs), True, None, worst_pos, worst_rot, tuple(sorted(hits)))


def _rank(result: IKResult, q0: np.ndarray) -> tuple:
    """Sort key: reachable first, then collision-free, then small error, then near ``q0``."""
    return (
        not result.reachable,
        not result.collision_free,
        0.0 if result.reachable else result.pos_error + 0.001 * result.rot_error_deg,
        float(np.linalg.norm(result.q - q0)),
    )


def _check_rotation(r: np.ndarray) -> None:
    r = np.asarray(r, dtype=float)
    if r.shape != (3, 3) or not np.all(np.isfinite(r)):
        raise ConfigError(f"target rotation must be a finite 3x3 matrix, got shape {r.shape}")
    if not np.allclose(r.T @ r, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
        raise ConfigError("target rotation must be orthonormal with det +1")


def _segment(start: TcpPose, end: TcpPose, n: int) -> list[TcpPose]:
    r0 = mink.SO3.from_matrix(start.rotation)
    delta = (r0.inverse() @ mink.SO3.from_matrix(end.rotation)).log()
    poses = []
    for k in range(n + 1):
        s = k / n
        rot = (r0 @ mink.SO3.exp(s * delta)).as_matrix()
        poses.append(TcpPose((1 - s) * start.position + s * end.position, rot))
    return poses


@dataclasses.dataclass(frozen=True)
class CartesianPath:
    """Joint waypoints of a straight TCP segment.

    Attributes:
        q: (n, 6) arm angles of the waypoints reached (all of them when ``reachable``).
        reachable: every waypoint reached, without a branch flip.
        failed_at: index of the first waypoint that failed, else None.
        max_pos_error: worst TCP position error over the waypoints tried (m).
        max_rot_error_deg: worst orientation error over the waypoints tried (degrees).
        collisions: (robot body, scene geom) pairs in contact at any waypoint reached, in
            the robot-only model with the static scene.
    """

    q: np.ndarray
    reachable: bool
    failed_at: int | None
    max_pos_error: float
    max_rot_error_deg: float
    collisions: tuple[tuple[str, str], ...] = ()


# -- joint-space trajectories ---------------------------------------------------------------
def min_jerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk time scaling ``10 s^3 - 15 s^4 + 6 s^5`` of ``s`` in [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def interpolate(q0: np.ndarray, q1: np.ndarray, duration: float, dt: float) -> np.ndarray:
    """Minimum-jerk joint trajectory from ``q0`` to ``q1``: ``(n + 1, dof)`` samples at
    ``t = k * duration / n``, ``n = ceil(duration / dt)``; the first row is ``q0``, the last
    ``q1``; velocity and acceleration are zero at both ends.
    """
    if duration <= 0.0 or dt <= 0.0:
        raise ConfigError(f"duration and dt must be positive, got {duration}, {dt}")
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    n = max(1, math.ceil(duration / dt - 1e-9))
    s = min_jerk(np.arange(n + 1) / n)[:, None]
    return q0 + s * (q1 - q0)
