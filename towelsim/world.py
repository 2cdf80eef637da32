"""The world composed in one place: the arena and towels, the camera and the arm joined.

A scene's settings (``SceneConfig``) are resolved once (:func:`resolve`: the layout, the
towel kind and its mesh, the arm's settings, the camera) into a :class:`World`, and the
MuJoCo model is composed where the parts meet (:func:`compose`), as dm_control's composer
attaches entities to an arena:

* the arena and the parked towels from ``towelsim.sim`` (``build_spec``);
* the D435 camera from ``towelsim.sensing`` (``add_camera``);
* with ``robot``, the pedestal, the UR5e and its gripper from ``towelsim.robot``
  (``attach_robot``) and the pinch model's binding pool (``add_binding_pool``: one inactive
  equality per towel vertex and finger).

``towelsim.sim`` imports neither the robot nor the camera: a :class:`TowelScene` is handed
the composed model (``towelsim.sim.scene.Composed``). :func:`build_scene` and
:func:`make_pile` are the ways in; the compiled model is the one the scene always had
(same parts in the same order).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from towelsim.robot import names as rn
from towelsim.robot.arm import RobotConfig, RobotHandle, attach_robot, compile_spec, robot_config
from towelsim.robot.pinch import add_binding_pool
from towelsim.sensing.sensor import add_camera
from towelsim.sim.layouts import Layout, get_layout
from towelsim.sim.scene import (
    Composed,
    SceneConfig,
    TowelScene,
    build_spec,
    settle_pile,
    towel_name,
)
from towelsim.sim.towels import TowelKind, get_towel_kind


@dataclasses.dataclass(frozen=True)
class World:
    """A scene's settings resolved once: what every part is built from.

    Attributes:
        cfg: the settings as given.
        layout: the scene's layout (basket or table: support, drop region, camera mount).
        kind: the towel kind.
        grid: vertices of a towel's grid (nx, ny) at ``cfg.mesh_spacing`` (the top layer's
            towels, ``cfg.top_layer``, have their own).
        robot: the arm's settings (``cfg.arm``, or the layout's default), ``None`` without it.
    """

    cfg: SceneConfig
    layout: Layout
    kind: TowelKind
    grid: tuple[int, int]
    robot: RobotConfig | None

    @property
    def towel_bodies(self) -> list[str]:
        """The vertex bodies of every towel, in towel order (``<towel>_<k>``)."""
        return [
            f"{towel_name(i)}_{k}"
            for i in range(self.cfg.num_towels)
            for k in range(int(np.prod(self.kind.grid_count(self.cfg.spacing_of(i)))))
        ]


def resolve(cfg: SceneConfig) -> World:
    """Resolve ``cfg`` (validated) into a :class:`World`."""
    cfg.validate()
    layout = get_layout(cfg.scene)
    kind = get_towel_kind(cfg.towel)
    arm = None
    if cfg.robot:
        arm = cfg.arm if cfg.arm is not None else robot_config(layout)
    return World(cfg, layout, kind, kind.grid_count(cfg.mesh_spacing), arm)


def compose(cfg: SceneConfig) -> Composed:
    """The scene's model: arena and towels, camera, and the arm with its bindings."""
    world = resolve(cfg)
    spec = build_spec(cfg, world.layout, world.kind)
    add_camera(spec, world.layout)
    handle = None
    if world.robot is not None:
        attach_robot(spec, world.layout, world.robot)
        prefix = world.robot.prefix if cfg.arm is not None else rn.PREFIX
        fingers = (rn.scoped(rn.LEFT_FINGER, prefix), rn.scoped(rn.RIGHT_FINGER, prefix))
        add_binding_pool(spec, fingers, world.towel_bodies)
    model = compile_spec(spec)
    if world.robot is not None:
        handle = RobotHandle(model, world.robot.prefix)
    return Composed(
        spec=spec,
        model=model,
        robot=handle,
        robot_config=world.robot,
        compile=compile_spec,
        compose=compose,
        layout=world.layout,
        kind=world.kind,
    )


def build_scene(cfg: SceneConfig) -> TowelScene:
    """A scene composed from ``cfg``, its towels parked, the arm (if any) at stand-by."""
    return TowelScene(cfg, compose(cfg))


def make_pile(cfg: SceneConfig, progress: bool = False, checkpoint=None) -> TowelScene:
    """Build a scene, drop all its towels one by one and settle the pile
    (``towelsim.sim.scene.settle_pile``; ``checkpoint``, a path, makes the drop resumable)."""
    return settle_pile(build_scene(cfg), progress=progress, checkpoint=checkpoint)
