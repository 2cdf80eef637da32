"""Towel configurations whose grasp outcome is known: used by the tests and the README strips.

* :func:`lay_flat` — a towel flat on the support: a grasp at its centre lifts nothing.
* :func:`lay_folded` — towels stacked and folded together about the line x = 0 (the rolled
  crease stands ~3 cm): a grasp on the crease, closing across it, lifts all of them.
"""

from __future__ import annotations

import numpy as np

from towelsim.sim.crumple import CrumpleConfig, fold
from towelsim.sim.scene import TowelScene
from towelsim.world import build_scene

#: top-down approach, fingers closing along world x (across a crease along y)
DOWN, ACROSS = (0.0, 0.0, -1.0), (1.0, 0.0, 0.0)


def _rest_height(scene: TowelScene) -> float:
    return scene.layout.support_height + scene.kind.radius + 0.001


def lay_flat(scene: TowelScene, towel: int = 0) -> None:
    """Put a towel flat on the support, centred, and settle."""
    flat = scene.towels[towel].flat
    scene.place(towel, np.column_stack([flat, np.full(len(flat), _rest_height(scene))]))
    scene.settle()


def lay_folded(scene: TowelScene, towels: list[int]) -> None:
    """Stack the towels one layer gap apart, fold them together about x = 0, settle."""
    gap = CrumpleConfig().layer_gap * scene.kind.thickness
    layers = [
        np.column_stack([scene.towels[i].flat, np.full(len(scene.towels[i].flat), k * gap)])
        for k, i in enumerate(towels)
    ]
    edge = scene.cfg.mesh_spacing
    stack = fold(np.concatenate(layers), None, CrumpleConfig(), gap, edge, angle=0.0, offset=0.0)
    stack[:, 2] += _rest_height(scene)
    start = 0
    for layer, i in zip(layers, towels, strict=True):
        scene.place(i, stack[start : start + len(layer)])
        start += len(layer)
    scene.settle()


def crease_edge(scene: TowelScene) -> np.ndarray:
    """The outer edge of the rolled crease: the largest x near y = 0, at the crease top."""
    band = _band(scene)
    return np.array([band[:, 0].max(), 0.0, band[:, 2].max()])


def crease_apex(scene: TowelScene) -> np.ndarray:
    """The top of the rolled crease near y = 0."""
    band = _band(scene)
    return band[np.argmax(band[:, 2])] * [1.0, 0.0, 1.0]


def _band(scene: TowelScene) -> np.ndarray:
    v = np.concatenate([scene.vertices(i) for i in scene.in_pile])
    return v[np.abs(v[:, 1]) < 0.03]


#: The known cases by name: (towels, how they are laid, where the grasp goes, GN expected).
CASES: dict[str, tuple[int, str, int]] = {
    "fold": (1, "fold", 1),
    "flat": (1, "flat", 0),
    "two_fold": (2, "fold", 2),
}


def case_scene(name: str, mesh_spacing: float = 0.03) -> tuple[TowelScene, np.ndarray]:
    """A table scene (square towels, the robot beside it) laid out as known case ``name``,
    and the grasp point of the case (top-down, closing across x: :data:`DOWN`,
    :data:`ACROSS`).

    The cases are made for the default 3 cm mesh. On a 5 cm mesh the single fold's rolled
    crease sits near x = -5 cm and :func:`crease_edge` (the largest x at the crease's
    height) points at the air above the flat half, so that grasp closes on nothing."""
    from towelsim.sim.scene import SceneConfig

    if name not in CASES:
        from towelsim.errors import ConfigError

        raise ConfigError(f"unknown known case {name!r}; choose from {sorted(CASES)}")
    towels, layout, _ = CASES[name]
    cfg = SceneConfig(
        scene="table",
        towel="square_towel",
        num_towels=towels,
        robot=True,
        mesh_spacing=mesh_spacing,
    )
    scene = build_scene(cfg)
    if layout == "flat":
        lay_flat(scene)
        return scene, np.array([0.0, 0.0, scene.layout.support_height + 0.003])
    lay_folded(scene, list(range(towels)))
    return scene, crease_edge(scene) if towels == 1 else crease_apex(scene)


def run_case(name: str, pick=None, mesh_spacing: float = 0.03):
    """Lay out known case ``name`` and grasp it once (``pick``: a
    :class:`~towelsim.robot.grasp.PickConfig`, no re-settle by default); the
    :class:`~towelsim.robot.grasp.PickResult`."""
    import dataclasses

    from towelsim.robot.grasp import PickConfig, Picker

    pick = pick or PickConfig()
    scene, point = case_scene(name, mesh_spacing)
    return Picker(scene, dataclasses.replace(pick, resettle=False)).pick(point, DOWN, ACROSS)
