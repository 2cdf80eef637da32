"""Executing a planner's grasp with the simulated UR5e, and scoring it (GN).

The phases follow the paper's Figure 1e–j:

1. **pre-grasp** (1e): IK to a pose ``pre_grasp_height`` above the grasp along the approach
   axis, the gripper opened to the grasp's width (30 mm by default). Nothing touches cloth
   here, so the arm is moved *kinematically* (teleported, at rest) — unless it would touch
   a towel, in which case the try is classified ``unreachable``. The arm branch is chosen
   at the pre-grasp; if the descent on it would touch the scene, it is chosen at the grasp
   pose and the path planned upward instead (:meth:`Picker._plan`).
2. **descend** (1f): straight line to the grasp pose, ``depth`` below the planner's grasp
   point so the pads straddle the wrinkle; simulated (with ``approach_clearance`` set, only
   from a few centimetres above the cloth: the stretch through free air is kinematic).
3. **close** (1g): the gripper closes under its force limit; simulated.
4. **lift** (1h): straight up by ``lift_height``; simulated (with ``empty_lift_window`` set,
   it ends early, GN = 0, once nothing has been held for that long: no cloth touches the
   gripper and, under the pinch model, no towel is bound to the pads).
5. **carry** (1i): what is held is carried to the scene's ``carry_point`` (beside the
   support, out of the pile's footprint: the paper's other basket), simulated, along a
   minimum-jerk joint path; skipped with ``GNConfig(carry=False)``.
6. **hold**: ``GNConfig.hold_time`` seconds still; then GN is read (``towelsim.robot.outcome``).
7. **put away and stand by** (1j): counted towels are taken out of the scene (parked),
   the gripper opens and the arm returns home kinematically; the remaining pile re-settles.

How cloth is held is the *grasp model* (``PickConfig.grasp_model``):

* ``pinch`` (the default, :mod:`towelsim.robot.pinch`): cloth caught between the pads when they
  have closed is bound to them and slips out when its load exceeds Coulomb's limit with the
  grip force measured at that moment.
* ``contact``: MuJoCo's soft contact friction alone, no binding. Mass-scaled soft contacts
  carry only 1–2 N of the 20 N grip across a fold, so towels mostly slide out in the lift
  (``experiments/studies/grasp_lab.md``); kept for study.

Every phase in which the gripper can touch cloth is simulated by MuJoCo.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from towelsim.errors import ConfigError, SimulationUnstableError
from towelsim.robot.arm import (
    MAX_OPENING,
    RobotIK,
    TcpPose,
    grasp_pose,
    interpolate,
    pre_grasp,
)
from towelsim.robot.outcome import Failure, GNConfig, carried_towels, footprint, lifted_towels
from towelsim.robot.pinch import Pinch, PinchConfig, add_binding_pool
from towelsim.sim.multires import FinePatch, RefineConfig
from towelsim.sim.scene import TowelScene

#: The grasp models, by name (``PickConfig.grasp_model``, ``--grasp-model``).
GRASP_MODELS: tuple[str, ...] = ("pinch", "contact")
DEFAULT_GRASP_MODEL = "pinch"


@dataclasses.dataclass(frozen=True)
class PickConfig:
    """How a grasp is executed (metres, seconds).

    Attributes:
        pre_grasp_height: distance of the pre-grasp pose above the grasp, along the approach.
        depth: the TCP (pad tips) goes this far past the planner's grasp point ...
        support_clearance: ... but stays this far above the basket floor or table top.
        descend_speed, lift_speed: TCP speeds of the straight segments.
        close_time: simulated time given to the gripper to close.
        lift_height: how far the TCP rises after closing.
        gn: when and how GN is decided.
        resettle: let the pile settle again after the try.
        approach_clearance: if set, the descent is *kinematic* (the arm teleported from
            waypoint to waypoint, no simulated time) for as long as every cloth vertex near
            the approach axis (within ``footprint_radius``) is more than this far ahead of
            the TCP; only the rest of the descent is simulated. Nothing touches cloth in
            the skipped stretch; what is lost is the settled pile's simulated time
            meanwhile (its contact chatter). ``None`` simulates the whole descent (the
            reference).
        footprint_radius: radius (m) around the approach axis that the gripper sweeps
            (the 130 mm palm and the fingers fit inside 0.10 m).
        empty_lift_window: if set, the lift ends, with GN = 0, once no robot geom has
            touched cloth for this long (s): nothing can come up any more. ``None`` always
            lifts and holds to the end (the reference).
        freeze_depth: if set, towels lying entirely more than this far (m) below the grasp
            point are *frozen* for the try (:meth:`TowelScene.freeze`: they support and rub
            on the towels above but do not move, and their contacts with each other and the
            container are skipped); they thaw before the pile re-settles. ``None`` simulates
            every towel (the reference).
        freeze_min_share: ... but only if at least this share of the pile's towels would be
            frozen: a frozen towel's neighbours keep CG from converging (it then runs all its
            iterations), so freezing a few towels costs more than it saves (BENCHMARKS.md).
        grasp_model: how cloth between the pads is held: ``"pinch"`` (the default) or
            ``"contact"`` (see the module docstring).
        pinch: parameters of the pinch model.
        resettle_frozen: keep the frozen towels frozen through the re-settle too, and thaw
            them once the pile above is at rest. They were pinned at rest through the try,
            so only the towels above have anything to settle; ``False`` (the default, and
            ``fast``'s) thaws them first and re-settles the whole pile awake. Measured on a
            20-towel pile, the pinned re-settle took 3.4x longer and left another pile
            (BENCHMARKS.md, ``experiments/studies/resettle_study.py``): kept for such studies.
        refine: if set, *multi-resolution cloth* (:mod:`towelsim.sim.multires`): from the
            pre-grasp pose until the lift has ended, the towels with cloth near the grasp
            are re-meshed with grasp-scale triangles there (``RefineConfig``), and the rest
            of the try runs on the pile's own mesh. ``None``: the pile's mesh throughout.
    """

    pre_grasp_height: float = 0.10
    depth: float = 0.010
    support_clearance: float = 0.003
    descend_speed: float = 0.05
    lift_speed: float = 0.20
    close_time: float = 0.5
    lift_height: float = 0.40
    gn: GNConfig = dataclasses.field(default_factory=GNConfig)
    resettle: bool = True
    approach_clearance: float | None = None
    footprint_radius: float = 0.10
    empty_lift_window: float | None = None
    freeze_depth: float | None = None
    freeze_min_share: float = 0.5
    resettle_frozen: bool = False
    grasp_model: str = DEFAULT_GRASP_MODEL
    pinch: PinchConfig = dataclasses.field(default_factory=PinchConfig)
    refine: RefineConfig | None = None

    def validate(self) -> None:
        if self.grasp_model not in GRASP_MODELS:
            raise ConfigError(
                f"unknown grasp model {self.grasp_model!r}; choose from {list(GRASP_MODELS)}"
            )
        self.pinch.validate()
        if self.refine is not None:
            self.refine.validate()
            if self.freeze_depth is not None and self.freeze_depth <= self.refine.depth:
                raise ConfigError(
                    f"freeze_depth ({self.freeze_depth} m) must exceed the refinement's depth "
                    f"({self.refine.depth} m): a refined towel cannot be frozen"
                )


@dataclasses.dataclass
class PickResult:
    """What happened in one try."""

    gn: int
    lifted: list[int]
    failure: Failure
    pinched_after_close: bool = False
    phase_wall_s: dict[str, float] = dataclasses.field(default_factory=dict)
    sim_time_s: float = 0.0
    detail: str = ""
    #: towels bound to the pads after the close (pinch model)
    captured: list[int] = dataclasses.field(default_factory=list)
    #: towels still bound when GN was read (pinch model)
    held: list[int] = dataclasses.field(default_factory=list)
    #: towels moved more than ``GNConfig.drag_distance`` but not counted
    dragged: list[int] = dataclasses.field(default_factory=list)
    #: bindings let go by Coulomb's limit: time, towel, load and capacity (pinch model)
    releases: list[dict] = dataclasses.field(default_factory=list)
    #: the multi-resolution patch of the try (``PickConfig.refine``): towels refined,
    #: vertices added, the fallback's reason if it ran coarse; empty if not refined
    refinement: dict = dataclasses.field(default_factory=dict)
    #: towels frozen for the try (``PickConfig.freeze_depth``)
    frozen: list[int] = dataclasses.field(default_factory=list)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["failure"] = self.failure.value
        return d


def tcp_target(position, approach, cfg: PickConfig, support_height: float) -> np.ndarray:
    """Where the pad tips go for a grasp at ``position``: ``cfg.depth`` past it along
    ``approach``, but stopping ``cfg.support_clearance`` above the support."""
    a = _unit(approach)
    p = np.asarray(position, dtype=float)
    floor = support_height + cfg.support_clearance
    depth = cfg.depth
    if a[2] < 0:  # moving down: stop the pad tips ``support_clearance`` above the support
        depth = min(depth, max(0.0, (p[2] - floor) / -a[2]))
    return p + depth * a


class Picker:
    """Runs grasps in a :class:`~towelsim.sim.scene.TowelScene` built with ``robot=True``."""

    def __init__(self, scene: TowelScene, cfg: PickConfig | None = None):
        if scene.robot is None:
            raise ValueError("the scene has no robot: build it with SceneConfig(robot=True)")
        self.scene = scene
        self.cfg = cfg or PickConfig()
        self.cfg.validate()
        self.robot = scene.robot
        self.ik = RobotIK(scene.layout, scene.robot_config)
        self.pinch = Pinch(scene, self.cfg.pinch) if self.cfg.grasp_model == "pinch" else None
        if self.pinch is None:
            self.robot.set_pad_friction(scene.model, None)
        #: called with the phase name as the simulation advances (e.g. a video recorder)
        self.observer: Callable[[str], None] | None = None
        self._phase = ""
        self.patch = None
        if self.cfg.refine is not None:
            self.patch = FinePatch(scene, self.cfg.refine, extend_spec=self._binding_pool)

    # -- the try ---------------------------------------------------------------------------
    def pick(self, position, approach, closing, width: float = 0.030) -> PickResult:
        """Execute a grasp at ``position`` (world) along ``approach``, fingers closing along
        ``closing``, opened to ``width`` before the descent; returns the scored result."""
        walls: dict[str, float] = {}
        t_sim = self.scene.data.time
        snapshot = self.scene.snapshot()
        target = grasp_pose(self._tcp_target(position, approach), approach, closing)
        plan, why = self._plan(target)
        if plan is None:
            return PickResult(0, [], Failure.UNREACHABLE, detail=why)
        before = {i: self.scene.vertices(i) for i in self.scene.in_pile}
        if self.pinch is not None:
            self.pinch.engage_pads()
        if self.cfg.freeze_depth is not None:
            self._freeze_below(float(np.asarray(position)[2]) - self.cfg.freeze_depth)
        frozen = list(self.scene.frozen)
        try:
            self._timed(walls, "pre_grasp", self._to_pre_grasp, plan["pre"], width)
            if self._touches_cloth():
                self._stand_by()
                self.scene.unfreeze()
                return PickResult(0, [], Failure.UNREACHABLE, detail="pre-grasp pose in the pile")
            refinement = {}
            if self.patch is not None:
                refinement = self._timed(walls, "refine", self._refine, position, approach)
            self._timed(walls, "descend", self._descend, plan["descend"])
            self._timed(walls, "close", self._close)
            captured = self.pinch.capture() if self.pinch is not None else []
            pinched = bool(captured) if self.pinch is not None else self._pinched()
            empty_lift = self._timed(walls, "lift", self._lift, plan["lift"])
            if self.patch is not None and self.patch.active:
                self._timed(walls, "coarsen", self._coarsen)
            lifted, dragged, note = [], [], ""
            if not empty_lift:
                note = self._carry_out(walls, plan["lift"][-1])
                self._timed(walls, "hold", self._run, self.cfg.gn.hold_time)
                lifted, dragged = self._counted(before, carried=not note)
            held = self.pinch.held if self.pinch is not None else []
            if not self.cfg.resettle_frozen:
                self.scene.unfreeze()
            self._timed(walls, "carry", self._put_away, lifted)
            if self.cfg.resettle:
                self._timed(walls, "resettle", self.scene.settle)
            if self.scene.frozen:  # still frozen: resettle_frozen
                self.scene.unfreeze()
        except SimulationUnstableError as err:
            # Reported and counted, never hidden: the scene goes back to its state before
            # the try, so the next try starts from a sound pile.
            if self.patch is not None and self.patch.active:
                self.patch.abandon()
                if self.pinch is not None:
                    self.pinch.bound = {}
                    self.pinch.refresh()
            self._release()
            self.scene.unfreeze()
            self.scene.restore(snapshot)
            return PickResult(0, [], Failure.UNSTABLE, phase_wall_s=walls, detail=str(err))
        failure = _classify(len(lifted), pinched)
        detail = note
        if empty_lift:
            detail = f"lift ended early: nothing held for {self.cfg.empty_lift_window} s"
        releases = [r.to_dict() for r in self.pinch.releases] if self.pinch is not None else []
        return PickResult(
            len(lifted),
            lifted,
            failure,
            pinched,
            walls,
            self.scene.data.time - t_sim,
            detail,
            captured=captured,
            held=held,
            dragged=dragged,
            releases=releases,
            refinement=refinement,
            frozen=frozen,
        )

    # -- multi-resolution cloth ---------------------------------------------------------------
    def _binding_pool(self, spec, bodies: list[str]) -> None:
        """The pinch's bindings for a fine patch's vertex bodies."""
        if self.pinch is not None:
            m = self.scene.model
            fingers = tuple(m.body(int(b)).name for b in self.robot.fingers)
            add_binding_pool(spec, fingers, bodies)

    def _refine(self, position, approach) -> dict:
        record = self.patch.begin(position, approach)
        if self.patch.active and self.pinch is not None:
            self.pinch.refresh()
        return record

    def _coarsen(self) -> None:
        """Back to the pile's mesh; what the pads hold on fine cloth is moved to the coarse
        vertices it was interpolated from, with the same Σμ."""
        moved = {}
        if self.pinch is not None:
            refined = {r.towel for r in self.patch.refined}
            for towel in [t for t in self.pinch.bound if t in refined]:
                pairs = self.pinch.bound_vertices(towel)
                mu = self.pinch.bound[towel][1]
                coarse = []
                for side, v in pairs:  # each coarse vertex bound once, to the first side
                    for c in self.patch.coarse_vertices(towel, [v]):
                        if all(k != c for _, k in coarse):
                            coarse.append((side, int(c)))
                moved[towel] = (coarse, mu)
                del self.pinch.bound[towel]
        self.patch.end()
        if self.pinch is not None:
            self.pinch.refresh()
            for towel, (pairs, mu) in moved.items():
                self.pinch.bind_vertices(towel, pairs, mu)

    def _freeze_below(self, z: float) -> None:
        pile = self.scene.in_pile
        deep = [i for i in pile if self.scene.vertices(i)[:, 2].max() < z]
        if deep and len(deep) >= self.cfg.freeze_min_share * len(pile):
            self.scene.freeze(deep)

    # -- planning ----------------------------------------------------------------------------
    def _tcp_target(self, position, approach) -> np.ndarray:
        """``depth`` past the grasp point, but never into the support surface."""
        return tcp_target(position, approach, self.cfg, self.scene.layout.support_height)

    def _plan(self, target: TcpPose) -> tuple[dict | None, str]:
        """Joint paths of the pre-grasp, the descent and the lift, or why there are none.

        The arm branch is chosen at the pre-grasp first. If that branch cannot make the
        descent without touching the scene, the branch is chosen at the grasp pose instead
        and the path is planned upward from there: deep in the basket, the forearm of the
        pre-grasp's branch meets the near wall on the way down, while the branch chosen at
        the bottom clears it (``experiments/results/basket_reach``)."""
        q0 = self.robot.arm_q(self.scene.data)
        plan, why = self._plan_from_pre_grasp(target, q0)
        if plan is None and not why.startswith("pre-grasp:"):
            upward, _ = self._plan_from_grasp(target, q0)
            if upward is not None:
                return upward, ""
        return plan, why

    def _plan_from_pre_grasp(self, target: TcpPose, q0: np.ndarray) -> tuple[dict | None, str]:
        pre = pre_grasp(target, self.cfg.pre_grasp_height)
        first = self.ik.solve(pre, q0, symmetric=True)
        if why := _pose_failure(first, "pre-grasp"):
            return None, why
        if self._flipped(first, pre):
            pre, target = pre.flipped(), target.flipped()
        descend = self.ik.linear_path(pre, target, first.q)
        if why := _path_failure(descend, "descent"):
            return None, why
        return self._with_lift(target, first.q, descend.q)

    def _plan_from_grasp(self, target: TcpPose, q0: np.ndarray) -> tuple[dict | None, str]:
        bottom = self.ik.solve(target, q0, symmetric=True)
        if why := _pose_failure(bottom, "grasp pose"):
            return None, why
        if self._flipped(bottom, target):
            target = target.flipped()
        up = self.ik.linear_path(target, pre_grasp(target, self.cfg.pre_grasp_height), bottom.q)
        if why := _path_failure(up, "path up"):
            return None, why
        descend = up.q[::-1].copy()
        return self._with_lift(target, descend[0], descend)

    def _with_lift(
        self, target: TcpPose, q_pre: np.ndarray, descend: np.ndarray
    ) -> tuple[dict | None, str]:
        top = TcpPose(target.position - self.cfg.lift_height * target.approach, target.rotation)
        lift = self.ik.linear_path(target, top, descend[-1])
        if not lift.reachable:
            return None, f"lift blocked at waypoint {lift.failed_at}"
        return {"pre": q_pre, "descend": descend, "lift": lift.q}, ""

    def _flipped(self, result, pose: TcpPose) -> bool:
        """Did the symmetric IK choose the grasp with the fingers swapped?"""
        rot = self.ik.forward(result.q).rotation
        return float(np.dot(rot[:, 0], pose.rotation[:, 0])) < 0.0

    # -- phases ------------------------------------------------------------------------------
    def _timed(self, walls: dict, name: str, fn, *args):
        """Run phase ``fn(*args)``, adding its wall time to ``walls[name]``; returns its value."""
        self._phase = name
        t0 = time.perf_counter()
        value = fn(*args)
        if self.observer is not None:
            self.observer(name)  # a frame after kinematic moves, too
        walls[name] = round(walls.get(name, 0.0) + time.perf_counter() - t0, 4)
        return value

    def _to_pre_grasp(self, q: np.ndarray, width: float) -> None:
        m, d = self.scene.model, self.scene.data
        self.robot.set_opening(m, d, width)
        self.robot.move_arm(m, d, q)

    def _follow(
        self,
        qs: np.ndarray,
        speed: float,
        spacing: float = 0.005,
        stop: Callable[[], bool] | None = None,
    ) -> bool:
        """Servo along waypoints ``spacing`` apart at ``speed``, then let the arm settle.

        ``stop`` is asked after every waypoint; if it says yes, the motion ends there.
        Returns whether it was stopped."""
        dt = self.scene.model.opt.timestep
        steps = max(1, round(spacing / speed / dt))
        for q in qs:
            self.robot.set_arm_target(self.scene.data, q)
            self._step(steps)
            if stop is not None and stop():
                return True
        self._run(0.1)
        return False

    def _descend(self, qs: np.ndarray) -> None:
        """The descent: kinematic while no cloth is near (``approach_clearance``), then
        simulated at ``descend_speed``."""
        first = self._first_near_cloth(qs) if self.cfg.approach_clearance is not None else 0
        if first > 1:
            m, d = self.scene.model, self.scene.data
            self.robot.move_arm(m, d, qs[first - 1])
        self._follow(qs[max(first - 1, 0) :], self.cfg.descend_speed)

    def _first_near_cloth(self, qs: np.ndarray) -> int:
        """Index of the first waypoint whose TCP is within ``approach_clearance`` of a cloth
        vertex in the gripper's footprint (``len(qs)`` if none is)."""
        ids = self.scene.in_pile
        if not ids:
            return len(qs)
        cloth = np.concatenate([self.scene.vertices(i) for i in ids])
        margin = self.cfg.approach_clearance + self.scene.kind.radius
        for k, q in enumerate(qs):
            pose = self.ik.forward(q)
            rel = cloth - pose.position
            ahead = rel @ pose.approach
            radial = np.linalg.norm(rel - ahead[:, None] * pose.approach, axis=1)
            if np.any((radial < self.cfg.footprint_radius) & (ahead < margin)):
                return k
        return len(qs)

    def _lift(self, qs: np.ndarray) -> bool:
        """The lift; returns True if it ended early because nothing was held any more."""
        window = self.cfg.empty_lift_window
        if window is None:
            self._follow(qs, self.cfg.lift_speed)
            return False
        d = self.scene.data
        last_touch = [d.time]

        def nothing_held() -> bool:
            if self._touches_cloth() or (self.pinch is not None and self.pinch.held):
                last_touch[0] = d.time
            return d.time - last_touch[0] >= window

        return self._follow(qs, self.cfg.lift_speed, stop=nothing_held)

    def _close(self) -> None:
        """Close the fingers: under the pinch model with the gripper's force limit (its
        measured force is the pinch's ``F_n``); under the contact model to a zero opening,
        as it always was."""
        if self.pinch is not None:
            self.robot.grip(self.scene.data)
        else:
            self.robot.set_gripper_target(self.scene.data, 0.0)
        self._run(self.cfg.close_time)

    def _run(self, seconds: float) -> None:
        self._step(max(1, round(seconds / self.scene.model.opt.timestep)))

    def _step(self, n: int) -> None:
        holding = self.pinch is not None and bool(self.pinch.held)
        if self.observer is None and not holding:
            self.scene.step(n)
            return
        for _ in range(n):
            self.scene.step(1)
            if holding:
                self.pinch.update()
            if self.observer is not None:
                self.observer(self._phase)

    @property
    def carries(self) -> bool:
        """Is GN read at the carry point (``GNConfig.carry``; by default under the pinch
        model only)?"""
        carry = self.cfg.gn.carry
        return self.pinch is not None if carry is None else carry

    def _carry_out(self, walls: dict, q_top: np.ndarray) -> str:
        """Carry what is held to the carry point (:attr:`carries`); returns why not ("" if
        it was carried or the reading is done in place by choice)."""
        if not self.carries:
            return ""
        top = self.ik.forward(q_top)
        goal = TcpPose(np.asarray(self.scene.layout.carry_point, dtype=float), top.rotation)
        result = self.ik.solve(goal, q_top, symmetric=True)
        if not result.reachable:
            return f"carry point unreachable ({result.reason}): GN read above the pile"
        self._timed(walls, "carry_out", self._follow_joints, q_top, result.q)
        return ""

    def _follow_joints(self, q0: np.ndarray, q1: np.ndarray) -> None:
        """Servo along a minimum-jerk joint path at about ``lift_speed`` at the TCP."""
        dt = self.scene.model.opt.timestep
        p0, p1 = self.ik.forward(q0).position, self.ik.forward(q1).position
        distance = float(np.linalg.norm(p1 - p0))
        duration = max(0.5, 1.5 * distance / self.cfg.lift_speed)
        for q in interpolate(q0, q1, duration, dt)[1:]:
            self.robot.set_arm_target(self.scene.data, q)
            self._step(1)
        self._run(0.1)

    def _put_away(self, lifted: list[int]) -> None:
        """The counted towels leave the scene ("moved to the other basket"); the gripper
        opens and the arm goes home."""
        self._release()
        for i in lifted:
            self.scene.park(i)
        self._stand_by()

    def _release(self) -> None:
        if self.pinch is not None:
            self.pinch.release_all()

    def _stand_by(self) -> None:
        m, d = self.scene.model, self.scene.data
        self._release()
        self.robot.set_opening(m, d, MAX_OPENING)
        self.robot.reset_home(m, d)

    # -- observations --------------------------------------------------------------------------
    def _touches_cloth(self) -> bool:
        return any(other == -1 for _, other in self.robot.contacts(self.scene.data))

    def _pinched(self) -> bool:
        """Both pads touch cloth: something is between the fingers."""
        d = self.scene.data
        touching = set()
        pads = set(self.robot.pads.tolist())
        for c in d.contact[: d.ncon]:
            g = [int(c.geom[0]), int(c.geom[1])]
            if (g[0] in pads and c.flex[1] >= 0) or (g[1] in pads and c.flex[0] >= 0):
                touching.add(g[0] if g[0] in pads else g[1])
        return len(touching) == 2

    def _counted(self, before: dict[int, np.ndarray], carried: bool) -> tuple[list, list]:
        """The towels GN counts, and those dragged without being counted."""
        ids = [i for i in self.scene.in_pile if i in before]
        now = [self.scene.vertices(i) for i in ids]
        if self.carries and carried:
            grounded, touching = self._contact_graph(ids)
            picked = carried_towels(now, footprint(list(before.values())), grounded, touching)
        else:
            picked = lifted_towels(now, self.scene.layout.support_height, self.cfg.gn.margin)
        lifted = [ids[k] for k in picked]
        moved = [
            i
            for i, v in zip(ids, now, strict=True)
            if i not in lifted
            and np.linalg.norm(v.mean(axis=0) - before[i].mean(axis=0)) > self.cfg.gn.drag_distance
        ]
        return lifted, moved

    def _contact_graph(self, ids: list[int]) -> tuple[set[int], set[tuple[int, int]]]:
        """Positions in ``ids`` of the towels touching the scene (not the robot), and the
        pairs of them touching each other."""
        d = self.scene.data
        slot = {self.scene.towels[i].flex_id: k for k, i in enumerate(ids)}
        robot = set(self.robot.geoms.tolist())
        grounded: set[int] = set()
        touching: set[tuple[int, int]] = set()
        for c in d.contact[: d.ncon]:
            f0, f1 = int(c.flex[0]), int(c.flex[1])
            if f0 >= 0 and f1 >= 0:
                if f0 != f1 and f0 in slot and f1 in slot:
                    touching.add((slot[f0], slot[f1]))
                continue
            towel, geom = (f0, int(c.geom[1])) if f0 >= 0 else (f1, int(c.geom[0]))
            if towel in slot and geom >= 0 and geom not in robot:
                grounded.add(slot[towel])
        return grounded, touching


def _pose_failure(result, name: str) -> str:
    """Why an IK result cannot start a path ("" if it can)."""
    if not result.reachable:
        return f"{name}: {result.reason}"
    if result.collisions:
        return f"{name} collides: {result.collisions[0]}"
    return ""


def _path_failure(path, name: str) -> str:
    """Why a Cartesian path cannot be followed ("" if it can)."""
    if not path.reachable:
        return f"{name} blocked at waypoint {path.failed_at}"
    if path.collisions:
        return f"{name} collides: {path.collisions[0]}"
    return ""


def _classify(gn: int, pinched: bool) -> Failure:
    if gn == 1:
        return Failure.NONE
    if gn >= 2:
        return Failure.DOUBLE_GRASP
    return Failure.SLIPPED if pinched else Failure.EMPTY_GRASP


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)
