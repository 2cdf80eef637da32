"""The pinch grasp model's geometry, NumPy only (no MuJoCo): which cloth triangles lie
between a parallel gripper's pads, where each pinched layer sits across the closing axis,
and the friction coefficients of each towel's faces in the pinched stack.

:mod:`towelsim.robot.pinch` applies it to a simulated scene; anything that has the cloth's
triangles and the gripper's pose (a ground-truth label of a planner's grasp, a real
gripper's log) can use it as it is.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class PinchBox:
    """The space between the pads, in the TCP frame (x: closing axis, z: approach, origin at
    the pad tips' midpoint): ``x`` within ``x_lo..x_hi`` (the inner faces), ``|y| <=
    half_width``, ``-length <= z <= 0`` (from the pads' roots down to their tips)."""

    x_lo: float
    x_hi: float
    half_width: float
    length: float

    def widened(self, margin: float) -> PinchBox:
        return dataclasses.replace(self, x_lo=self.x_lo - margin, x_hi=self.x_hi + margin)

    @property
    def center(self) -> np.ndarray:
        return np.array([0.5 * (self.x_lo + self.x_hi), 0.0, -0.5 * self.length])

    @property
    def half(self) -> np.ndarray:
        return np.array([0.5 * (self.x_hi - self.x_lo), self.half_width, 0.5 * self.length])


def triangles_cross_box(triangles: np.ndarray, center: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Which triangles (n, 3, 3) intersect the axis-aligned box ``center ± half``.

    The separating-axis test over the box's three axes, the triangle's normal and the nine
    edge-axis cross products (Akenine-Möller, "Fast 3D triangle-box overlap testing", 2001).
    """
    v = np.asarray(triangles, dtype=float) - center
    if v.size == 0:
        return np.zeros(0, dtype=bool)
    edges = np.stack([v[:, 1] - v[:, 0], v[:, 2] - v[:, 1], v[:, 0] - v[:, 2]], axis=1)
    axes = [np.broadcast_to(np.eye(3)[k], (len(v), 3)) for k in range(3)]
    axes.append(np.cross(edges[:, 0], edges[:, 1]))
    axes += [np.cross(np.eye(3)[k], edges[:, j]) for k in range(3) for j in range(3)]
    hit = np.ones(len(v), dtype=bool)
    for a in axes:
        p = np.einsum("nkj,nj->nk", v, a)
        r = np.abs(a) @ half
        hit &= ~((p.min(axis=1) > r + 1e-12) | (p.max(axis=1) < -r - 1e-12))
    return hit


def capture(triangles_tcp: np.ndarray, box: PinchBox) -> np.ndarray:
    """Which cloth triangles, given in the TCP frame (n, 3, 3), lie between the pads."""
    return triangles_cross_box(triangles_tcp, box.center, box.half)


def layer_position(triangles_tcp: np.ndarray, box: PinchBox) -> np.ndarray:
    """Where each (crossing) triangle's plane meets the box's mid-line along the closing
    axis (x in the TCP frame), clipped to the box; the centroid's x for a plane edge-on."""
    v = np.asarray(triangles_tcp, dtype=float)
    c = box.center
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-15)
    dist = np.einsum("nj,nj->n", n, v[:, 0]) - n[:, 1] * c[1] - n[:, 2] * c[2]
    facing = np.abs(n[:, 0]) > 0.2
    x = v[:, :, 0].mean(axis=1)
    x[facing] = dist[facing] / n[facing, 0]
    return np.clip(x, box.x_lo, box.x_hi)


def stack_friction(positions: np.ndarray, towels: np.ndarray, mu_pad: float, mu_cloth: float):
    """``Σ μ`` of each towel's faces in a pinched stack.

    Args:
        positions: (n,) position of each crossing layer along the closing axis.
        towels: (n,) the towel of each layer.

    Layers are ordered along the closing axis and consecutive layers of one towel merge
    (they move together). The outermost layers touch the pads (``mu_pad`` each); two
    neighbouring layers of different towels rub (``mu_cloth`` for each of them).

    Returns:
        {towel: Σ μ}.
    """
    order = np.argsort(positions, kind="stable")
    runs: list[int] = []
    for t in np.asarray(towels)[order]:
        if not runs or runs[-1] != int(t):
            runs.append(int(t))
    total = {t: 0.0 for t in runs}
    if not runs:
        return total
    total[runs[0]] += mu_pad
    total[runs[-1]] += mu_pad
    for a, b in zip(runs, runs[1:], strict=False):
        total[a] += mu_cloth
        total[b] += mu_cloth
    return total
