"""Crumpling by a hanging grasp: hold a towel by one point, let it hang, drop it.

The way cloth benchmarks make a crumpled cloth (SoftGym's cloth tasks, DeformableRavens'
bags and cloths, the cloth-folding literature): pick the cloth up by a random point, let it
hang and swing to rest, and let it go. The folds are made by the physics of the cloth
itself, not drawn: a towel hanging from a corner falls as a curtain that buckles where it
lands, one held by its middle folds over its own holding point.

Each towel of a pile is hung in a one-towel copy of the scene's model (the same towel
kind, mesh, solver and contact as the drop, nothing else to collide with: the pile is not
stepped while a towel hangs). It starts from today's isometric pre-deformation
(:mod:`towelsim.sim.crumple`), turned so that its held vertex is on top and the rest of it
hangs below, tilted by a seeded angle out of the vertical so that it swings; the held
vertex is kept in place after every step until every vertex is at rest (or ``max_time``).
The hanging shape, turned about the vertical by a seeded yaw, is what
:meth:`towelsim.sim.scene.TowelScene.drop_pose` releases over the pile, its lowest point
``drop_clearance`` above the pile's top.

The held vertex, the tilt and the yaw come from the pile's one generator, so a seed gives
the same pile bit for bit (MuJoCo is deterministic on one machine).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math

import mujoco
import numpy as np

from towelsim.errors import ConfigError


@dataclasses.dataclass(frozen=True)
class HangConfig:
    """How a towel hangs before it is dropped.

    Attributes:
        max_time: the longest a towel hangs (simulated seconds); it hangs until at rest.
        speed: at rest when no vertex moves faster than this on average over ``window``
            (m/s), as :meth:`TowelScene.run_until_still` tests it.
        window: the averaging window of the rest test (s).
        min_time: it hangs at least this long (s).
        max_tilt: the hanging towel starts tilted out of the vertical by up to this angle
            (radians, uniform), so that it swings.
        clearance: how far above the support the towel hangs at its lowest (m): the held
            vertex is this, plus the towel's diagonal stretched by 10 %, above it, so a
            towel hanging from any vertex touches nothing.
        intersection_free: hang under the contact the towels drop under (MuJoCo's
            intersection-free contact where ``PhysicsConfig.intersection_free_drop`` is
            set), so that the drop starts from a shape its contact admits. Hung under the
            constraint contact instead, a 3 cm towel can come to rest with layers of
            itself 0.6 mm apart (two contact radii make 4 mm). Under MuJoCo 4.1 the
            intersection-free drop could not start from that shape (its continuous
            collision check found no feasible advance from the first step on, and a hung
            3 cm basket pile lost vertices out of the scene); MuJoCo 4.2's intersection-free
            contact starts from it (``tests/test_hang.py``), but a shape made under the
            drop's own contact is still the one that contact is consistent with.
    """

    max_time: float = 3.0
    speed: float = 0.02
    window: float = 0.2
    min_time: float = 0.5
    max_tilt: float = 0.5
    clearance: float = 0.05
    intersection_free: bool = True

    def validate(self) -> None:
        if not 0 < self.min_time <= self.max_time:
            raise ConfigError(f"hang: need 0 < min_time <= max_time, got {self}")
        if self.speed <= 0 or self.window <= 0 or self.clearance <= 0:
            raise ConfigError(f"hang: speed, window and clearance must be positive, got {self}")
        if not 0 <= self.max_tilt <= math.pi / 2:
            raise ConfigError(f"hang: max_tilt must be within 0..pi/2, got {self.max_tilt}")


def hanging_start(shape: np.ndarray, held: int, tilt: float, azimuth: float) -> np.ndarray:
    """``shape`` (N, 3) turned rigidly so that vertex ``held`` is at the origin and the
    shape's centroid lies below it, ``tilt`` out of the vertical towards ``azimuth``."""
    p = np.asarray(shape, dtype=float) - shape[held]
    down = -p.mean(axis=0)  # from the centroid up to the held vertex
    norm = np.linalg.norm(down)
    if norm < 1e-9:  # held at the centroid: any turn is as good
        return p
    target = np.array(
        [math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth), math.cos(tilt)]
    )
    return p @ _rotation(down / norm, target).T


def _rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation that takes unit vector ``a`` to unit vector ``b`` (Rodrigues)."""
    v, c = np.cross(a, b), float(a @ b)
    if c < -1 + 1e-9:  # opposite: half a turn about any axis normal to a
        axis = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1.0 + c)


class Hanger:
    """Hangs towels in ``scene``: a one-towel scene of the pile's towel kind, mesh and
    solver (``TowelScene`` makes it for its first hung towel)."""

    def __init__(self, scene, hang: HangConfig):
        hang.validate()
        if len(scene.towels) != 1:
            raise ConfigError(f"a hanger's scene holds one towel, not {len(scene.towels)}")
        self.hang, self.scene = hang, scene
        reach = 1.1 * math.hypot(*scene.kind.size)
        self.hold_at = np.array([0.0, 0.0, scene.layout.support_height + reach + hang.clearance])

    def shape(self, start: np.ndarray, held: int) -> np.ndarray:
        """Hang a towel from ``start`` (N, 3, relative to the held vertex) held by vertex
        ``held``; its resting shape, relative to the held vertex."""
        s = self.scene
        # every hang from a fresh state (warm start, time): a towel's shape must not depend
        # on the towels hung before it in this process (a resumed run hangs in a new one)
        mujoco.mj_resetData(s.model, s.data)
        s.park(0)
        s.place(0, start + self.hold_at)
        s.hold(0, held)
        try:
            h = self.hang
            contact = s.intersection_free() if h.intersection_free else contextlib.nullcontext()
            with contact:
                s.run_until_still(h.speed, h.window, h.min_time, h.max_time, towels=[0])
            return s.vertices(0) - s.vertices(0)[held]
        finally:
            s.hold(0, None)
