"""The convex-wrinkle planner: Algorithms 1 and 2 of Wang et al. (Sensors 2019).

Algorithm 1, step by step, each a function here:

1. ``Get_ROI`` - :func:`preprocess.preprocess` (ROI box, voxel grid, outlier removal).
2. ``Get_normal`` - :func:`normals.estimate_normals`, oriented toward the camera.
3. ``Graph_based_point_clouds`` - a kNN graph weighted by Eq. (2)
   (:mod:`convexity`), segmented by Felzenszwalb-Huttenlocher (:mod:`segmentation`) with
   ``k = 3`` and ``min_size = 350``.
4. ``Most_Convex`` - :func:`candidate_wrinkle`: the segment of at least 400 points with the
   highest ``N_convex / N_total`` (Algorithm 2, step 1).
5. ``Get_Grasp_Pose`` - :func:`grasp_point` (Algorithm 2, step 2: the highest mean angle
   between a point's normal and those of its convex neighbours among its N = 20 nearest, the
   scores computed in :func:`convexity.neighborhood_convexity`) and
   :func:`normal_orientation` (``w`` from the normal at the grasp point, §3.2).

A point is *convex* (counted in ``N_convex``) when at least one of its N nearest neighbours is
a distinct convex connection, i.e. when its Algorithm-2 score is positive.

Variants beyond the paper are the same planner with another ``orientation`` or ``width_mode``
(registered as ``convex_wrinkle_axis`` and ``convex_wrinkle_width``, see :mod:`registry`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np

from towelsim.errors import ConfigError

from . import convexity, neighbors, normals, preprocess, segmentation
from .base import (
    CameraPose,
    Grasp,
    Intrinsics,
    NoGrasp,
    fold_angle,
    validate_camera,
    validate_cloud,
)
from .preprocess import PreprocessConfig, RoiConfig
from .timing import StepTimer

Orientation = Literal["normal", "principal_axis"]
WidthMode = Literal["fixed", "measured"]
CountDensity = Literal["native", "grid"]


#: the paper's sensor: a RealSense D435 at 848x480 (87 x 58 degrees, :meth:`Intrinsics.d435`)
NATIVE_INTRINSICS = Intrinsics.d435(848, 480)


@dataclasses.dataclass(frozen=True)
class ConvexWrinkleConfig:
    """Configuration of the convex-wrinkle planner; defaults are the paper's values.

    **Point counts are areas.** §2.3 gives ``min_size = 350`` and a candidate minimum of 400
    *points* of the D435's own cloud; the paper states no working distance, we take 0.7 m
    (its camera is above a table-top pile, and the D435's depth RMS is smallest there within
    its 0.3-1 m range of use). At 848x480 (``fx = 424 / tan 43.5° = 446.8`` px, ``fy = 240 /
    tan 29° = 433.0`` px) a pixel covers ``(0.7/fx) * (0.7/fy) = 1.567 x 1.617 mm = 2.53
    mm^2`` of a surface facing the camera, so 350 points are 8.9 cm^2 and 400 points 10.1
    cm^2 (a 1 cm wide fold band 9-10 cm long). With ``count_density = "native"`` (default)
    the counts are converted to these areas and applied at the density of the cloud the
    planner segments: ``ceil(area / point_area)`` with the frame's measured area per point
    (:attr:`preprocess.Frame.point_area`; the 3 mm cell's 9 mm^2 wherever the camera fills
    every cell): 99 and 113 points on the 3 mm grid, 395 and 451 on a 1.5 mm one. With
    ``"grid"`` the counts are taken as points of the grid, whatever its cell (before issue 24:
    on the 3 mm grid 350 points are 31.5 cm^2, more than a 2 x 10 cm fold, whose convex band
    FH then merges away).

    Attributes:
        k: scale of the FH threshold ``T(C) = k/|C|`` (§2.3: k = 3).
        min_size: FH's hard minimum segment size (§2.3: 350 points, at ``count_density``).
        candidate_min: a wrinkle needs this many points to be a candidate (§2.3: 400).
        count_density: what ``min_size`` and ``candidate_min`` count: ``"native"`` points of
            the D435 at ``native_distance`` (areas, see above), or ``"grid"`` points of the
            planner's grid as they are.
        native_distance: the camera distance at which the paper's counts are read, metres.
        beta_thresh: bias of the convexity criterion, degrees (§2.1: 15).
        score_neighbors: N, neighbours of the grasp-point score (Algorithm 2: 20).
        graph_neighbors: neighbours per point in the segmentation graph; the paper gives no
            number, we use the N = 20 of Algorithm 2 (one kNN for graph and score): with 10,
            D435 noise at 0.7 m fragments a 2 cm fold into pieces under min_size.
        normal_neighbors: neighbourhood of the normal estimate, the point included: 32
            (about 1 cm radius on the 3 mm grid); 20 before issue 24, whose normals under
            D435 noise at 1.0 m (2.7 mm RMS per cell) fail the beta test on a fold's crest
            (measured on ``experiments/bench/fold_suite.py``, see BENCHMARKS.md).
        max_neighbor_distance: neighbours farther than this are not neighbours, metres.
        opening_width: finger opening, metres (§3.2: 30 mm).
        equation: 2 segments convex wrinkles (the paper's choice), 1 concave ones.
        normal_backend: ``"numba"`` (same estimator, compiled) or ``"open3d"``.
        orientation: ``"normal"`` (paper, ``w`` from the grasp point's normal) or
            ``"principal_axis"`` (across the candidate's principal axis near the grasp).
        axis_radius: candidate points within this distance of the grasp point define the
            principal axis and the measured width, metres.
        width_mode: ``"fixed"`` (paper) or ``"measured"`` (wrinkle width plus clearance).
        width_clearance: added on each side of the measured width, metres.
        min_width: smallest measured opening, metres.
        max_width: largest opening (the gripper's stroke), metres.
        exclude_border: points on the cloud's border (its outline or a hole's) are not grasp
            points: their one-sided neighbourhoods inflate the Algorithm-2 score and bias the
            normal. They still count in the segments.
        border_ratio: the border test's threshold (see :func:`convexity.border_points`).
        border_growth: grow the border by one neighbourhood (a point with a border point
            among its N nearest is on the border too; before issue 24, True). Off by
            default: on a steep fold (4 cm high, 1.4 cm wide) 14-28 % of the crest points
            test as border (their neighbours lie along a line and down the flanks), and
            grown, every crest point is; the grasp then goes to the fold's tapered end.
        max_points: more points than this after preprocessing is refused (bounded latency).
        roi: the region of interest.
        preprocess: voxel grid and outlier removal.
    """

    k: float = 3.0
    min_size: int = 350
    candidate_min: int = 400
    count_density: CountDensity = "native"
    native_distance: float = 0.7
    beta_thresh: float = 15.0
    score_neighbors: int = 20
    graph_neighbors: int = 20
    normal_neighbors: int = 32
    max_neighbor_distance: float = 0.02
    opening_width: float = 0.030
    equation: int = convexity.CONVEX_EQUATION
    normal_backend: str = "numba"
    orientation: Orientation = "normal"
    axis_radius: float = 0.03
    width_mode: WidthMode = "fixed"
    width_clearance: float = 0.005
    min_width: float = 0.015
    max_width: float = 0.085
    exclude_border: bool = True
    border_ratio: float = 0.35
    border_growth: bool = False
    max_points: int = 300_000
    roi: RoiConfig = dataclasses.field(default_factory=RoiConfig)
    preprocess: PreprocessConfig = dataclasses.field(default_factory=PreprocessConfig)

    def __post_init__(self) -> None:
        _check(math.isfinite(self.k) and self.k >= 0, "k must be finite and >= 0")
        _check(self.min_size >= 0 and self.candidate_min >= 1, "min_size >= 0, candidate_min >= 1")
        _check(self.count_density in ("native", "grid"), "count_density: native|grid")
        _check(0.1 <= self.native_distance <= 10, "native_distance must be in [0.1, 10] m")
        _check(0 <= self.beta_thresh < 180, "beta_thresh must be in [0, 180) degrees")
        for name in ("score_neighbors", "graph_neighbors", "normal_neighbors"):
            _check(1 <= getattr(self, name) <= 64, f"{name} must be in 1..64")
        _check(self.normal_neighbors >= 3, "normal_neighbors must be >= 3")
        _check(self.equation in (1, 2), "equation must be 1 or 2")
        _check(self.normal_backend in normals.BACKENDS, f"normal_backend in {normals.BACKENDS}")
        _check(
            self.orientation in ("normal", "principal_axis"), "orientation: normal|principal_axis"
        )
        _check(self.width_mode in ("fixed", "measured"), "width_mode: fixed|measured")
        lengths = (self.max_neighbor_distance, self.opening_width, self.axis_radius)
        _check(all(math.isfinite(v) and v > 0 for v in lengths), "lengths must be > 0")
        _check(0 < self.min_width <= self.max_width, "need 0 < min_width <= max_width")
        _check(self.max_points >= 1, "max_points must be >= 1")
        _check(0 < self.border_ratio <= 1, "border_ratio must be in (0, 1]")

    @property
    def native_point_area(self) -> float:
        """Area of one pixel of the paper's D435 at ``native_distance``, m^2 (2.53 mm^2)."""
        d = self.native_distance
        return (d / NATIVE_INTRINSICS.fx) * (d / NATIVE_INTRINSICS.fy)

    @property
    def min_size_area(self) -> float:
        """``min_size`` as an area, m^2 (``"native"`` counts only)."""
        return self.min_size * self.native_point_area

    @property
    def candidate_area(self) -> float:
        """``candidate_min`` as an area, m^2 (``"native"`` counts only)."""
        return self.candidate_min * self.native_point_area

    def counts(self, point_area: float) -> tuple[int, int]:
        """``(min_size, candidate_min)`` in points of a cloud of ``point_area`` m^2 a point."""
        if self.count_density == "grid" or not math.isfinite(point_area) or point_area <= 0:
            return self.min_size, self.candidate_min
        min_size = math.ceil(self.min_size_area / point_area - 1e-9)
        return min_size, max(1, math.ceil(self.candidate_area / point_area - 1e-9))

    @property
    def neighbor_count(self) -> int:
        """Neighbours to find per point: enough for the normals, the graph and the score."""
        return max(self.score_neighbors, self.graph_neighbors, self.normal_neighbors - 1)

    @property
    def neighbor_groups(self) -> tuple[int, int, int]:
        """The nearest-neighbour sets each step reads as sets (:func:`neighbors.knn_index`):
        the score's, the graph's (whose last member is its farthest) and the normals'."""
        return self.score_neighbors, self.graph_neighbors, self.normal_neighbors - 1


@dataclasses.dataclass
class WrinkleAnalysis:
    """Steps 1-3 of Algorithm 1 on one frame, kept for the later steps and for pictures.

    Attributes:
        frame: the preprocessed cloud (working frame).
        neighbors: ``(M, K)`` kNN indices in the groups of
            :attr:`ConvexWrinkleConfig.neighbor_groups` (the first N are the N nearest, not
            sorted among themselves; :attr:`neighbor_dist2` gives their distances).
        normals: ``(M, 3)`` unit normals toward the camera.
        convex: ``(M, K)`` distinct convex connections.
        concave: ``(M, K)`` distinct concave connections.
        scores: ``(M,)`` Algorithm-2 grasp-point score: the sum of the angles between the
            point's normal and those of its convex neighbours among the N nearest, over N.
        eligible: ``(M,)`` points that may be the grasp point (not on the border).
        labels: ``(M,)`` FH segment of each point.
        min_size: FH's minimum segment size, points of this cloud
            (:meth:`ConvexWrinkleConfig.counts`).
        candidate_min: the candidate minimum, points of this cloud.
    """

    frame: preprocess.Frame
    neighbors: np.ndarray
    normals: np.ndarray
    convex: np.ndarray
    concave: np.ndarray
    scores: np.ndarray
    labels: np.ndarray
    eligible: np.ndarray
    min_size: int = 0
    candidate_min: int = 1

    @property
    def neighbor_dist2(self) -> np.ndarray:
        """``(M, K)`` squared distances of the kNN pairs (those of the search, to the bit)."""
        return neighbors.pair_dist2(self.frame.points, self.neighbors)

    @property
    def convex_point(self) -> np.ndarray:
        """Points with at least one distinct convex connection among their N neighbours."""
        return self.scores > 0


@dataclasses.dataclass(frozen=True)
class Candidate:
    """The chosen wrinkle: its label, ratio ``N_convex / N_total``, and every segment's."""

    label: int
    score: float
    sizes: np.ndarray
    ratios: np.ndarray


class ConvexWrinklePlanner:
    """Grasp the most convex wrinkle (Algorithms 1-2); see the module docstring."""

    def __init__(self, config: ConvexWrinkleConfig | None = None, name: str = "convex_wrinkle"):
        self.config = config or ConvexWrinkleConfig()
        self.name = name

    def plan(self, cloud: np.ndarray, camera: CameraPose | None = None) -> Grasp | NoGrasp:
        """Plan a grasp; see :mod:`base` for the frames of the input and of the result."""
        timer = StepTimer()
        with timer("validate"):
            cloud, camera = validate_cloud(cloud), validate_camera(camera)
        result = analyze(cloud, camera, self.config, timer)
        if isinstance(result, str):
            return self._no_grasp(result, timer, {})
        return self._grasp(result, camera, timer)

    def _grasp(self, analysis: WrinkleAnalysis, camera, timer: StepTimer) -> Grasp | NoGrasp:
        debug = {"analysis": analysis}
        with timer("candidate"):
            candidate = candidate_wrinkle(analysis, analysis.candidate_min)
        if candidate is None:
            debug["candidate_min"] = analysis.candidate_min
            return self._no_grasp("no_candidate", timer, debug)
        debug["candidate"] = candidate
        with timer("grasp_point"):
            members = np.flatnonzero(analysis.labels == candidate.label)
            point = grasp_point(analysis, members)
        if point < 0:
            return self._no_grasp("no_candidate", timer, debug)
        with timer("orientation"):
            rotation = np.eye(3) if camera is None else camera.rotation
            w = self._orientation(analysis, members, point, rotation)
            width = self._width(analysis, members, point, w, rotation)
        debug.update(point_index=point, timings_ms=timer.finish())
        return Grasp(
            position=analysis.frame.points[point].copy(),
            approach=rotation[:, 2].copy(),
            w=w,
            width=width,
            planner=self.name,
            camera_x=rotation[:, 0].copy(),
            debug=debug,
        )

    def _orientation(self, analysis, members, point, rotation) -> float:
        if self.config.orientation == "principal_axis":
            axis = principal_axis(analysis.frame.points, members, point, rotation, self.config)
            if axis is not None:
                return fold_angle(math.atan2(axis[1], axis[0]) + math.pi / 2)
        return normal_orientation(analysis.normals[point], rotation)

    def _width(self, analysis, members, point, w, rotation) -> float:
        if self.config.width_mode == "fixed":
            return self.config.opening_width
        return measured_width(analysis.frame.points, members, point, w, rotation, self.config)

    def _no_grasp(self, code: str, timer: StepTimer, debug: dict) -> NoGrasp:
        debug["timings_ms"] = timer.finish()
        count = debug.get("candidate_min", self.config.candidate_min)
        reason = _REASONS.get(code, code).format(cfg=self.config, count=count)
        return NoGrasp(reason=reason, planner=self.name, code=code, debug=debug)


_REASONS = {
    "empty_cloud": "the cloud has no finite point with positive depth",
    "empty_roi": "no point of the cloud lies in the region of interest",
    "too_many_points": "more than {cfg.max_points} points after preprocessing; narrow the ROI",
    "no_candidate": "no wrinkle of >= {count} points",
}


def analyze(
    cloud: np.ndarray, camera: CameraPose | None, cfg: ConvexWrinkleConfig, timer: StepTimer
) -> WrinkleAnalysis | str:
    """Steps 1-3 of Algorithm 1 and the per-point scores; a NoGrasp code when it cannot."""
    with timer("roi"):
        frame = preprocess.preprocess(cloud, camera, cfg.roi, cfg.preprocess)
    if frame.num_valid == 0:
        return "empty_cloud"
    if frame.too_large or len(frame.points) > cfg.max_points:
        return "too_many_points"
    if len(frame.points) == 0:
        return "empty_roi"
    with timer("knn"):
        nbr = neighbors.knn_index(
            frame.points,
            cfg.neighbor_count,
            cfg.preprocess.voxel_size,
            cfg.max_neighbor_distance,
            groups=cfg.neighbor_groups,
            origin=frame.grid_origin,
        )
    with timer("normals"):
        nrm = normals.estimate_normals(
            frame.points, nbr, cfg.normal_neighbors, frame.viewpoint, cfg.normal_backend
        )
    with timer("convexity"):  # the criterion, the scores, the border and the graph's weights
        columns = max(cfg.score_neighbors, cfg.graph_neighbors)
        near = np.ascontiguousarray(nbr[:, :columns])
        beta = math.radians(cfg.beta_thresh)
        convex, concave, scores, border, ends, packed = convexity.pair_pass(
            frame.points,
            nrm,
            near,
            beta,
            cfg.score_neighbors,
            cfg.graph_neighbors,
            cfg.equation,
            cfg.border_ratio,
        )
        eligible = np.ones(len(frame.points), dtype=bool)
        if cfg.exclude_border:
            grown = cfg.border_growth and len(border) > 0
            eligible = ~(
                convexity.grow_border(border, near, cfg.score_neighbors) if grown else border
            )
    with timer("segment"):
        min_size, candidate_min = cfg.counts(frame.point_area)
        labels = segmentation.segment_packed(len(frame.points), ends, packed, cfg.k, min_size)
    return WrinkleAnalysis(
        frame, near, nrm, convex, concave, scores, labels, eligible, min_size, candidate_min
    )


def segment(
    points, near, nrm, convex, concave, cfg: ConvexWrinkleConfig, point_area: float = math.nan
) -> np.ndarray:
    """Step 3: FH over the kNN graph weighted by Eq. (1) or (2) (from an analysis, e.g. with
    another ``k``; :func:`analyze` builds the same graph inside its pair pass). ``point_area``
    (the frame's) turns ``min_size`` into points; NaN takes it as it is."""
    ends, packed = convexity.graph_packed(
        points, near, nrm, convex, concave, cfg.graph_neighbors, cfg.equation
    )
    min_size = cfg.counts(point_area)[0]
    return segmentation.segment_packed(len(points), ends, packed, cfg.k, min_size)


def candidate_wrinkle(analysis: WrinkleAnalysis, candidate_min: int) -> Candidate | None:
    """Algorithm 2, step 1: the segment of >= ``candidate_min`` points with the highest
    ``N_convex / N_total``; ties go to the larger segment. ``None`` if no segment qualifies
    or the best has no convex point."""
    labels = analysis.labels
    sizes = np.bincount(labels)
    n_convex = np.bincount(labels, weights=analysis.convex_point, minlength=len(sizes))
    ratios = n_convex / sizes
    eligible = np.flatnonzero(sizes >= candidate_min)
    if len(eligible) == 0:
        return None
    best = eligible[np.lexsort((-sizes[eligible], -ratios[eligible]))[0]]
    if ratios[best] <= 0:
        return None
    return Candidate(int(best), float(ratios[best]), sizes, ratios)


def grasp_point(analysis: WrinkleAnalysis, members: np.ndarray) -> int:
    """Algorithm 2, step 2: the eligible member with the highest score (-1 if none)."""
    allowed = members[analysis.eligible[members]]
    if len(allowed) == 0:
        return -1
    return int(allowed[np.argmax(analysis.scores[allowed])])


def normal_orientation(normal: np.ndarray, rotation: np.ndarray) -> float:
    """§3.2: the fingers close along the grasp point's normal projected on the image plane.

    The paper writes ``w = arctan(n_x / n_y)``, the angle of ``(n_x, n_y)`` from the camera y
    axis. In the convention of :class:`base.Grasp` (right-handed about the optical axis, from
    the camera x axis) the same closing direction is ``w = atan2(n_y, n_x)``, folded by pi;
    ``n`` is expressed in the camera frame. A normal along the optical axis gives ``w = 0``.
    """
    n_cam = rotation.T @ normal
    if math.hypot(n_cam[0], n_cam[1]) == 0.0:
        return 0.0
    return fold_angle(math.atan2(n_cam[1], n_cam[0]))


def _local_members(points, members, point, radius) -> np.ndarray:
    near = np.linalg.norm(points[members] - points[point], axis=1) <= radius
    return members[near]


def principal_axis(points, members, point, rotation, cfg: ConvexWrinkleConfig) -> np.ndarray | None:
    """Variant: the candidate's principal axis near the grasp point, in camera (x, y).

    The candidate's points within ``axis_radius`` of the grasp point, projected on the image
    plane; the axis of largest variance is along the wrinkle, so the fingers close across it.
    ``None`` when fewer than three points or no dominant direction.
    """
    local = _local_members(points, members, point, cfg.axis_radius)
    if len(local) < 3:
        return None
    xy = (points[local] @ rotation)[:, :2]
    values, vectors = np.linalg.eigh(np.cov(xy, rowvar=False))
    if not np.isfinite(values).all() or values[1] <= values[0] * (1 + 1e-9):
        return None
    return vectors[:, 1]


def measured_width(points, members, point, w, rotation, cfg: ConvexWrinkleConfig) -> float:
    """Variant (the paper's future work): the wrinkle's width across the closing direction.

    The candidate's points near the grasp point (within ``axis_radius``, and within a quarter
    of it along the wrinkle) are projected on the closing direction; the 5-95 % spread plus a
    clearance on each side, clipped to ``[min_width, max_width]``.
    """
    local = _local_members(points, members, point, cfg.axis_radius)
    offsets = (points[local] - points[point]) @ rotation
    closing = np.array([math.cos(w), math.sin(w)])
    along = np.array([-math.sin(w), math.cos(w)])
    slab = np.abs(offsets[:, :2] @ along) <= cfg.axis_radius / 4
    across = offsets[slab, :2] @ closing
    if len(across) < 2:
        return cfg.opening_width
    low, high = np.percentile(across, [5, 95])
    width = float(high - low) + 2 * cfg.width_clearance
    return float(np.clip(width, cfg.min_width, cfg.max_width))


def _check(condition: bool, message: str) -> None:
    if not condition:
        raise ConfigError(f"ConvexWrinkleConfig: {message}")
