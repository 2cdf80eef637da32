"""One spec, one builder: every setting of a pick stack in one tree, built in one place.

A :class:`StackSpec` nests everything a try depends on: the scene (layout, towel kind,
pile size, pile seed, mesh, pre-deformation, physics, settling), the pick (motion, GN
reading, grasp model and its pinch), the sensor (D435 mode and noise), the planner and its
overrides, and the replanning around unreachable grasps. :meth:`StackSpec.from_preset`
fills it from a physics preset (``towelsim.presets``) the way every command does, and
:func:`build` turns it into the running stack (scene, picker, runner)::

    from towelsim.runs.stack import StackSpec, build
    spec = StackSpec.from_preset("fast", scene="table", towel="square_towel",
                                 num_towels=3, seed=0, planner="convex_wrinkle")
    stack = build(spec)                      # drops and settles the pile
    record = stack.runner.one_try(0)

``towelsim pick``, ``towelsim reproduce``/``compare`` (through ``towelsim.runs.experiment``),
the Gymnasium environment and the studies build through it. :meth:`StackSpec.tree` is the
*resolved* tree: the spec plus the data its names stand for (the towel kind's material,
the layout, the robot's mount, the planner's whole config), JSON-ready. A run's identity
holds it, so a resumed run whose code resolves any setting differently is refused
(``towelsim.runs.campaign``) instead of mixing two settings into one run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Any

import numpy as np

from towelsim.errors import ConfigError
from towelsim.robot.grasp import PickConfig
from towelsim.runs.replan import ReplanConfig
from towelsim.sensing.outputs import jsonable
from towelsim.sensing.sensor import D435Config
from towelsim.sim.scene import SceneConfig


def settings_dict(obj: Any) -> Any:
    """``dataclasses.asdict`` less the fields declared with ``repr=False``: settings that
    change no result, only when to give up (``PhysicsConfig.ipc_max_iterations``). A run's
    identity (``towelsim.runs.campaign.identity``) and its settings tree leave them out, as
    a saved state's signature (the config's ``repr``) does, so that a run begun before such
    a setting existed, or under another value of it, resumes."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {
            f.name: settings_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.repr
        }
    if isinstance(obj, (list, tuple)):
        return type(obj)(settings_dict(v) for v in obj)
    if isinstance(obj, dict):
        return {k: settings_dict(v) for k, v in obj.items()}
    return obj


@dataclasses.dataclass(frozen=True)
class StackSpec:
    """Every setting of a pick stack (see the module docstring).

    Attributes:
        scene: the scene and its pile (``SceneConfig``; ``robot`` is set for a stack
            that picks).
        pick: how a grasp is executed and scored (``PickConfig``, grasp model included).
        sensor: the D435's mode and noise model.
        planner: a registered planner name (``towelsim.planners.names()``), or ``None``
            for a stack driven by actions (the Gymnasium environment).
        planner_overrides: planner config fields changed from the registered defaults.
        replan: what a try does with a grasp the arm cannot execute.
        preset: the name of the physics preset the spec was filled from ("" if none);
            informational: the settings themselves are in ``scene`` and ``pick``.
    """

    scene: SceneConfig
    pick: PickConfig = dataclasses.field(default_factory=PickConfig)
    sensor: D435Config = dataclasses.field(default_factory=D435Config)
    planner: str | None = None
    planner_overrides: dict[str, Any] = dataclasses.field(default_factory=dict)
    replan: ReplanConfig = dataclasses.field(default_factory=ReplanConfig)
    preset: str = ""

    @classmethod
    def from_preset(
        cls,
        preset=None,
        *,
        scene: str,
        towel: str,
        num_towels: int,
        seed: int,
        grasp_model: str | None = None,
        planner: str | None = None,
        planner_overrides: dict[str, Any] | None = None,
        sensor: D435Config | None = None,
        replan: ReplanConfig | None = None,
        robot: bool = True,
        arm=None,
        generator: str | None = None,
    ) -> StackSpec:
        """The spec of a preset (a name, a ``Preset`` or ``None`` for the default) for
        one pile; ``arm`` is the robot's ``RobotConfig`` (``None``: the scene's default
        mount and gripper), ``generator`` how its towels are crumpled
        (``towelsim.presets.GENERATORS``; ``None``: the preset's), the rest of the
        arguments as in the attributes."""
        from towelsim.presets import get_preset

        p = get_preset(preset)
        spec = cls(
            scene=p.scene_config(
                generator,
                scene=scene,
                towel=towel,
                num_towels=num_towels,
                seed=seed,
                robot=robot,
                arm=arm,
            ),
            pick=p.pick_config(grasp_model),
            sensor=sensor or D435Config(),
            planner=planner,
            planner_overrides=dict(planner_overrides or {}),
            replan=replan or ReplanConfig(),
            preset=p.name,
        )
        spec.validate()
        return spec

    def with_seed(self, seed: int) -> StackSpec:
        """The same stack on the pile of another seed."""
        return dataclasses.replace(self, scene=dataclasses.replace(self.scene, seed=seed))

    def validate(self) -> None:
        """Check every part before anything is built (a typed ``ConfigError``)."""
        self.scene.validate()
        self.pick.validate()
        if self.planner is not None:
            from towelsim import planners

            planners.get(self.planner, **self.planner_overrides)  # name and overrides
        elif self.planner_overrides:
            raise ConfigError("planner_overrides without a planner")

    def tree(self, seed: bool = True) -> dict:
        """The resolved settings, JSON-ready (tuples as lists): this spec, plus the towel
        kind's material, the layout, the robot's mount and the planner's whole config.
        ``seed=False`` leaves the pile seed out (what the experiments of one run share)."""
        from towelsim import planners
        from towelsim.robot.arm import robot_config
        from towelsim.sim.layouts import get_layout
        from towelsim.sim.towels import get_towel_kind

        tree: dict[str, Any] = settings_dict(self)
        tree["towel_kind"] = settings_dict(get_towel_kind(self.scene.towel))
        tree["layout"] = settings_dict(get_layout(self.scene.scene))
        if self.scene.robot:
            arm = self.scene.arm or robot_config(self.scene.scene)
            tree["robot"] = settings_dict(arm)
        if self.planner is not None:
            config = planners.default_config(self.planner)
            tree["planner_config"] = settings_dict(
                dataclasses.replace(config, **self.planner_overrides)
            )
        if not seed:
            del tree["scene"]["seed"]
        return json.loads(json.dumps(tree, default=jsonable))

    def digest(self, seed: bool = True) -> str:
        """A short hash of :meth:`tree` (16 hex digits)."""
        text = json.dumps(self.tree(seed), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def differences(a: dict, b: dict, prefix: str = "") -> list[str]:
    """The dotted paths of the leaves where two trees differ (``scene.physics.timestep``)."""
    out = []
    for key in sorted(set(a) | set(b)):
        path = f"{prefix}{key}"
        x, y = a.get(key, "<absent>"), b.get(key, "<absent>")
        if isinstance(x, dict) and isinstance(y, dict):
            out += differences(x, y, path + ".")
        elif x != y:
            out.append(path)
    return out


@dataclasses.dataclass
class Stack:
    """A built stack: the scene with its pile, the picker, and (with a planner) the
    runner that makes tries (``stack.runner.one_try(k)``)."""

    spec: StackSpec
    scene: Any
    picker: Any
    runner: Any = None

    def close(self) -> None:
        """Release the runner's GL context now rather than at garbage collection."""
        if self.runner is not None:
            self.runner.camera.close()


def build(
    spec: StackSpec,
    scene=None,
    rng: np.random.Generator | None = None,
    progress: bool = False,
    planner=None,
) -> Stack:
    """Build the stack of ``spec``.

    Args:
        spec: the settings.
        scene: a ``TowelScene`` of ``spec.scene`` already holding its pile (a shared pile,
            a checkpoint loaded); ``None`` drops and settles the pile (``make_pile``).
        rng: the camera-noise generator (default: seeded from the pile seed).
        progress: show the pile's drop and settle progress.
        planner: a planner object (``plan(cloud, camera) -> Grasp | NoGrasp``) to run
            instead of ``spec.planner``'s registered one; ``spec.planner`` then only names
            it in the records (a planner not registered is not part of a run's recorded
            settings: register it, ``towelsim.planners.register``, for runs that resume).
    """
    from towelsim.robot.grasp import Picker
    from towelsim.runs.trial import TrialRunner
    from towelsim.world import make_pile

    spec.validate()
    if scene is None:
        scene = make_pile(spec.scene, progress=progress)
    elif scene.cfg != spec.scene:
        raise ConfigError("build(): the scene given was built from another SceneConfig")
    picker = Picker(scene, spec.pick)
    runner = None
    if planner is not None or spec.planner is not None:
        from towelsim import planners

        if planner is None:
            planner = planners.get(spec.planner, **spec.planner_overrides)
        runner = TrialRunner(
            scene,
            spec.planner or getattr(planner, "name", type(planner).__name__),
            camera=spec.sensor,
            rng=rng,
            picker=picker,
            replan=spec.replan,
            planner=planner,
        )
    return Stack(spec, scene, picker, runner)
