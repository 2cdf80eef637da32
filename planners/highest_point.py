"""The highest-point baseline (Hata et al. 2008, compared in the paper's §4, Tables 5-6).

The grasp point is the highest point of the ROI, "highest" along the working frame's up (world
+z; toward the camera without a pose). A single spurious pixel must not win, so each point's
height is the mean height of itself and its ``neighbors`` nearest neighbours, and the point with
the highest mean is chosen. The approach is the optical axis and the orientation is fixed
(``w``, as in §4 where the gripper's opening direction is the same for every try), the opening
the paper's 30 mm. Preprocessing (ROI, 3 mm voxels, outlier removal) is the convex-wrinkle
planner's, so the two see the same points.

Only the argmax is needed, so not every point's mean is computed (:func:`highest_smoothed`):
a point's mean is at most the highest raw height within ``max_neighbor_distance`` of it, so
once the highest raw point's mean ``m0`` is known, only points within that distance of a
point at least ``m0`` high can beat it; their means are computed from the exact kNN of those
points alone. The result is :func:`smoothed_heights`'s argmax (first index among equal
maxima), at a fraction of the cost: a few hundred kNN queries instead of one per point.
"""

from __future__ import annotations

import dataclasses
import math

import numba as nb
import numpy as np

from towelsim.errors import ConfigError

from . import neighbors, preprocess
from .base import CameraPose, Grasp, NoGrasp, fold_angle, validate_camera, validate_cloud
from .preprocess import PreprocessConfig, RoiConfig
from .timing import StepTimer


@dataclasses.dataclass(frozen=True)
class HighestPointConfig:
    """Configuration of the highest-point baseline.

    Attributes:
        neighbors: neighbours averaged into each point's height (robust to single pixels).
        max_neighbor_distance: neighbours farther than this are ignored, metres.
        w: the fixed rotation about the approach axis, radians (see :class:`base.Grasp`).
        opening_width: finger opening, metres.
        max_points: more points than this after preprocessing is refused.
        roi: the region of interest.
        preprocess: voxel grid and outlier removal.
    """

    neighbors: int = 20
    max_neighbor_distance: float = 0.02
    w: float = 0.0
    opening_width: float = 0.030
    max_points: int = 300_000
    roi: RoiConfig = dataclasses.field(default_factory=RoiConfig)
    preprocess: PreprocessConfig = dataclasses.field(default_factory=PreprocessConfig)

    def __post_init__(self) -> None:
        if not 0 <= self.neighbors <= 64:
            raise ConfigError(
                f"HighestPointConfig: neighbors must be in 0..64, got {self.neighbors}"
            )
        values = (self.max_neighbor_distance, self.opening_width, self.w)
        if not all(math.isfinite(v) for v in values) or min(values[:2]) <= 0:
            raise ConfigError(f"HighestPointConfig: bad lengths or angle {values}")
        if self.max_points < 1:
            raise ConfigError("HighestPointConfig: max_points must be >= 1")


class HighestPointPlanner:
    """Grasp the highest point of the ROI, approach along the optical axis."""

    def __init__(self, config: HighestPointConfig | None = None, name: str = "highest_point"):
        self.config = config or HighestPointConfig()
        self.name = name

    def plan(self, cloud: np.ndarray, camera: CameraPose | None = None) -> Grasp | NoGrasp:
        cfg = self.config
        timer = StepTimer()
        with timer("validate"):
            cloud, camera = validate_cloud(cloud), validate_camera(camera)
        with timer("roi"):
            frame = preprocess.preprocess(cloud, camera, cfg.roi, cfg.preprocess)
        if frame.num_valid == 0:
            return self._no_grasp("empty_cloud", "the cloud has no valid point", timer)
        if frame.too_large or len(frame.points) > cfg.max_points:
            return self._no_grasp("too_many_points", "too many points; narrow the ROI", timer)
        if len(frame.points) == 0:
            return self._no_grasp("empty_roi", "no point in the region of interest", timer)
        with timer("highest"):
            point, height = highest_smoothed(frame, cfg)
        rotation = np.eye(3) if camera is None else camera.rotation
        debug = {"frame": frame, "height": height, "point_index": point}
        debug["timings_ms"] = timer.finish()
        return Grasp(
            position=frame.points[point].copy(),
            approach=rotation[:, 2].copy(),
            w=fold_angle(cfg.w),
            width=cfg.opening_width,
            planner=self.name,
            camera_x=rotation[:, 0].copy(),
            debug=debug,
        )

    def _no_grasp(self, code: str, reason: str, timer: StepTimer) -> NoGrasp:
        return NoGrasp(reason, self.name, code, {"timings_ms": timer.finish()})


def smoothed_heights(frame: preprocess.Frame, cfg: HighestPointConfig) -> np.ndarray:
    """Each point's mean height over itself and its nearest neighbours (every point)."""
    heights = frame.points @ frame.up
    if cfg.neighbors == 0:
        return heights
    nbr = neighbors.knn_index(
        frame.points, cfg.neighbors, cfg.preprocess.voxel_size, cfg.max_neighbor_distance
    )
    return _means(heights, np.arange(len(heights)), nbr)


def highest_smoothed(frame: preprocess.Frame, cfg: HighestPointConfig) -> tuple[int, float]:
    """``argmax`` of :func:`smoothed_heights` and its value, by the bound of the module
    docstring (the same index, ties included)."""
    heights = frame.points @ frame.up
    top = int(np.argmax(heights))
    if cfg.neighbors == 0:
        return top, float(heights[top])
    first = _smoothed_at(frame, cfg, heights, np.array([top]))[0]
    queries = _within(frame.points, heights >= first, cfg)
    means = _smoothed_at(frame, cfg, heights, queries)
    best = int(np.argmax(means))  # queries are ascending: the first index among equal means
    return int(queries[best]), float(means[best])


def _smoothed_at(frame, cfg: HighestPointConfig, heights, queries) -> np.ndarray:
    nbr, _ = neighbors.knn_of(
        frame.points, queries, cfg.neighbors, cfg.preprocess.voxel_size, cfg.max_neighbor_distance
    )
    return _means(heights, queries, nbr)


def _within(points: np.ndarray, high: np.ndarray, cfg: HighestPointConfig) -> np.ndarray:
    """Ascending indices of (a superset of) the points within ``max_neighbor_distance`` of a
    ``high`` one: those in the 3 x 3 cells, of that size, around a high point's cell."""
    cell = cfg.max_neighbor_distance
    lo = points[:, :2].min(axis=0)
    extent = points[:, :2].max(axis=0) - lo
    cells = (extent[0] / cell + 1) * (extent[1] / cell + 1)
    if cells > neighbors.MAX_GRID_CELLS:
        cell *= float(np.sqrt(cells / neighbors.MAX_GRID_CELLS))
    return _near_kernel(np.ascontiguousarray(points), high, cell, lo)


@nb.njit(cache=True)
def _near_kernel(points, high, cell, lo):  # pragma: no cover - compiled
    m = points.shape[0]
    ci = np.empty(m, dtype=np.int64)
    cj = np.empty(m, dtype=np.int64)
    for p in range(m):
        ci[p] = np.int64((points[p, 0] - lo[0]) / cell)
        cj[p] = np.int64((points[p, 1] - lo[1]) / cell)
    nx, ny = ci.max() + 1, cj.max() + 1
    marked = np.zeros((nx, ny), dtype=np.bool_)
    for p in range(m):
        if high[p]:
            marked[max(ci[p] - 1, 0) : ci[p] + 2, max(cj[p] - 1, 0) : cj[p] + 2] = True
    out = np.empty(m, dtype=np.int64)
    n = 0
    for p in range(m):
        if marked[ci[p], cj[p]]:
            out[n] = p
            n += 1
    return out[:n]


@nb.njit(cache=True)
def _means(heights, queries, nbr):  # pragma: no cover - compiled
    """Mean of the query's height and its listed neighbours', summed in list order."""
    out = np.empty(queries.shape[0])
    for u in range(queries.shape[0]):
        total = heights[queries[u]]
        count = 1
        for t in range(nbr.shape[1]):
            q = nbr[u, t]
            if q >= 0:
                total += heights[q]
                count += 1
        out[u] = total / count
    return out
