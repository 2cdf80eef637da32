"""Step 1 of Algorithm 1: region of interest and preprocessing.

The paper skips this step (§2: "with the introduction to steps 1 and 2 skipped"); these are
our choices, each a compiled pass over the frame:

* **Working frame.** With a camera pose the cloud is moved to the world (z up) in the same
  pass that drops invalid pixels (NaN, zero depth); without a pose the camera frame is kept
  and "up" is ``-z`` (toward the camera).
* **ROI.** An axis-aligned box in the working frame plus a depth range along the optical axis
  (default 0.15-3.0 m, the D435's useful range). The box is scene-specific (the table top, the
  basket's inside); by default it is unbounded.
* **Column grid, 3 mm** (a voxel grid that is tall along "up"). The horizontal plane is cut
  into 3 mm cells; in each cell the points are sorted by height and split into layers wherever
  two consecutive heights are more than ``layer_gap`` (10 mm) apart; each layer becomes one
  point, the centroid. Why:

  - The density becomes uniform, which the paper's point counts rely on: ``min_size = 350``
    and the candidate minimum of 400 points are areas only at a fixed density. With 3 mm cells
    400 points are 36 cm^2, e.g. a 2 cm wide wrinkle 18 cm long. A D435 at 848x480 samples
    every 1.6 mm at 0.7 m and every 2.2 mm at 1.0 m, so every cell of a visible surface is
    filled over the whole 0.7-1.0 m working range.
  - The D435's noise is axial (1.8 mm RMS at 0.7 m, 3.6 mm at 1.0 m, comparable to the cell)
    and, for a camera looking down, nearly vertical. A cubic 3 mm voxel grid would spread a
    noisy flat patch over two or three voxel layers, and the normals of such a slab are
    meaningless; a column average removes the noise (by the square root of the 2-4 pixels per
    cell) and keeps one point per surface.
  - Surfaces more than ``layer_gap`` apart in one column (the edge of a fold over the towel
    below, seen by a slightly tilted camera) stay separate points.
* **Outlier removal**: a point with fewer than ``min_neighbors`` points in the 8 surrounding
  cells within ``layer_gap`` in height is dropped. Flying pixels at depth edges lie along
  camera rays, isolated, while a surface point has about eight such neighbours.
"""

from __future__ import annotations

import dataclasses
import math

import numba as nb
import numpy as np

from towelsim.errors import ConfigError

from .base import CameraPose


@dataclasses.dataclass(frozen=True)
class RoiConfig:
    """The region of interest, R in Algorithm 1.

    Attributes:
        box_min: lower corner ``(x, y, z)`` in the working frame (world, or camera frame
            without a pose); ``None`` for unbounded.
        box_max: upper corner; ``None`` for unbounded.
        min_depth: nearest valid depth along the optical axis, metres.
        max_depth: farthest valid depth, metres.
    """

    box_min: tuple[float, float, float] | None = None
    box_max: tuple[float, float, float] | None = None
    min_depth: float = 0.15
    max_depth: float = 3.0

    def __post_init__(self) -> None:
        if not (0 <= self.min_depth < self.max_depth) or not math.isfinite(self.max_depth):
            raise ConfigError(f"need 0 <= min_depth < max_depth < inf, got {self}")
        lo, hi = self.bounds()
        if np.isnan(lo).any() or np.isnan(hi).any() or (lo > hi).any():
            raise ConfigError(f"ROI box_min must be <= box_max and not NaN, got {self}")

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.full(3, -np.inf) if self.box_min is None else np.asarray(self.box_min, float)
        hi = np.full(3, np.inf) if self.box_max is None else np.asarray(self.box_max, float)
        if lo.shape != (3,) or hi.shape != (3,):
            raise ConfigError("ROI box_min and box_max must have three values")
        return lo, hi


@dataclasses.dataclass(frozen=True)
class PreprocessConfig:
    """Column grid and outlier removal (see the module docstring).

    Attributes:
        voxel_size: horizontal cell of the grid, metres.
        layer_gap: heights in one cell further apart than this are different surfaces, metres.
        min_neighbors: a point is kept with at least this many neighbours in the 8 surrounding
            cells (within ``layer_gap`` in height); 0 disables the outlier removal.
        max_cells: more grid cells than this (a huge ROI) is refused.
    """

    voxel_size: float = 0.003
    layer_gap: float = 0.010
    min_neighbors: int = 3
    max_cells: int = 1 << 24

    def __post_init__(self) -> None:
        if not (math.isfinite(self.voxel_size) and 1e-4 <= self.voxel_size <= 0.1):
            raise ConfigError(f"voxel_size must be in [0.1 mm, 10 cm], got {self.voxel_size}")
        if not (math.isfinite(self.layer_gap) and self.layer_gap > 0):
            raise ConfigError(f"layer_gap must be > 0, got {self.layer_gap}")
        if not 0 <= self.min_neighbors <= 8:
            raise ConfigError(f"min_neighbors must be in 0..8, got {self.min_neighbors}")
        if self.max_cells < 1:
            raise ConfigError("max_cells must be >= 1")


@dataclasses.dataclass
class Frame:
    """A preprocessed cloud in the working frame.

    Attributes:
        points: ``(M, 3)`` column-grid points (layer centroids), working frame, in raster
            order of their cells.
        viewpoint: ``(3,)`` camera centre in the working frame (normals point toward it).
        up: ``(3,)`` unit "up" of the working frame (world +z, or camera -z).
        num_valid: finite, positive-depth input points.
        num_roi: input points inside the ROI.
        too_large: the ROI spans more than ``max_cells`` cells (``points`` is then empty).
        point_area: measured surface area per point (horizontal), m^2: the cell's area over
            the mean fraction of occupied cells around a point (:func:`point_area`); the cell
            area where the camera samples every cell, more where it samples fewer (a far
            camera or a low resolution). NaN for an empty frame.
        grid_origin: ``(2,)`` lower ``(x, y)`` corner of the column grid, or ``None`` for an
            empty frame: a kNN search on the same grid reads the points in their stored
            order (:func:`neighbors.knn_index`'s ``origin``).
    """

    points: np.ndarray
    viewpoint: np.ndarray
    up: np.ndarray
    num_valid: int
    num_roi: int
    too_large: bool = False
    point_area: float = math.nan
    grid_origin: np.ndarray | None = None


def working_frame(camera: CameraPose | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(rotation, translation, up)`` mapping camera points to the working frame."""
    if camera is None:
        return np.eye(3), np.zeros(3), np.array([0.0, 0.0, -1.0])
    return np.asarray(camera.rotation), np.asarray(camera.position), np.array([0.0, 0.0, 1.0])


def preprocess(
    cloud: np.ndarray, camera: CameraPose | None, roi: RoiConfig, config: PreprocessConfig
) -> Frame:
    """Drop invalid pixels, crop to the ROI, move to the working frame, grid, remove outliers.

    ``cloud`` is ``(N, 3)`` float32 or float64 in the camera frame; NaN rows and rows with
    depth outside the ROI's range are dropped here.
    """
    rotation, translation, up = working_frame(camera)
    lo, hi = roi.bounds()
    cropped = _crop(cloud, rotation, translation, lo, hi, roi.min_depth, roi.max_depth)
    points, valid, count, origin, top = cropped
    points = points[:count]
    empty = Frame(np.empty((0, 3)), translation.copy(), up, int(valid), int(count))
    if count == 0:
        return empty
    shape = np.floor((top - origin) / config.voxel_size).astype(np.int64) + 1
    if shape[0] * shape[1] > config.max_cells:
        empty.too_large = True
        return empty
    sign = float(up[2])
    grid = _column_grid(
        points, origin, config.voxel_size, int(shape[0]), int(shape[1]), sign, config.layer_gap
    )
    centroids, cells = grid
    found = _neighbor_cells(centroids, cells, int(shape[0]), int(shape[1]), sign, config.layer_gap)
    kept, filled = _kept(centroids, found, config.min_neighbors)
    area = _area(filled, len(kept), config.voxel_size)
    return Frame(kept, translation.copy(), up, int(valid), int(count), False, area, origin)


def point_area(found: np.ndarray, voxel_size: float) -> float:
    """Surface area per point, m^2, from each point's count of occupied cells among its 8
    surrounding ones (:func:`_neighbor_cells`): ``voxel_size^2 / fill``, ``fill`` the mean
    fraction of the 3 x 3 block that is occupied (the neighbours near in height, at most 8).

    Where the camera's pixel spacing is finer than the cell, every cell is filled and the area
    is the cell's; where it is coarser (1.0 m at 424x240: 4.5 mm pixels on 3 mm cells) only a
    fraction of the cells hold a point and each point stands for more surface.
    """
    return _area(int(np.minimum(found, 8).sum()), len(found), voxel_size)


def _area(filled: int, count: int, voxel_size: float) -> float:
    """:func:`point_area` from the sum of the capped counts (an exact integer sum, so the
    mean is numpy's to the bit)."""
    if count == 0:
        return math.nan
    fill = (filled / count + 1.0) / 9.0
    return voxel_size * voxel_size / fill


@nb.njit(cache=True)
def _kept(points, found, min_neighbors):  # pragma: no cover - compiled
    """The points with at least ``min_neighbors`` found, and the sum of their capped counts
    (one pass: as numpy's mask, copy and mean it cost 0.44 ms of 4.4 for a pile)."""
    out = np.empty((points.shape[0], 3))
    m = 0
    filled = 0
    for p in range(points.shape[0]):
        if found[p] >= min_neighbors:
            out[m, 0], out[m, 1], out[m, 2] = points[p, 0], points[p, 1], points[p, 2]
            filled += min(found[p], 8)
            m += 1
    return out[:m], filled


@nb.njit(cache=True)
def _crop(cloud, rotation, translation, lo, hi, min_depth, max_depth):  # pragma: no cover
    """Valid (finite, depth in range) points inside the box, in the working frame, and the
    ``(x, y)`` bounds of those. Only the points inside are written (most of a frame is not)."""
    n = cloud.shape[0]
    out = np.empty((n, 3))
    count = 0
    valid = 0
    low = np.full(2, np.inf)
    high = np.full(2, -np.inf)
    r00, r01, r02 = rotation[0, 0], rotation[0, 1], rotation[0, 2]
    r10, r11, r12 = rotation[1, 0], rotation[1, 1], rotation[1, 2]
    r20, r21, r22 = rotation[2, 0], rotation[2, 1], rotation[2, 2]
    t0, t1, t2 = translation[0], translation[1], translation[2]
    for i in range(n):
        x, y, z = np.float64(cloud[i, 0]), np.float64(cloud[i, 1]), np.float64(cloud[i, 2])
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z) and z > 0):
            continue
        valid += 1
        if not (min_depth <= z <= max_depth):
            continue
        u = r00 * x + r01 * y + r02 * z + t0
        v = r10 * x + r11 * y + r12 * z + t1
        w = r20 * x + r21 * y + r22 * z + t2
        if lo[0] <= u <= hi[0] and lo[1] <= v <= hi[1] and lo[2] <= w <= hi[2]:
            out[count, 0], out[count, 1], out[count, 2] = u, v, w
            low[0], low[1] = min(low[0], u), min(low[1], v)
            high[0], high[1] = max(high[0], u), max(high[1], v)
            count += 1
    return out, valid, count, low, high


@nb.njit(cache=True)
def _cell_sort(points, origin, cell, nx, ny):  # pragma: no cover - compiled
    """Counting sort by raster cell ``iy * nx + ix``: ``(start, order, cell_of_point)``."""
    n = points.shape[0]
    cell_of = np.empty(n, dtype=np.int64)
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for p in range(n):
        ix = min(np.int64((points[p, 0] - origin[0]) / cell), nx - 1)
        iy = min(np.int64((points[p, 1] - origin[1]) / cell), ny - 1)
        cell_of[p] = iy * nx + ix
        start[cell_of[p] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for p in range(n):
        order[fill[cell_of[p]]] = p
        fill[cell_of[p]] += 1
    return start, order, cell_of


@nb.njit(cache=True)
def _column_grid(points, origin, cell, nx, ny, sign, layer_gap):  # pragma: no cover
    """One centroid per (cell, layer); layers split where sorted heights jump > layer_gap."""
    start, order, _ = _cell_sort(points, origin, cell, nx, ny)
    out = np.empty((points.shape[0], 3))
    cells = np.empty(points.shape[0], dtype=np.int64)
    heights = np.empty(64)
    members = np.empty(64, dtype=np.int64)
    m = 0
    for c in range(nx * ny):
        s0, s1 = start[c], start[c + 1]
        if s1 == s0:
            continue
        if s1 - s0 > heights.shape[0]:
            heights = np.empty(2 * (s1 - s0))
            members = np.empty(2 * (s1 - s0), dtype=np.int64)
        count = 0
        for s in range(s0, s1):  # insertion sort by height (a few points per cell)
            p = order[s]
            h = sign * points[p, 2]
            t = count
            while t > 0 and heights[t - 1] > h:
                heights[t] = heights[t - 1]
                members[t] = members[t - 1]
                t -= 1
            heights[t] = h
            members[t] = p
            count += 1
        first = 0
        for t in range(1, count + 1):
            if t == count or heights[t] - heights[t - 1] > layer_gap:
                ax = ay = az = 0.0
                for u in range(first, t):  # one pass, each axis summed in the same order
                    q = members[u]
                    ax += points[q, 0]
                    ay += points[q, 1]
                    az += points[q, 2]
                size = t - first
                out[m, 0], out[m, 1], out[m, 2] = ax / size, ay / size, az / size
                cells[m] = c
                m += 1
                first = t
    return out[:m].copy(), cells[:m].copy()


@nb.njit(cache=True)
def _neighbor_cells(points, cells, nx, ny, sign, layer_gap):  # pragma: no cover - compiled
    """Per point, the points in the 8 surrounding cells within ``layer_gap`` in height (a
    point is kept with at least ``min_neighbors`` of them)."""
    m = points.shape[0]
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for p in range(m):  # points are in raster order of cells already
        start[cells[p] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    found_all = np.zeros(m, dtype=np.int64)
    for p in range(m):
        ix, iy = cells[p] % nx, cells[p] // nx
        h = sign * points[p, 2]
        found = 0
        for jy in range(max(iy - 1, 0), min(iy + 2, ny)):
            for jx in range(max(ix - 1, 0), min(ix + 2, nx)):
                if jx == ix and jy == iy:
                    continue
                c = jy * nx + jx
                for q in range(start[c], start[c + 1]):
                    if abs(sign * points[q, 2] - h) <= layer_gap:
                        found += 1
        found_all[p] = found
    return found_all
