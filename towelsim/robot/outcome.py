"""Scoring a pick try the paper's way: GN = the number of towels grasped (Tables 1–6).

Definition (towelsim, the default: :func:`carried_towels`). The paper moves what the gripper
holds to another basket (its Figure 1i) and counts the towels picked. After the lift the
gripper carries what it holds to the scene's ``carry_point`` (beside the support, out of the
pile's footprint) and holds still there for ``hold_time`` (1 s by default). A towel is
*carried* when

* its centroid lies outside the pile's footprint (the x-y bounding box of the pile before
  the try),
* it touches nothing of the scene (support, container, floor), and
* it touches no towel that is not carried (computed as a fixed point),

so a clump that came up together counts every towel in it (GN ≥ 2), and a towel dragged
along the support or still lying on the pile counts none; one that moved more than
``drag_distance`` without being carried is recorded as *dragged*. GN is the number of carried
towels.

The earlier reading, kept as :func:`lifted_towels` (``GNConfig(carry=False)``), reads GN
above the pile right after the lift and hold: a towel is *lifted* when its lowest vertex is
more than ``margin`` above

* the support surface (basket floor or table top), and
* the highest vertex of every towel that is not lifted (the remaining pile),

computed as a fixed point: start from the towels clear of the support, drop those that are
not clear of the rest, repeat. A towel hanging from a grasped towel counts (it was carried
along, GN = 2 in the paper); a towel dragged but still resting on the pile does not. GN is
the number of lifted towels; the paper's tables use GN = 0, 1, 2 (2 meaning "2 or more"),
and a try *succeeds* iff GN = 1.

The failure classes record why a try did not give GN = 1; they are assigned by the grasp
execution (``towelsim.robot.grasp``), this module only defines them.
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Sequence

import numpy as np


class Failure(str, enum.Enum):
    """Why a try was not a success (GN = 1)."""

    NONE = "none"  # success
    EMPTY_GRASP = "empty_grasp"  # closed on nothing that came up (GN = 0)
    SLIPPED = "slipped"  # a towel was held after closing but fell during lift or hold
    DOUBLE_GRASP = "double_grasp"  # GN >= 2
    UNREACHABLE = "unreachable"  # IK could not reach the pre-grasp or grasp pose
    NO_GRASP = "no_grasp"  # the planner returned NoGrasp
    UNSTABLE = "unstable"  # the simulation diverged (counted, scene reset)


@dataclasses.dataclass(frozen=True)
class GNConfig:
    """Parameters of the GN decision.

    Attributes:
        margin: clearance (m) a lifted towel must have over the support and the pile
            (``carry=False`` only).
        hold_time: seconds the gripper holds still before GN is read.
        carry: carry what is held to the scene's carry point and read GN there
            (:func:`carried_towels`); ``False`` reads it above the pile after the lift
            (:func:`lifted_towels`, the reading of the runs before the pinch model).
            ``None`` (the default): carry under the pinch model, read in place under the
            contact model, whose behaviour and reading stay as they were.
        drag_distance: a towel not carried whose centroid moved farther than this (m)
            during the try is recorded as dragged.
    """

    margin: float = 0.02
    hold_time: float = 1.0
    carry: bool | None = None
    drag_distance: float = 0.05


def lifted_towels(
    towel_vertices: Sequence[np.ndarray], support_height: float, margin: float = 0.02
) -> list[int]:
    """Indices of the lifted towels (see the module docstring for the definition).

    Args:
        towel_vertices: one (nvert, 3) world-position array per towel in the scene.
        support_height: z of the basket floor or table top.
        margin: required clearance in metres.
    """
    low = np.array([v[:, 2].min() for v in towel_vertices])
    high = np.array([v[:, 2].max() for v in towel_vertices])
    lifted = low > support_height + margin
    while True:
        rest_top = high[~lifted].max(initial=support_height)
        still = lifted & (low > rest_top + margin)
        if np.array_equal(still, lifted):
            return [int(i) for i in np.flatnonzero(lifted)]
        lifted = still


def carried_towels(
    towel_vertices: Sequence[np.ndarray],
    footprint: tuple[np.ndarray, np.ndarray],
    grounded: set[int],
    touching: set[tuple[int, int]],
) -> list[int]:
    """Indices of the carried towels (see the module docstring for the definition).

    Args:
        towel_vertices: one (nvert, 3) world-position array per towel of the pile.
        footprint: (lo, hi) x-y corners of the pile's footprint before the try.
        grounded: towels touching the scene (support, container, floor).
        touching: pairs of towels in contact with each other.
    """
    lo, hi = (np.asarray(c, dtype=float)[:2] for c in footprint)
    centre = np.array([v[:, :2].mean(axis=0) for v in towel_vertices]).reshape(-1, 2)
    inside = np.all((centre >= lo) & (centre <= hi), axis=1)
    carried = {i for i in range(len(towel_vertices)) if not inside[i] and i not in grounded}
    while True:
        held_by_pile = {a for a, b in touching if a in carried and b not in carried}
        held_by_pile |= {b for a, b in touching if b in carried and a not in carried}
        if not held_by_pile:
            return sorted(carried)
        carried -= held_by_pile


def footprint(towel_vertices: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The x-y bounding box (lo, hi) of a pile's towels."""
    if not towel_vertices:
        return np.full(2, np.inf), np.full(2, -np.inf)
    xy = np.concatenate([v[:, :2] for v in towel_vertices])
    return xy.min(axis=0), xy.max(axis=0)


def gn_column(gn: int) -> int:
    """The table column of a GN value: 0, 1, or 2 (for 2 or more)."""
    return min(int(gn), 2)
