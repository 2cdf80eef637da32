"""Replanning around a grasp the arm cannot execute: the rule and the cloud it leaves.

MuJoCo-free (numpy only), so configs that name the rule (``TowelPickConfig``) import no
simulator. The try that applies it is ``towelsim.runs.trial.PickTry``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from towelsim.errors import ConfigError


@dataclasses.dataclass(frozen=True)
class ReplanConfig:
    """What a try does when the planner's grasp cannot be executed (``unreachable``).

    The paper does not say; its robot picks from a basket whose walls a top-down gripper
    cannot go down beside. Without replanning, a towel lying against a wall makes the
    planners choose the same spot try after try. So the points within
    ``exclusion_radius`` of the rejected grasp's approach axis are removed from the cloud
    and the planner is asked again, at most ``max_replans`` times. The palm is 13 × 5 cm:
    each new grasp lies at least its short side away from the rejected one, and four
    replans reach past the 6.5 cm that the palm's long half needs from a wall.

    Attributes:
        max_replans: grasps the planner may be asked for after the first (0: none).
        exclusion_radius: metres around each rejected grasp's approach axis.
    """

    max_replans: int = 4
    exclusion_radius: float = 0.05

    def __post_init__(self) -> None:
        if self.max_replans < 0 or self.exclusion_radius <= 0:
            raise ConfigError(
                "ReplanConfig needs max_replans >= 0 and exclusion_radius > 0, got "
                f"{self.max_replans} and {self.exclusion_radius}"
            )


def without_axis(cloud: np.ndarray, camera, grasp, radius: float) -> np.ndarray:
    """``cloud`` (camera frame) without the points within ``radius`` of the grasp's approach
    axis (a line through ``grasp.position`` along ``grasp.approach``, in the world)."""
    return cloud[off_axis_distance(cloud, camera, grasp) >= radius]


def off_axis_distance(cloud: np.ndarray, camera, grasp) -> np.ndarray:
    """Distance (m) of every point of ``cloud`` (camera frame, ``camera`` its pose) from
    the grasp's approach axis."""
    rel = camera.to_world(cloud) - grasp.position
    along = rel @ grasp.approach
    return np.linalg.norm(rel - along[:, None] * grasp.approach, axis=1)
