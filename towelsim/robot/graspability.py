"""Ground truth of a planned grasp, by geometry: would the pads close on cloth, and whose?

A grasp (position, approach, closing direction, opening) is labelled on a settled pile
*without running the robot*: the pads are put where the pick would put them (the TCP
``PickConfig.depth`` past the grasp point, stopping above the support, as
``towelsim.robot.grasp.Picker`` does), open to the grasp's width, and the pinch model's
capture test (``towelsim.robot.capture``: the cloth triangles against the box between the
pads' inner faces, above their tips) says which towels lie between them. One towel is a
``hit``, two or more a ``double``, none a ``miss``.

This is the label of the undisturbed pile: the pads are not simulated pressing into it.
The close study (``experiments/studies/close_study.py``) measured that in the simulation the
cloth goes down with the pad tips during the descent, so a label of the undisturbed pile
is an upper bound of what the pinch model catches. Measured on the close study's five
5-towel ``coarse`` table piles, first grasp of both planners (10 grasps): this label says
``double`` for all 10 (the tips end 10 mm into the pile, and the top 10 mm of a pile of
2.5 mm towels holds several of them), while the tries caught cloth once (one GN = 1, nine
empty grasps). A label that predicts the pinch model's outcome has to model the pile's
give under the descending pads (a simulated descent, then this test as the close begins:
2 of 30 in the close study), not the pile as it lies.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from towelsim.robot.capture import PinchBox, capture
from towelsim.robot.grasp import PickConfig, tcp_target

#: the labels, in the paper's terms (GN = 1, GN >= 2, GN = 0)
HIT, DOUBLE, MISS = "hit", "double", "miss"


@dataclasses.dataclass(frozen=True)
class GraspLabel:
    """Which towels a grasp's pads would close on (ids, ascending) and the label."""

    towels: tuple[int, ...]

    @property
    def outcome(self) -> str:
        n = len(self.towels)
        return MISS if n == 0 else HIT if n == 1 else DOUBLE


def pad_box(width: float, margin: float = 0.0) -> PinchBox:
    """The space between the open pads (TCP frame), ``width`` apart, widened by ``margin``
    (the cloth's collision radius) across the closing axis; the pads' size is the gripper
    asset's (``towelsim.robot.arm``)."""
    from towelsim.robot.arm import PAD_HALF_WIDTH, PAD_LENGTH

    half = 0.5 * float(width)
    return PinchBox(-half, half, PAD_HALF_WIDTH, PAD_LENGTH).widened(margin)


def grasp_frame(tcp: np.ndarray, approach, closing) -> np.ndarray:
    """The TCP frame's rotation (columns: closing, approach x closing, approach)."""
    z = np.asarray(approach, dtype=float)
    z = z / np.linalg.norm(z)
    x = np.asarray(closing, dtype=float)
    x = x - (x @ z) * z
    x = x / np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def label_grasp(
    scene, position, approach, closing, width: float, pick: PickConfig | None = None
) -> GraspLabel:
    """The label of one grasp on ``scene``'s pile as it lies (see the module docstring)."""
    pick = pick or PickConfig()
    tcp = tcp_target(position, approach, pick, scene.layout.support_height)
    rotation = grasp_frame(tcp, approach, closing)
    return GraspLabel(
        tuple(towels_between(scene, tcp, rotation, pad_box(width, scene.kind.radius)))
    )


def label_depths(
    scene, position, approach, closing, width: float, depths, pick: PickConfig | None = None
) -> dict[float, GraspLabel]:
    """The labels of one grasp with the pad tips ``depth`` past the grasp point, for each
    of ``depths`` (metres; each stopped above the support as the pick stops it): how deep
    the pads may go before they hold a second towel, or reach any cloth."""
    pick = pick or PickConfig()
    triangles = pile_triangles(scene)
    labels = {}
    for depth in depths:
        at = dataclasses.replace(pick, depth=float(depth))
        tcp = tcp_target(position, approach, at, scene.layout.support_height)
        rotation = grasp_frame(tcp, approach, closing)
        box = pad_box(width, scene.kind.radius)
        labels[float(depth)] = GraspLabel(tuple(_between(triangles, tcp, rotation, box)))
    return labels


def pile_triangles(scene) -> dict[int, np.ndarray]:
    """The world triangles (n, 3, 3) of each towel of the pile, frozen ones left out."""
    return {
        int(i): scene.vertices(i)[scene.triangles(i)]
        for i in sorted(scene.in_pile)
        if i not in scene.frozen
    }


def towels_between(scene, tcp, rotation, box: PinchBox) -> list[int]:
    """The towels of the pile (frozen ones left out) whose triangles cross ``box``, the
    space between pads at ``tcp`` with the frame ``rotation`` (the capture test alone:
    nothing is bound)."""
    return _between(pile_triangles(scene), tcp, rotation, box)


def _between(triangles: dict[int, np.ndarray], tcp, rotation, box: PinchBox) -> list[int]:
    return [i for i, world in triangles.items() if capture((world - tcp) @ rotation, box).any()]
