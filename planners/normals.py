"""Step 2 of Algorithm 1: surface normals, oriented outward from the towel (toward the camera).

The estimator is the one of PCL and Open3D (``estimate_normals`` with
``KDTreeSearchParamKNN(n)``): the eigenvector of the smallest eigenvalue of the covariance of
the point and its ``n - 1`` nearest neighbours. Two backends compute it:

* ``"numba"`` (default): the covariance over the kNN already computed for the graph, and the
  symmetric 3x3 eigensolver that Open3D uses (``FastEigen3x3``, after Eberly, *Geometric
  Tools*), compiled, with the smallest eigenvalue found by Newton's method on the
  characteristic cubic (the closed form's trigonometry where that does not converge). The
  tests check it against Open3D on the same surfaces and against LAPACK.
* ``"open3d"``: ``open3d.geometry.PointCloud.estimate_normals`` itself, with its own k-d tree;
  about 1.4 µs per point and neighbour on one core, i.e. ~28 ms for 20k points, hence not the
  default for a 33 ms budget.

The sign: there is no intrinsic sign of a normal (Li and Hashimoto 2017, cited in §2), so as in
the paper (Figure 2) normals are flipped to point outward from the towel, which for a cloud seen
by one camera is toward the camera centre: ``n . (viewpoint - p) >= 0``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from towelsim.errors import ConfigError

BACKENDS = ("numba", "open3d")
#: Newton steps of the smallest eigenvalue before the closed form takes over
_NEWTON_STEPS = 12
#: a Newton step this small relative to the trace (the scaled matrix's) ends the search
_NEWTON_TOL = 1e-15


def estimate_normals(
    points: np.ndarray,
    neighbors: np.ndarray,
    num_neighbors: int,
    viewpoint: np.ndarray,
    backend: str = "numba",
) -> np.ndarray:
    """Unit normals ``(M, 3)`` toward ``viewpoint``.

    Args:
        points: ``(M, 3)`` points.
        neighbors: ``(M, K)`` kNN indices, ``-1`` padded, whose first ``num_neighbors - 1``
            are the nearest, in any order (numba backend).
        num_neighbors: neighbourhood size including the point itself (Open3D's ``knn``).
        viewpoint: camera centre in the frame of ``points``.
        backend: ``"numba"`` or ``"open3d"``.
    """
    if backend == "numba":  # oriented in the same pass, as orient_toward does
        return _pca_normals(points, neighbors, num_neighbors - 1, np.asarray(viewpoint, float))
    if backend == "open3d":
        return orient_toward(points, open3d_normals(points, num_neighbors), viewpoint)
    raise ConfigError(f"normal backend must be one of {BACKENDS}, got {backend!r}")


def open3d_normals(points: np.ndarray, num_neighbors: int) -> np.ndarray:
    """Unoriented normals from Open3D's ``estimate_normals`` (imported lazily)."""
    from .io import open3d

    o3d = open3d()
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(num_neighbors))
    return np.asarray(cloud.normals).copy()


def orient_toward(points: np.ndarray, normals: np.ndarray, viewpoint: np.ndarray) -> np.ndarray:
    """Flip each normal so that it points toward ``viewpoint``."""
    flip = np.einsum("ij,ij->i", normals, viewpoint - points) < 0
    normals[flip] *= -1
    return normals


@nb.njit(cache=True)
def _pca_normals(points, neighbors, count, viewpoint):  # pragma: no cover - compiled
    """One pass per point over its neighbours, their offsets from the point summed with their
    products: the covariance is ``sum(o o^T) - n c c^T`` (``c`` the mean offset). Offsets of a
    few millimetres keep that as exact as the two-pass form (normals within 2e-6 degrees of
    it on a pile) and the neighbours are read once: -0.4 ms of 4.0 for a pile."""
    m = points.shape[0]
    normals = np.empty((m, 3))
    for p in range(m):
        px, py, pz = points[p, 0], points[p, 1], points[p, 2]
        sx = sy = sz = 0.0
        a00 = a01 = a02 = a11 = a12 = a22 = 0.0
        n = 1  # the point itself, at offset 0
        for t in range(min(count, neighbors.shape[1])):
            q = neighbors[p, t]
            if q < 0:
                break
            dx = points[q, 0] - px
            dy = points[q, 1] - py
            dz = points[q, 2] - pz
            sx += dx
            sy += dy
            sz += dz
            a00 += dx * dx
            a01 += dx * dy
            a02 += dx * dz
            a11 += dy * dy
            a12 += dy * dz
            a22 += dz * dz
            n += 1
        mx, my, mz = sx / n, sy / n, sz / n
        a00 -= n * mx * mx
        a01 -= n * mx * my
        a02 -= n * mx * mz
        a11 -= n * my * my
        a12 -= n * my * mz
        a22 -= n * mz * mz
        x, y, z = smallest_eigenvector(a00, a01, a02, a11, a12, a22)
        toward = x * (viewpoint[0] - px) + y * (viewpoint[1] - py) + z * (viewpoint[2] - pz)
        sign = -1.0 if toward < 0 else 1.0
        normals[p, 0], normals[p, 1], normals[p, 2] = sign * x, sign * y, sign * z
    return normals


@nb.njit(cache=True)
def _cross(a0, a1, a2, b0, b1, b2):  # pragma: no cover - compiled
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@nb.njit(cache=True)
def smallest_eigenvector(a00, a01, a02, a11, a12, a22):  # pragma: no cover - compiled
    """Unit eigenvector ``(x, y, z)`` of the smallest eigenvalue of a symmetric 3x3 matrix
    (the eigenvalue by :func:`_smallest_root`, else the closed form; the vector from the
    rows of ``A - lambda I``; a tuple, so that the per-point call allocates nothing).

    Degenerate input (zero matrix, fewer than three distinct points) gives a valid unit vector
    orthogonal to what structure there is, ``(0, 0, 1)`` when there is none.
    """
    scale = max(abs(a00), abs(a01), abs(a02), abs(a11), abs(a12), abs(a22))
    if scale == 0.0 or not math.isfinite(scale):
        return 0.0, 0.0, 1.0
    inv = 1.0 / scale  # one division, six products
    a00 *= inv
    a01 *= inv
    a02 *= inv
    a11 *= inv
    a12 *= inv
    a22 *= inv
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2 = (b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0
    if p2 < 1e-24:  # isotropic (p < 1e-12): every direction is an eigenvector
        return 0.0, 0.0, 1.0
    lam = _smallest_root(a00, a01, a02, a11, a12, a22)
    if not lam <= q:  # no convergence (a near-double smallest root): the closed form
        p = math.sqrt(p2)
        c00 = b11 * b22 - a12 * a12
        c01 = a01 * b22 - a12 * a02
        c02 = a01 * a12 - b11 * a02
        half_det = 0.5 * (b00 * c00 - a01 * c01 + a02 * c02) / (p * p * p)
        half_det = min(max(half_det, -1.0), 1.0)
        angle = math.acos(half_det) / 3.0
        lam = q + 2.0 * p * math.cos(angle + 2.0 * math.pi / 3.0)
    r0 = (a00 - lam, a01, a02)
    r1 = (a01, a11 - lam, a12)
    r2 = (a02, a12, a22 - lam)
    best = -1.0
    x = y = z = 0.0
    for u, v in ((r0, r1), (r0, r2), (r1, r2)):
        c = _cross(u[0], u[1], u[2], v[0], v[1], v[2])
        norm2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2]
        if norm2 > best:
            best = norm2
            x, y, z = c[0], c[1], c[2]
    if best > 1e-20:
        inv = 1.0 / math.sqrt(best)
        return x * inv, y * inv, z * inv
    return _orthogonal_to_largest_row(r0, r1, r2)


@nb.njit(cache=True)
def _smallest_root(a00, a01, a02, a11, a12, a22):  # pragma: no cover - compiled
    """The smallest eigenvalue of a symmetric 3x3 matrix (entries scaled to at most 1) by
    Newton's method on its characteristic cubic from 0; NaN if it does not converge.

    ``f(x) = det(x I - A)`` is increasing and concave below the smallest root (below the
    mean of the eigenvalues), so from the left of the root the iterates rise to it without
    overshooting, quadratically once near; a covariance has the root at or just above 0 (on
    a plane-like patch, where the normals are wanted, some 1e-3 of the largest). Two to four
    steps replace the closed form's ``acos`` and ``cos``: a pile's 22,275 normals solve in
    1.9 ms instead of 2.6 on one core.
    A double smallest root (a line-like neighbourhood) converges linearly: NaN after
    ``_NEWTON_STEPS`` and the caller takes the closed form.
    """
    c2 = a00 + a11 + a22
    c1 = a00 * a11 - a01 * a01 + a00 * a22 - a02 * a02 + a11 * a22 - a12 * a12
    c0 = a00 * (a11 * a22 - a12 * a12) - a01 * (a01 * a22 - a12 * a02)
    c0 += a02 * (a01 * a12 - a11 * a02)
    x = 0.0
    for _ in range(_NEWTON_STEPS):
        f = ((x - c2) * x + c1) * x - c0
        slope = (3.0 * x - 2.0 * c2) * x + c1
        if not slope > 0.0:
            return math.nan
        step = f / slope
        x -= step
        if abs(step) <= _NEWTON_TOL * c2:
            return x
    return math.nan


@nb.njit(cache=True)
def _orthogonal_to_largest_row(r0, r1, r2):  # pragma: no cover - compiled
    """A double smallest eigenvalue: any unit vector orthogonal to the rank-1 remainder."""
    row = r0
    for r in (r1, r2):
        if (
            r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
            > row[0] * row[0] + row[1] * row[1] + row[2] * row[2]
        ):
            row = r
    axis = (
        2
        if abs(row[2]) <= min(abs(row[0]), abs(row[1]))
        else (0 if abs(row[0]) <= abs(row[1]) else 1)
    )
    e0 = 1.0 if axis == 0 else 0.0
    e1 = 1.0 if axis == 1 else 0.0
    e2 = 1.0 if axis == 2 else 0.0
    c = _cross(row[0], row[1], row[2], e0, e1, e2)
    norm = math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
    if norm == 0.0:
        return 0.0, 0.0, 1.0
    return c[0] / norm, c[1] / norm, c[2] / norm
