"""Building a towel scene with ``mujoco.MjSpec``, dropping the towels, settling the pile.

A scene is a static environment (``assets/<scene>/scene.xml``), a D435 camera and
``num_towels`` flex towels. Every towel is in the model from the start; towels not (yet) in
the pile are *parked*: flat, at rest, far above the scene, with gravity compensated
(``body_gravcomp = 1``), so they cost no contacts and no elastic forces. Dropping a towel
moves its vertices to a crumpled pose above the pile and switches its gravity on; a lifted
towel is parked again (``towelsim.robot.grasp``, carry). The model therefore never recompiles
during an experiment.

Randomness: one ``numpy.random.Generator`` seeded from ``SceneConfig.seed`` decides every
drop (crumple, yaw, position), so the same seed gives the same pile, bit for bit on the
same machine (MuJoCo itself is deterministic).
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import os
import sys
import time
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from towelsim.assets import asset_path
from towelsim.errors import ConfigError, install_hint
from towelsim.sim import bending
from towelsim.sim.crumple import CrumpleConfig, crumple, yaw_rotation
from towelsim.sim.hang import HangConfig, Hanger, hanging_start
from towelsim.sim.layouts import Layout, get_layout
from towelsim.sim.mujoco_log import route_warnings
from towelsim.sim.stability import StabilityMonitor
from towelsim.sim.towels import TowelKind, get_towel_kind

route_warnings()  # MuJoCo's warnings to logging, not to MUJOCO_LOG.TXT

#: Version of the files written by TowelScene.save (2: with the sleep flag; 3: a robot
#: scene holds the pinch model's bindings, whose switches are part of the state).
STATE_FORMAT = 3

#: Collision bits while some towels are frozen: frozen towels touch active towels only.
_ACTIVE_BITS, _FROZEN_BITS = (1, 3), (2, 0)

#: Inertia added to each degree of freedom of a frozen towel's vertices (kg), ~2,000 times
#: a vertex's mass: held in place only between steps, a frozen towel would give way within
#: each step under its own elastic forces and the cloth resting on it (nothing under it in
#: the solve: its contacts with the container and other frozen towels are skipped), and
#: the towel above would sink into it, 3 mm in 50 ms on a 5 cm mesh. MuJoCo reads a slide
#: joint's inertia from ``dof_M0`` (set at compile time, armature included) and its
#: contacts' regulariser from ``body_invweight0``/``dof_invweight0``: all three are set
#: while frozen, the regulariser as for the static support that a frozen towel is.
FROZEN_INERTIA = 1.0

#: Per-vertex memory of MuJoCo's intersection-free (``ipc``) contact that its integration
#: state (``mjSTATE_INTEGRATION``) leaves out: without it a pile saved and loaded drops its
#: next towel differently from the pile kept in memory (3e-5 m after one drop of a
#: pre-deformed towel, 7 cm for a hung one, whose crumpling amplifies it).
CONTACT_MEMORY = ("flexvert_conage", "flexvert_lambda")

#: :attr:`PhysicsConfig.ipc_max_iterations`'s default
IPC_MAX_ITERATIONS = 50_000

#: how many times a towel whose crumpled shape fits the drop region under no yaw is crumpled
#: again before the last shape is compressed to fit (:meth:`TowelScene.drop_pose`)
FIT_REDRAWS = 3

#: Where parked towels wait: far from the scene, one above the other.
PARK_ORIGIN = np.array([6.0, 0.0, 4.0])
PARK_SPACING = 0.05


@dataclasses.dataclass(frozen=True)
class PhysicsConfig:
    """MuJoCo solver settings; the defaults are the *reference* (``towelsim.presets`` names
    these and the faster ones).

    Flex elasticity requires the ``discrete`` integrator; CG is the solver the issue
    tracker measured and is cheaper than Newton for piles of cloth here. Elliptic friction
    cones with ``impratio = 10`` (MuJoCo's recommendation for manipulation) keep a pinched
    fold from creeping out of the pads; with pyramidal cones it slips out during the lift,
    or, with ``impratio = 10``, the pads drag and lift a flat towel
    (``experiments/studies/grasp_lab.md``).
    """

    timestep: float = 0.005
    solver: str = "CG"
    iterations: int = 50
    tolerance: float = 1e-6
    cone: str = "elliptic"
    impratio: float = 10.0
    #: if set, a pile that :meth:`TowelScene.settle` found at rest is allowed to *sleep*
    #: (MuJoCo's sleeping islands) with this velocity tolerance (m/s) until it is touched;
    #: settling itself always runs awake, so sleep never decides when a pile is at rest.
    sleep_tolerance: float | None = None
    #: drop the towels and let them come to rest under MuJoCo's intersection-free contact
    #: (per-flex ``ipc`` contact of the ``discrete`` integrator), then settle under the constraint
    #: contact every try uses. Dropped under the constraint contact, whose stiffness scales
    #: with the 0.2 g vertex mass, falling cloth passes into the cloth below and stays
    #: there: in settled 5-towel piles ~15 % of the towel-towel contacts are deeper than
    #: the cloth is thick and the towels press on each other with ~16x the pile's weight,
    #: so friction ties the pile together and a towel lifted by one point brings it all
    #: along (``experiments/studies/grasp_lab.md``, "Clumps"). Built intersection-free, the same
    #: piles press with ~1.7x their weight and a lifted towel comes up alone.
    intersection_free_drop: bool = True
    #: the most solver iterations one step of the intersection-free contact may take (in
    #: any island) before the drop counts as stalled (``SimulationUnstableError``, reason
    #: ``"stalled"``): MuJoCo 4.2 puts no cap on that solve, and one 1 cm pile's drop ran
    #: into 72,057 iterations (205 s) per 5 ms step, about a day per towel. Chosen above
    #: every step seen outside that stall (13,224 at most; BENCHMARKS.md, "Stalled
    #: drops") and below it. It only decides when to give up and changes no step, so it is
    #: left out of the config's ``repr`` (and of the signature saved states are checked
    #: against) and of a run's identity.
    ipc_max_iterations: int | None = dataclasses.field(default=IPC_MAX_ITERATIONS, repr=False)
    #: arena memory per flex vertex (bytes); flat-stacked cloth makes ~15 contacts/vertex.
    memory_per_vertex: int = 200_000
    memory_base: int = 64 << 20


@dataclasses.dataclass(frozen=True)
class SettleConfig:
    """When is a towel (or the pile) at rest?

    The pile is settled once no vertex has moved faster than ``speed`` on average over the
    last ``duration`` seconds of simulated time (see :meth:`TowelScene.run_until_still`).
    Between drops a looser test (``drop_*``) decides when to release the next towel.
    """

    speed: float = 0.01
    duration: float = 0.25
    max_time: float = 20.0
    drop_speed: float = 0.1
    drop_window: float = 0.1
    drop_min_time: float = 0.2
    drop_max_time: float = 2.0
    drop_clearance: float = 0.03
    check_every: int = 10


@dataclasses.dataclass(frozen=True)
class TopLayer:
    """The top of a pile meshed finer than the rest: the last ``towels`` towels dropped
    (those that end on top, in view of the camera) at ``spacing`` (m)."""

    towels: int = 1
    spacing: float = 0.015


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    """Everything that determines a pile.

    Attributes:
        scene: "basket" or "table".
        towel: towel kind name ("towel" or "square_towel").
        num_towels: number of towels in the pile (1..20 in the paper).
        seed: seed of the pile.
        mesh_spacing: target distance between towel vertices (m); sets the flex grid.
        robot: add the UR5e with its gripper (``towelsim.robot.arm``), at its stand-by pose.
        arm: where the robot stands and how its gripper is used (``RobotConfig``: mount,
            opening, grip force, IK tolerances); ``None``: the scene's default
            (``towelsim.robot.arm.robot_config``).
        hang: how the towels are crumpled before they drop: ``None``, the isometric
            pre-deformation alone (``crumple``); a ``HangConfig``, the pre-deformed towel
            then held by a seeded vertex and hung to rest (``towelsim.sim.hang``).
        top_layer: the last towels dropped meshed at another spacing (:class:`TopLayer`);
            ``None``: every towel at ``mesh_spacing``.
        bending_correction: stiffen each cloth triangle's bending by the factor that makes
            the simulated D1388 cantilever read the cited bending length on a mesh of its
            size (:mod:`towelsim.sim.bending`); ``False``: the plain CR₁ bending, whose
            stiffness falls with the mesh spacing.
    """

    scene: str = "basket"
    towel: str = "towel"
    num_towels: int = 5
    seed: int = 0
    mesh_spacing: float = 0.03
    robot: bool = False
    crumple: CrumpleConfig = dataclasses.field(default_factory=CrumpleConfig)
    physics: PhysicsConfig = dataclasses.field(default_factory=PhysicsConfig)
    settle: SettleConfig = dataclasses.field(default_factory=SettleConfig)
    #: a ``towelsim.robot.arm.RobotConfig`` (typed loosely: ``towelsim.sim`` knows no robot)
    arm: Any = None
    hang: HangConfig | None = None
    top_layer: TopLayer | None = None
    bending_correction: bool = False

    def spacing_of(self, i: int) -> float:
        """The mesh spacing of towel ``i`` (towels drop in index order)."""
        top = self.top_layer
        if top is not None and i >= self.num_towels - top.towels:
            return top.spacing
        return self.mesh_spacing

    def validate(self) -> None:
        if self.arm is not None:
            self.arm.validate()
        if self.hang is not None:
            self.hang.validate()
        get_layout(self.scene)
        get_towel_kind(self.towel)
        if not 0 <= self.num_towels <= 50:
            raise ConfigError(f"num_towels must be within 0..50, got {self.num_towels}")
        if not 0.005 <= self.mesh_spacing <= 0.1:
            raise ConfigError(f"mesh_spacing must be within 5..100 mm, got {self.mesh_spacing}")
        top = self.top_layer
        if top is not None:
            if not 0.005 <= top.spacing <= 0.1:
                raise ConfigError(f"top_layer spacing must be within 5..100 mm, got {top.spacing}")
            if not 1 <= top.towels <= max(1, self.num_towels):
                raise ConfigError(
                    f"top_layer towels must be within 1..num_towels ({self.num_towels}), "
                    f"got {top.towels}"
                )
        if self.physics.timestep <= 0:
            raise ConfigError(f"timestep must be positive, got {self.physics.timestep}")
        budget = self.physics.ipc_max_iterations
        if budget is not None and budget < 1:
            raise ConfigError(f"ipc_max_iterations must be at least 1 (or None), got {budget}")


def _set_ipc(model: mujoco.MjModel, flexes: list[int], on: bool) -> None:
    """Switch the intersection-free contact of ``flexes``: per flex (``flex_ipc``, MuJoCo
    4.2); under a release without it (4.1, run only to compare releases: ``towelsim bench
    agreement --releases``) the model-wide flag, which acts on every flex."""
    if hasattr(model, "flex_ipc"):
        model.flex_ipc[flexes] = int(on)
        return
    bit = int(mujoco.mjtEnableBit.mjENBL_IPC)
    model.opt.enableflags = (model.opt.enableflags | bit) if on else (model.opt.enableflags & ~bit)


def correct_cloth(model: mujoco.MjModel, kind: TowelKind) -> None:
    """The bending correction (:mod:`towelsim.sim.bending`) on every cloth flex of a
    freshly compiled scene model (every 2D flex of a scene is a towel of its kind)."""
    flexes = [f for f in range(model.nflex) if model.flex_dim[f] == 2]
    bending.correct_model(model, flexes, kind)


def _corrected_compile(compile_spec, kind: TowelKind):
    """``compile_spec`` followed by :func:`correct_cloth`: how a scene with the correction
    compiles the models derived from its spec (the fine patch's)."""

    def compile_corrected(spec: mujoco.MjSpec) -> mujoco.MjModel:
        model = compile_spec(spec)
        correct_cloth(model, kind)
        return model

    return compile_corrected


def towel_name(index: int) -> str:
    return f"towel{index}"


def build_spec(
    cfg: SceneConfig, layout: Layout | None = None, kind: TowelKind | None = None
) -> mujoco.MjSpec:
    """The scene as an ``MjSpec``: environment, physics options, parked towels; ``layout``
    and ``kind``: ``cfg``'s, if already resolved (``towelsim.world.resolve``)."""
    cfg.validate()
    layout = layout or get_layout(cfg.scene)
    kind = kind or get_towel_kind(cfg.towel)
    with resources.as_file(asset_path(layout.asset, "scene.xml")) as xml:
        spec = mujoco.MjSpec.from_file(str(xml))
    _set_options(spec, cfg.physics)
    vertices = sum(int(np.prod(kind.grid_count(cfg.spacing_of(i)))) for i in range(cfg.num_towels))
    spec.memory = cfg.physics.memory_base + cfg.physics.memory_per_vertex * vertices
    for i in range(cfg.num_towels):
        _add_towel(spec, kind, i, cfg.spacing_of(i))
    return spec


def _set_options(spec: mujoco.MjSpec, physics: PhysicsConfig) -> None:
    _write_options(spec.option, physics)


def _write_options(opt, physics: PhysicsConfig) -> None:
    """Write the solver settings into an ``mjOption`` (a spec's or a compiled model's)."""
    opt.timestep = physics.timestep
    opt.integrator = mujoco.mjtIntegrator.mjINT_DISCRETE
    opt.solver = getattr(mujoco.mjtSolver, f"mjSOL_{physics.solver.upper()}")
    opt.iterations = physics.iterations
    opt.tolerance = physics.tolerance
    opt.cone = getattr(mujoco.mjtCone, f"mjCONE_{physics.cone.upper()}")
    opt.impratio = physics.impratio


def _add_towel(spec: mujoco.MjSpec, kind: TowelKind, index: int, spacing: float) -> None:
    nx, ny = kind.grid_count(spacing)
    pos = PARK_ORIGIN + np.array([0.0, 0.0, PARK_SPACING * index])
    flex = spec.worldbody.make_flex(
        name=towel_name(index),
        type="grid",
        dim=2,
        count=[nx, ny, 1],
        spacing=[kind.size[0] / (nx - 1), kind.size[1] / (ny - 1), 0.01],
        radius=kind.radius,
        mass=kind.mass,
        elastic2d=3,  # bending and stretching
        pos=pos.tolist(),
    )
    towel_material(flex, kind)
    for k in range(nx * ny):  # flexcomp names its vertex bodies <name>_<k>; start parked
        spec.body(f"{towel_name(index)}_{k}").gravcomp = 1.0


def towel_material(flex, kind: TowelKind) -> None:
    """The towel kind's cloth on a flex (``MjsFlex``): shell, damping, bending yield,
    friction, contact and colour; the mesh, radius and mass are the caller's."""
    flex.radius = kind.radius
    flex.elastic2d = 3  # bending and stretching
    flex.young = kind.young
    flex.poisson = kind.poisson
    flex.thickness = kind.shell_thickness
    flex.damping = kind.damping
    flex.stressyield = [0.0, kind.bending_yield_strain]
    flex.friction = [kind.friction, 0.005, 0.0001]
    flex.condim = 3
    flex.selfcollide = mujoco.mjtFlexSelf.mjFLEXSELF_AUTO
    flex.rgba = [0.9, 0.9, 0.88, 1.0]


@dataclasses.dataclass
class TowelIndex:
    """Where one towel's vertices live in ``mjData``."""

    flex_id: int
    vert: slice  # rows of d.flexvert_xpos
    dof: np.ndarray  # (nvert, 3) indices into qvel
    qpos: np.ndarray  # (nvert, 3) indices into qpos
    body: np.ndarray  # (nvert,) body ids
    rest: np.ndarray  # (nvert, 3) parked (reference) world positions
    flat: np.ndarray  # (nvert, 2) centred flat coordinates
    edges: np.ndarray  # (nedge, 2) vertex pairs, local to this towel


@dataclasses.dataclass
class Composed:
    """A scene's model as the parts above ``towelsim.sim`` composed it
    (``towelsim.world.compose``): the spec (arena and towels from :func:`build_spec`, plus
    whatever was attached), the compiled model, and what the scene keeps of the parts.

    Attributes:
        spec: the scene's spec, kept to build models derived from it (a fine patch's).
        model: the compiled model.
        robot: the arm's handle (``towelsim.robot.arm.RobotHandle``), if one was attached;
            the scene puts it at its stand-by pose (``reset_home(model, data)``).
        robot_config: the arm's settings (``towelsim.robot.arm.RobotConfig``), if attached.
        compile: how a spec derived from ``spec`` is compiled.
        compose: how another scene is composed the same way (``SceneConfig -> Composed``;
            the hanging of a towel uses a one-towel scene).
    """

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    robot: Any = None
    robot_config: Any = None
    compile: Callable[[mujoco.MjSpec], mujoco.MjModel] = dataclasses.field(
        default=lambda spec: spec.compile()
    )
    compose: Callable[[SceneConfig], Composed] | None = None
    #: the scene's layout and towel kind as resolved for the composition (else looked up)
    layout: Layout | None = None
    kind: TowelKind | None = None


def compose_towels(cfg: SceneConfig) -> Composed:
    """The arena and the towels alone (no camera, no robot): what ``towelsim.sim`` can make
    by itself. A scene with the robot or the camera is composed by ``towelsim.world``."""
    if cfg.robot:
        raise ConfigError(
            "a scene with the robot is composed above towelsim.sim: "
            "use towelsim.world.build_scene(cfg) (or towelsim.world.make_pile)"
        )
    spec = build_spec(cfg)
    return Composed(spec=spec, model=spec.compile(), compose=compose_towels)


class TowelScene:
    """A compiled scene with its towels, able to drop them and settle the pile.

    Build one with ``towelsim.world.build_scene(cfg)`` (the arena, the towels, the camera and,
    with ``cfg.robot``, the arm), or drop and settle a whole pile with
    ``towelsim.world.make_pile(cfg)``. ``TowelScene(cfg)`` alone makes the arena and the
    towels (:func:`compose_towels`), for physics with no camera or robot.
    """

    def __init__(self, cfg: SceneConfig, composed: Composed | None = None):
        self.cfg = cfg
        composed = composed if composed is not None else compose_towels(cfg)
        self.layout: Layout = composed.layout or get_layout(cfg.scene)
        self.kind: TowelKind = composed.kind or get_towel_kind(cfg.towel)
        self.spec = composed.spec
        self.model = composed.model
        self.compile_spec = composed.compile
        if cfg.bending_correction:
            correct_cloth(self.model, self.kind)
            self.compile_spec = _corrected_compile(composed.compile, self.kind)
        self._compose = composed.compose or compose_towels
        self.data = mujoco.MjData(self.model)
        self.robot = composed.robot
        self.robot_config = composed.robot_config
        if self.robot is not None:
            self.robot.reset_home(self.model, self.data)
        self.rng = np.random.default_rng(cfg.seed)
        mujoco.mj_forward(self.model, self.data)
        self.towels = [self._index(i) for i in range(cfg.num_towels)]
        self.in_pile: list[int] = []
        self.monitor = StabilityMonitor(self.model, self.layout.bounds, seed=cfg.seed)
        self.frozen: list[int] = []
        self._unfrozen = (self.model.flex_contype.copy(), self.model.flex_conaffinity.copy())
        self._pinned: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._held: tuple | None = None  # what freeze() changed in the model, to restore
        self._hanger: Hanger | None = None
        self.settle_info: dict = {}
        # the pile top the next drop starts from, where it must not be read from the current
        # positions (a resumed drop, :func:`settle_pile`); read once
        self.drop_top: float | None = None

    # -- bookkeeping -----------------------------------------------------------------
    def _index(self, i: int) -> TowelIndex:
        return self.index_of(towel_name(i))

    def index_of(
        self, flex: str, model: mujoco.MjModel | None = None, rest: np.ndarray | None = None
    ) -> TowelIndex:
        """Where the towel flex named ``flex`` lives in ``model`` (default: the scene's);
        ``rest``: its reference positions (default: where the scene's data has them now,
        i.e. parked, right after compiling)."""
        m = model if model is not None else self.model
        fid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_FLEX, flex)
        if fid < 0:
            raise ConfigError(f"the model has no towel flex {flex!r}")
        adr, num = m.flex_vertadr[fid], m.flex_vertnum[fid]
        bodies = m.flex_vertbodyid[adr : adr + num].copy()
        jnt = m.body_jntadr[bodies][:, None] + np.arange(3)
        if not np.all(m.body_jntnum[bodies] == 3):
            raise RuntimeError("expected three slide joints per towel vertex")
        if rest is None:
            rest = self.data.flexvert_xpos[adr : adr + num].copy()
        flat = rest[:, :2] - rest[:, :2].mean(axis=0)
        edges = m.flex_edge[m.flex_edgeadr[fid] : m.flex_edgeadr[fid] + m.flex_edgenum[fid]]
        return TowelIndex(
            flex_id=int(fid),
            vert=slice(int(adr), int(adr + num)),
            dof=m.jnt_dofadr[jnt],
            qpos=m.jnt_qposadr[jnt],
            body=bodies,
            rest=rest,
            flat=flat,
            edges=edges.copy(),
        )

    def triangles(self, i: int) -> np.ndarray:
        """(ntri, 3) vertex indices of towel ``i``'s cloth triangles (rows of
        :meth:`vertices`)."""
        m = self.model
        f = self.towels[i].flex_id
        adr, num = m.flex_elemdataadr[f], m.flex_elemnum[f]
        return m.flex_elem[adr : adr + 3 * num].reshape(-1, 3).copy()

    def vertices(self, i: int) -> np.ndarray:
        """World positions (nvert, 3) of towel ``i``'s vertices (a copy)."""
        return self.data.flexvert_xpos[self.towels[i].vert].copy()

    def vertex_speeds(self, towels: list[int] | None = None) -> np.ndarray:
        """Speeds of the vertices of the given towels (default: those in the pile)."""
        ids = self.in_pile if towels is None else towels
        if not ids:
            return np.zeros(0)
        dof = np.concatenate([self.towels[i].dof for i in ids])
        return np.linalg.norm(self.data.qvel[dof], axis=1)

    def pile_top(self) -> float:
        """Highest vertex of the pile, or the support height if the pile is empty."""
        if not self.in_pile:
            return self.layout.support_height
        return max(float(self.vertices(i)[:, 2].max()) for i in self.in_pile)

    # -- saving and restoring ------------------------------------------------------------
    def snapshot(self) -> tuple:
        """Everything that changes during a try: the full integration state (incl. plastic
        and warm start), the intersection-free contact's memory of each cloth vertex (not
        part of MuJoCo's integration state: :data:`CONTACT_MEMORY`), the parked towels and
        the pile membership."""
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, state, spec)
        memory = {k: getattr(self.data, k).copy() for k in CONTACT_MEMORY if hasattr(self.data, k)}
        gravcomp = self.model.body_gravcomp.copy()
        return state, gravcomp, list(self.in_pile), self.sleep_enabled, memory

    def restore(self, snapshot: tuple) -> None:
        """Go back to a :meth:`snapshot` (e.g. after the simulation went unstable)."""
        state, gravcomp, in_pile, sleep, memory = (*snapshot, {})[:5]
        self.set_sleep(sleep)
        mujoco.mj_setState(self.model, self.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        for k, v in memory.items():
            getattr(self.data, k)[:] = v
        self.model.body_gravcomp[:] = gravcomp
        self.in_pile = list(in_pile)
        mujoco.mj_forward(self.model, self.data)
        self.monitor.sync(self.data)

    def save(self, path) -> None:
        """Write the pile's state (:meth:`snapshot`, ``settle_info`` and the drop generator's
        state, so later drops continue the same random sequence) to an ``.npz`` file,
        so a settled pile can be reused without dropping and settling it again. The file
        is written through a temporary one and moved into place, so a process killed while
        writing leaves the previous file whole."""
        import json

        path = Path(path)
        if path.suffix != ".npz":  # as numpy names it
            path = path.with_name(path.name + ".npz")
        tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}.npz")
        state, gravcomp, in_pile, sleep, memory = self.snapshot()
        np.savez_compressed(
            tmp,
            **{f"memory_{k}": v for k, v in memory.items()},
            state=state,
            gravcomp=gravcomp,
            in_pile=np.asarray(in_pile, dtype=int),
            signature=np.asarray(self.signature()),
            settle_info=json.dumps(self.settle_info),
            rng=json.dumps(self.rng.bit_generator.state),
            sleep=np.asarray(sleep),
        )
        os.replace(tmp, path)

    def load(self, path) -> None:
        """Restore a state written by :meth:`save` for a scene built from the same config."""
        import json

        with np.load(path) as f:
            signature = str(f["signature"])
            if signature != self.signature():
                raise ConfigError(_signature_mismatch(path, signature, self.signature()))
            # trees are saved awake (a pile is saved after settling, when none sleeps yet);
            # whether the pile may fall asleep is part of the state
            in_pile = [int(i) for i in f["in_pile"]]
            # states saved before the contact memory was kept load without it
            memory = {k[len("memory_") :]: f[k] for k in f.files if k.startswith("memory_")}
            self.restore((f["state"], f["gravcomp"], in_pile, bool(f["sleep"]), memory))
            self.settle_info = json.loads(str(f["settle_info"]))
            self.rng.bit_generator.state = json.loads(str(f["rng"]))

    def signature(self) -> str:
        """What a saved state must match: the whole config, the model size, MuJoCo's version."""
        m = self.model
        size = f"nq={m.nq}|nv={m.nv}|nflexvert={m.nflexvert}|neq={m.neq}"
        return f"{_config_text(self.cfg)}|{size}|mujoco={mujoco.__version__}|format={STATE_FORMAT}"

    # -- moving towels ---------------------------------------------------------------
    def place(self, i: int, positions: np.ndarray) -> None:
        """Teleport towel ``i`` to ``positions`` (nvert, 3), at rest, gravity on."""
        t = self.towels[i]
        self.data.qpos[t.qpos] = positions - t.rest
        self.data.qvel[t.dof] = 0.0
        self.model.body_gravcomp[t.body] = 0.0
        if i not in self.in_pile:
            self.in_pile.append(i)
        mujoco.mj_forward(self.model, self.data)

    def park(self, i: int) -> None:
        """Take towel ``i`` out of the scene: flat, at rest, gravity compensated."""
        t = self.towels[i]
        self.data.qpos[t.qpos] = 0.0
        self.data.qvel[t.dof] = 0.0
        self.model.body_gravcomp[t.body] = 1.0
        if i in self.in_pile:
            self.in_pile.remove(i)
        mujoco.mj_forward(self.model, self.data)

    def drop_pose(self, i: int) -> np.ndarray:
        """A seeded crumpled pose for towel ``i`` just above the current pile.

        A shape that fits the drop region under no yaw (a long towel in the basket) is
        crumpled again, up to :data:`FIT_REDRAWS` times, and a last one that still does not
        fit is compressed in x-y to fit, evenly: its vertices used to be clipped to the
        region, which on fine meshes crushed the edges beyond it (to 2 % of their length on
        1 cm cloth, where the shape overflows by up to 16 mm) and left a start shape the
        intersection-free drop could not step (``experiments/results/convergence/``,
        pile 5007)."""
        t = self.towels[i]
        for _ in range(1 + FIT_REDRAWS):
            shape = crumple(t.flat, self.kind.thickness, self.rng, self.cfg.crumple, t.edges)
            if self.cfg.hang is not None:
                shape = self._hanging(shape)
            shape, overflow = self._fit_yaw(shape)
            if overflow <= 0.0:
                break
        else:
            shape = self._squeeze(shape)
        jitter = self.rng.uniform(-1.0, 1.0, size=2) * self.layout.drop_jitter
        half = np.asarray(self.layout.drop_half_extent)
        reach = np.maximum(half - np.abs(shape[:, :2]).max(axis=0), 0.0)
        shape[:, :2] += np.clip(jitter, -reach, reach)
        top, self.drop_top = (self.pile_top() if self.drop_top is None else self.drop_top), None
        shape[:, 2] += top + self.cfg.settle.drop_clearance
        return shape

    def _hanging(self, shape: np.ndarray) -> np.ndarray:
        """``shape`` held by a seeded vertex and hung to rest (``towelsim.sim.hang``),
        centred in x-y, lowest point at z = 0."""
        if self._hanger is None:
            one = dataclasses.replace(self.cfg, num_towels=1, robot=False, arm=None, hang=None)
            self._hanger = Hanger(TowelScene(one, self._compose(one)), self.cfg.hang)
        held = int(self.rng.integers(len(shape)))
        tilt = float(self.rng.uniform(0.0, self.cfg.hang.max_tilt))
        azimuth = float(self.rng.uniform(0.0, 2.0 * np.pi))
        hung = self._hanger.shape(hanging_start(shape, held, tilt, azimuth), held)
        hung[:, :2] -= 0.5 * (hung[:, :2].max(axis=0) + hung[:, :2].min(axis=0))
        hung[:, 2] -= hung[:, 2].min()
        return hung

    def hold(self, i: int, vertex: int | None) -> None:
        """Hold vertex ``vertex`` of towel ``i`` where it is (put back after every step,
        at rest), or let go (``None``); not with frozen towels."""
        if vertex is None:
            self._pinned = None
            return
        if self.frozen:
            raise RuntimeError("hold() while towels are frozen")
        t = self.towels[i]
        qpos, dof = t.qpos[vertex].ravel(), t.dof[vertex].ravel()
        self.data.qvel[dof] = 0.0
        self._pinned = (qpos, self.data.qpos[qpos].copy(), dof)

    def _fit_yaw(self, shape: np.ndarray, tries: int = 16) -> tuple[np.ndarray, float]:
        """Rotate by a random yaw whose footprint fits the drop region, centred; returns
        the shape and by how much it overflows the region (<= 0: it fits).

        Random yaws are tried first, then the region's axes (each with a little noise); if
        none fits (a long towel in the basket), the one that overflows least is returned.
        """
        half = np.asarray(self.layout.drop_half_extent)
        candidates = list(self.rng.uniform(0.0, 2.0 * np.pi, size=tries))
        candidates += list(
            self.rng.choice([0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi], 4, replace=False)
            + self.rng.uniform(-0.1, 0.1, size=4)
        )
        best, best_overflow = shape, np.inf
        for yaw in candidates:
            rotated = shape @ yaw_rotation(yaw).T
            rotated[:, :2] -= 0.5 * (rotated[:, :2].max(axis=0) + rotated[:, :2].min(axis=0))
            overflow = float(np.max(np.abs(rotated[:, :2]).max(axis=0) - half))
            if overflow <= 0.0:
                return rotated, overflow
            if overflow < best_overflow:
                best, best_overflow = rotated, overflow
        return best, best_overflow

    def _squeeze(self, shape: np.ndarray) -> np.ndarray:
        """``shape`` (centred) compressed along x and/or y, each evenly, into the drop
        region: the in-plane strain is spread over the towel (at most the overflow over the
        half-extent, 8 % for 1 cm cloth's largest), not put on the edges beyond the region."""
        half = np.asarray(self.layout.drop_half_extent)
        extent = np.abs(shape[:, :2]).max(axis=0)
        out = shape.copy()
        out[:, :2] *= np.minimum(1.0, half / np.maximum(extent, 1e-12))
        return out

    # -- time ------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps, checking stability every ``check_every`` steps."""
        every = self.cfg.settle.check_every
        for k in range(n):
            mujoco.mj_step(self.model, self.data)
            if self._pinned is not None:
                qpos, pinned, dof = self._pinned
                self.data.qpos[qpos] = pinned
                self.data.qvel[dof] = 0.0
            self.monitor.check_step(self.data)
            if (k + 1) % every == 0 or k == n - 1:
                self.monitor.check(self.data, self._active_vertices())

    def freeze(self, towels: list[int]) -> None:
        """Make towels deep in the pile part of the support for a while.

        A frozen towel keeps its shape and place: gravity compensated, its vertices are put
        back where they were, at rest, after every step (:meth:`step`), and it collides only
        with towels that are not frozen — not with other frozen towels, itself or the
        container, whose contacts (most of a pile's) are skipped. Towels above still rest on
        it and rub on it. :meth:`unfreeze` gives it back its dynamics, where it left off.
        """
        if self.frozen:
            self.unfreeze()
        m, d = self.model, self.data
        contype, conaffinity = self._unfrozen
        for i in range(len(self.towels)):  # parked towels too: one may be dropped next
            f = self.towels[i].flex_id
            bits = _FROZEN_BITS if i in towels else _ACTIVE_BITS
            m.flex_contype[f] = contype[f] & ~3 | bits[0]
            m.flex_conaffinity[f] = conaffinity[f] & ~3 | bits[1]
        for i in towels:
            t = self.towels[i]
            m.body_gravcomp[t.body] = 1.0
            d.qvel[t.dof] = 0.0
        self.frozen = list(towels)
        self._pinned = None
        if towels:
            qpos = np.concatenate([self.towels[i].qpos.ravel() for i in towels])
            dof = np.concatenate([self.towels[i].dof.ravel() for i in towels])
            body = np.concatenate([np.ravel(self.towels[i].body) for i in towels])
            self._pinned = (qpos, d.qpos[qpos].copy(), dof)
            self._held = (
                dof,
                body,
                m.dof_M0[dof].copy(),
                m.dof_armature[dof].copy(),
                m.body_invweight0[body].copy(),
                m.dof_invweight0[dof].copy(),
            )
            m.dof_M0[dof] += FROZEN_INERTIA
            m.dof_armature[dof] += FROZEN_INERTIA
            m.body_invweight0[body] = 0.0
            m.dof_invweight0[dof] = 0.0
        mujoco.mj_forward(m, d)

    def unfreeze(self) -> None:
        """Undo :meth:`freeze`."""
        m = self.model
        contype, conaffinity = self._unfrozen
        m.flex_contype[:] = contype
        m.flex_conaffinity[:] = conaffinity
        for i in self.frozen:
            m.body_gravcomp[self.towels[i].body] = 0.0
        if self._held is not None:
            dof, body, m0, armature, body_w, dof_w = self._held
            m.dof_M0[dof], m.dof_armature[dof] = m0, armature
            m.body_invweight0[body], m.dof_invweight0[dof] = body_w, dof_w
            self._held = None
        self.frozen = []
        self._pinned = None
        mujoco.mj_forward(m, self.data)

    def set_physics(self, physics: PhysicsConfig) -> None:
        """Switch the solver settings of the compiled model (same mesh, same state), e.g. to
        run the same pile under the reference and a fast configuration."""
        _write_options(self.model.opt, physics)
        self.cfg = dataclasses.replace(self.cfg, physics=physics)
        self.set_sleep(False)

    def set_sleep(self, enabled: bool) -> None:
        """Allow (or forbid) the pile to sleep, if the physics config has a sleep tolerance.

        Forbidding sleep wakes every sleeping tree at the next step; an island woken this way
        or by contact (the gripper, a falling towel) behaves as if it had been awake.
        """
        tol = self.cfg.physics.sleep_tolerance
        bit = int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        if enabled and tol is not None:
            self.model.opt.sleep_tolerance = tol
            self.model.opt.enableflags |= bit
        else:
            self.model.opt.enableflags &= ~bit

    @property
    def sleep_enabled(self) -> bool:
        return bool(self.model.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_SLEEP))

    def _active_vertices(self) -> np.ndarray:
        if not self.in_pile:
            return np.zeros((0, 3))
        return np.concatenate([self.vertices(i) for i in self.in_pile])

    def run_until_still(
        self,
        speed: float,
        window: float,
        min_time: float,
        max_time: float,
        towels: list[int] | None = None,
        on_chunk: Callable[[float, float], None] | None = None,
    ) -> tuple[bool, float]:
        """Step until every vertex of the given towels moves slower than ``speed`` on average
        over the last ``window`` seconds, i.e. ``|x(t) - x(t - window)| / window < speed``.

        Averaging over a window (rather than the instantaneous speed) ignores the contact
        chatter of a few vertices pinched between layers, which oscillate at a few cm/s
        without going anywhere, while any real motion of the pile is still caught.

        Returns (settled, simulated seconds spent).
        """
        ids = self.in_pile if towels is None else towels
        chunk = self.cfg.settle.check_every
        dt = self.model.opt.timestep
        lag = max(1, round(window / (chunk * dt)))
        history: collections.deque = collections.deque(maxlen=lag + 1)
        t0 = self.data.time
        while self.data.time - t0 < max_time - 0.5 * dt:
            self.step(chunk)
            history.append(self._positions(ids))
            elapsed = self.data.time - t0
            net = np.inf
            if len(history) == lag + 1:
                moved = np.linalg.norm(history[-1] - history[0], axis=1)
                net = float(moved.max(initial=0.0)) / (lag * chunk * dt)
            if on_chunk is not None:
                on_chunk(elapsed, net)
            if net < speed and elapsed >= min_time - 0.5 * dt:
                return True, elapsed
        return False, self.data.time - t0

    def _positions(self, ids: list[int]) -> np.ndarray:
        if not ids:
            return np.zeros((0, 3))
        return np.concatenate([self.vertices(i) for i in ids])

    def drop_all(self, progress: bool = False, on_towel: Callable[[], None] | None = None) -> None:
        """Drop every towel not yet in the pile, one by one: each is released once the
        previous one is slow; ``on_towel`` is called after each towel's drop (a checkpoint).

        With ``PhysicsConfig.intersection_free_drop`` the drops, and a settle after them,
        run under MuJoCo's intersection-free contact; :meth:`settle` then brings the pile to
        rest under the constraint contact."""
        s = self.cfg.settle
        self.set_sleep(False)
        bar = _progress(progress, total=len(self.towels), desc="dropping", unit="towel")
        with self.intersection_free():
            for i in range(len(self.towels)):
                if i in self.in_pile:
                    continue
                self.place(i, self.drop_pose(i))
                self.run_until_still(
                    s.drop_speed, s.drop_window, s.drop_min_time, s.drop_max_time, towels=[i]
                )
                bar.update(1)
                if on_towel is not None:
                    on_towel()
            if self.cfg.physics.intersection_free_drop:
                self.run_until_still(s.speed, s.duration, s.duration, s.max_time)
        bar.close()

    @contextlib.contextmanager
    def intersection_free(self):
        """Intersection-free contact inside the block, if configured
        (``PhysicsConfig.intersection_free_drop``): the towels' drops, and their hanging
        (``towelsim.sim.hang``), so a hung shape is one the drop's contact can start from.

        It is switched per flex (``mjModel.flex_ipc``, MuJoCo 4.2's per-flex ``contact/ipc``;
        the model-wide ``ipc`` flag is deprecated there): on for every towel inside the
        block, off after it, so the tries run under the constraint contact. A drop made
        this way is bit for bit the drop made under the model-wide flag (checked under
        MuJoCo 4.2.0 on a 3-towel pile)."""
        if not self.cfg.physics.intersection_free_drop:
            yield
            return
        flexes = [t.flex_id for t in self.towels]
        _set_ipc(self.model, flexes, True)
        self.monitor.max_iterations = self.cfg.physics.ipc_max_iterations
        try:
            yield
        finally:
            self.monitor.max_iterations = None
            _set_ipc(self.model, flexes, False)
            mujoco.mj_forward(self.model, self.data)

    def settle(self, progress: bool = False) -> dict:
        """Run until the pile is at rest; returns and stores the settle record."""
        s = self.cfg.settle
        bar = _progress(progress, total=round(s.max_time, 2), desc="settling", unit="sim s")
        last = [0.0]

        def report(elapsed: float, vmax: float) -> None:
            bar.update(round(elapsed - last[0], 3))
            last[0] = elapsed
            bar.set_postfix(net_speed=f"{vmax:.3f} m/s")

        wall = time.perf_counter()
        self.set_sleep(False)
        settled, sim_time = self.run_until_still(
            s.speed, s.duration, s.duration, s.max_time, on_chunk=report
        )
        self.set_sleep(settled)
        bar.close()
        self.settle_info = {
            "settled": settled,
            "settle_sim_time": round(sim_time, 4),
            "settle_wall_time": round(time.perf_counter() - wall, 3),
            "max_vertex_speed": float(self.vertex_speeds().max(initial=0.0)),
            "pile_height": round(self.pile_top() - self.layout.support_height, 4),
        }
        return self.settle_info


def _progress(enabled: bool, **kwargs):
    from tqdm.auto import tqdm

    if kwargs.get("unit") == "sim s":
        # simulated time against its cap: a pile at rest ends long before it, so no ETA
        # (it would count down to the cap); elapsed wall time only
        kwargs["bar_format"] = "{desc}: {n:.2f} sim s (at most {total:.0f}) [{elapsed}{postfix}]"
    return tqdm(disable=not enabled or not sys.stderr.isatty(), leave=False, **kwargs)


def settle_pile(
    scene: TowelScene, progress: bool = False, checkpoint: str | Path | None = None
) -> TowelScene:
    """Drop all the scene's towels one by one and settle the pile (``towelsim.world.make_pile``
    builds the scene and calls this).

    The pile is returned as :meth:`TowelScene.load` would give it back (its state, forwarded):
    right after the last step, the positions-derived quantities the camera renders would
    still be one step behind the state, and a pile saved and loaded (a checkpoint, a shared
    pile) would then take a different first picture than the same pile kept in memory.

    ``checkpoint`` (an ``.npz`` path) makes a long drop resumable: the pile is saved there
    (:meth:`TowelScene.save`) after each towel's drop and once settled, and a
    call that finds the file goes on from it: from the next towel, bit for bit the drop an
    uninterrupted call makes, or, if the pile had settled, returns it as saved. The file is
    the caller's to delete. ``settle_info["total_wall_time"]`` then counts the wall time of
    the earlier calls too (``resumed_wall_time``).

    Bit for bit needs one number besides the state: an uninterrupted drop places the next
    towel above the pile top it reads from positions one step behind the state (nothing
    forwards it between drops), and a loaded state is forwarded; so the checkpoint keeps that
    top (``settle_info["drop_top"]``) and the resumed drop starts from it.
    """
    wall = time.perf_counter()
    prior = 0.0
    if checkpoint is not None:
        Path(checkpoint).parent.mkdir(parents=True, exist_ok=True)
    if checkpoint is not None and Path(checkpoint).exists():
        scene.load(checkpoint)
        if "settled" in scene.settle_info:  # saved once settled: the pile as it was,
            # all of its wall time spent by earlier calls
            scene.settle_info["resumed_wall_time"] = scene.settle_info["total_wall_time"]
            return scene
        prior = float(scene.settle_info.get("resumed_wall_time", 0.0))
        scene.drop_top = scene.settle_info.get("drop_top")

    def save() -> None:
        scene.settle_info["resumed_wall_time"] = round(prior + time.perf_counter() - wall, 3)
        scene.settle_info["drop_top"] = scene.pile_top()
        scene.save(checkpoint)

    scene.drop_all(progress=progress, on_towel=None if checkpoint is None else save)
    scene.drop_top = None  # not consumed if the drop was resumed after its last towel
    drop_sim = scene.data.time
    info = scene.settle(progress=progress)
    info["drop_sim_time"] = round(drop_sim, 4)
    info["total_wall_time"] = round(prior + time.perf_counter() - wall, 3)
    if prior:
        info["resumed_wall_time"] = round(prior, 3)
    scene.restore(scene.snapshot())
    if checkpoint is not None:
        scene.save(checkpoint)
    return scene


def _config_text(cfg: SceneConfig) -> str:
    """``repr(cfg)`` as saved states record it: ``arm``, ``hang``, ``top_layer`` and
    ``bending_correction`` (added after states were first saved) appear only when set, so
    a state saved before them loads under their defaults."""
    text = repr(cfg)
    for suffix in (
        ", bending_correction=False)",
        ", top_layer=None)",
        ", hang=None)",
        ", arm=None)",
    ):  # added since
        if text.endswith(suffix):
            text = text[: -len(suffix)] + ")"
    return text


def _signature_mismatch(path, saved: str, ours: str) -> str:
    """Why a saved state does not load here; a MuJoCo version alone is named as such."""
    old = dict(part.split("=", 1) for part in saved.split("|")[1:] if "=" in part)
    new = dict(part.split("=", 1) for part in ours.split("|")[1:] if "=" in part)
    same_scene = saved.split("|")[0] == ours.split("|")[0]
    differ = [k for k in new if old.get(k) != new[k]]
    if same_scene and differ == ["mujoco"]:
        return (
            f"{path}: saved under MuJoCo {old.get('mujoco')}, and this is MuJoCo "
            f"{new['mujoco']}; a saved state loads only under the MuJoCo that wrote it "
            f"(to go on from it: {install_hint(old.get('mujoco'))}; this one pins its MuJoCo)"
        )
    return f"{path}: saved for another scene ({saved}), not {ours}"
