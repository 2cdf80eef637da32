"""The planner contract: camera pose, intrinsics, the grasp and its absence.

Every planner maps ``(cloud, camera)`` to a :class:`Grasp` or a :class:`NoGrasp`:

* ``cloud`` is an ``(N, 3)`` float array **in the camera frame** (OpenCV convention: x right,
  y down, z along the optical axis, forward). NaN rows and rows with ``z <= 0`` (zero depth)
  are invalid pixels and are dropped. An organised ``(H, W, 3)`` array is accepted and
  flattened.
* ``camera`` is a :class:`CameraPose` (camera-to-world, world z up) or ``None``. With
  ``None`` the planner works in the camera frame itself, "up" being toward the camera
  (``-z``), which is the case of a PLY saved straight from a RealSense D435.

Planners import no MuJoCo: the same call runs on a simulated frame and on a real capture.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, Protocol

import numpy as np

from towelsim.errors import PlannerInputError

#: tolerance on ``R^T R = I`` and ``det R = 1`` for a camera rotation
ORTHONORMAL_TOL = 1e-5


@dataclasses.dataclass(frozen=True)
class CameraPose:
    """Pose of the camera in the world: ``p_world = rotation @ p_camera + position``.

    The camera frame is OpenCV's (x right, y down, z = optical axis, forward); the world has z
    up. A camera 0.8 m above the table looking straight down is
    ``CameraPose.looking_down(0.8)``.

    Attributes:
        position: (3,) camera centre in the world, metres.
        rotation: (3, 3) rotation camera-to-world; its columns are the camera axes in the world.
    """

    position: np.ndarray
    rotation: np.ndarray

    def __post_init__(self) -> None:
        position = _as_float_array(self.position, (3,), "CameraPose.position")
        rotation = _as_float_array(self.rotation, (3, 3), "CameraPose.rotation")
        _check_rotation(rotation)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "rotation", rotation)

    @classmethod
    def identity(cls) -> CameraPose:
        """The camera frame taken as the world (no rotation, origin at the camera)."""
        return cls(np.zeros(3), np.eye(3))

    @classmethod
    def looking_down(cls, height: float, x: float = 0.0, y: float = 0.0) -> CameraPose:
        """A camera at ``(x, y, height)`` with its optical axis along world ``-z``.

        Camera x is world +x and camera y is world -y (so image "down" is world -y).
        """
        rotation = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
        return cls(np.array([x, y, height], dtype=float), rotation)

    @property
    def optical_axis(self) -> np.ndarray:
        """The optical axis (camera +z) in the world."""
        return self.rotation[:, 2].copy()

    def to_world(self, points: np.ndarray) -> np.ndarray:
        """Map ``(N, 3)`` camera-frame points to the world."""
        points = np.asarray(points, dtype=float)
        return points @ self.rotation.T + self.position

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """Map ``(N, 3)`` world points to the camera frame."""
        points = np.asarray(points, dtype=float)
        return (points - self.position) @ self.rotation

    def to_dict(self) -> dict[str, list]:
        return {"position": self.position.tolist(), "rotation": self.rotation.tolist()}


@dataclasses.dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a depth image, pixels. ``u = fx x / z + cx``, ``v = fy y / z + cy``."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        values = (self.width, self.height, self.fx, self.fy, self.cx, self.cy)
        if not all(math.isfinite(float(v)) for v in values):
            raise PlannerInputError(f"Intrinsics must be finite, got {values}")
        if self.width < 1 or self.height < 1 or self.fx <= 0 or self.fy <= 0:
            raise PlannerInputError(
                f"Intrinsics need width, height >= 1 and fx, fy > 0, got {values}"
            )

    @classmethod
    def d435(cls, width: int = 848, height: int = 480) -> Intrinsics:
        """RealSense D435 depth intrinsics (87 x 58 degree field of view) at a resolution."""
        fx = 0.5 * width / math.tan(math.radians(87.0) / 2)
        fy = 0.5 * height / math.tan(math.radians(58.0) / 2)
        return cls(width, height, fx, fy, (width - 1) / 2, (height - 1) / 2)

    def project(self, points: np.ndarray) -> np.ndarray:
        """Project ``(N, 3)`` camera-frame points to ``(N, 2)`` pixel coordinates ``(u, v)``."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        z = points[:, 2]
        return np.stack(
            [self.fx * points[:, 0] / z + self.cx, self.fy * points[:, 1] / z + self.cy], 1
        )


@dataclasses.dataclass
class Grasp:
    """A top-down two-finger grasp.

    Frames: ``position``, ``approach`` and :meth:`closing_direction` are in the **world** when the
    planner was given a :class:`CameraPose`, and in the **camera frame** when ``camera=None``.

    Orientation: the gripper moves along ``approach`` (the camera's optical axis, as in the
    paper, §3.2). ``w`` (radians, in ``[-pi/2, pi/2)``) is a right-handed rotation about the
    approach axis, measured from the camera's x axis. The finger closing direction is::

        closing = cos(w) * camera_x + sin(w) * camera_y

    so ``w = 0`` closes the fingers along the image rows (camera x), and ``w = pi/2`` along the
    image columns (camera y, image "down"). The gripper is symmetric, so ``w`` and ``w + pi``
    are the same grasp and ``w`` is folded into ``[-pi/2, pi/2)``.

    Attributes:
        position: (3,) grasp point, metres.
        approach: (3,) unit approach direction (optical axis).
        w: rotation about the approach axis, radians (see above).
        width: finger opening, metres.
        planner: registered name of the planner that made it.
        camera_x: (3,) the camera x axis in the frame of ``position`` (reference of ``w``).
        debug: per-step intermediate results (segments, scores, timings in ms); not serialised
            except ``debug["timings_ms"]``.
    """

    position: np.ndarray
    approach: np.ndarray
    w: float
    width: float
    planner: str
    camera_x: np.ndarray = dataclasses.field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    debug: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return True

    def __repr__(self) -> str:
        """One line: where, how turned, how wide (``debug`` is left out: ``grasp.debug``)."""
        x, y, z = (float(v) for v in self.position)
        return (
            f"Grasp(position=({x:.4f}, {y:.4f}, {z:.4f}) m, w={float(self.w):.3f} rad, "
            f"width={float(self.width) * 1e3:.1f} mm, planner={self.planner!r})"
        )

    def closing_direction(self) -> np.ndarray:
        """Unit direction along which the fingers close, in the frame of ``position``."""
        camera_y = np.cross(self.approach, self.camera_x)
        return math.cos(self.w) * self.camera_x + math.sin(self.w) * camera_y

    def rotation_matrix(self) -> np.ndarray:
        """Gripper frame as columns ``(closing, approach x closing, approach)``."""
        closing = self.closing_direction()
        return np.stack([closing, np.cross(self.approach, closing), self.approach], axis=1)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (positions as lists, ``w`` in radians, width in metres)."""
        return {
            "ok": True,
            "planner": self.planner,
            "position": [float(v) for v in self.position],
            "approach": [float(v) for v in self.approach],
            "w": float(self.w),
            "width": float(self.width),
            "timings_ms": _timings(self.debug),
        }


@dataclasses.dataclass
class NoGrasp:
    """No grasp was found; ``reason`` says why in words, ``code`` in one token.

    Codes: ``empty_cloud`` (no valid point), ``empty_roi`` (no point in the region of
    interest), ``too_few_points``, ``no_candidate`` (no wrinkle of at least the candidate minimum
    of points), ``no_convex`` (no convex connection at all).
    """

    reason: str
    planner: str
    code: str = "unknown"
    debug: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return False

    def __repr__(self) -> str:
        return f"NoGrasp(code={self.code!r}, reason={self.reason!r}, planner={self.planner!r})"

    def to_dict(self) -> dict[str, Any]:
        return {
            "ok": False,
            "planner": self.planner,
            "code": self.code,
            "reason": self.reason,
            "timings_ms": _timings(self.debug),
        }


class Planner(Protocol):
    """What every registered planner provides."""

    name: str

    def plan(self, cloud: np.ndarray, camera: CameraPose | None = None) -> Grasp | NoGrasp: ...


def fold_angle(w: float) -> float:
    """Fold an angle into ``[-pi/2, pi/2)`` (a two-finger gripper is symmetric under pi)."""
    return float((w + math.pi / 2) % math.pi - math.pi / 2)


def validate_cloud(cloud: Any) -> np.ndarray:
    """Return ``cloud`` as a contiguous ``(N, 3)`` float32/float64 array, without copying when
    it already is one. Invalid rows (NaN, zero depth) are kept: preprocessing drops them.

    Raises:
        PlannerInputError: ``cloud`` is not numeric or not ``(N, 3)`` / ``(H, W, 3)``.
    """
    try:
        array = np.asarray(cloud)
    except Exception as err:  # ragged lists and the like
        raise PlannerInputError(f"cloud is not an array: {err}") from err
    if array.dtype.kind not in "fiu" or array.dtype.kind == "f" and array.itemsize < 4:
        raise PlannerInputError(f"cloud must be float32/float64 (or int), got dtype {array.dtype}")
    if array.ndim == 3 and array.shape[2] == 3:
        array = array.reshape(-1, 3)
    if array.ndim != 2 or array.shape[1] != 3:
        raise PlannerInputError(f"cloud must be (N, 3) or (H, W, 3), got shape {array.shape}")
    if array.dtype not in (np.float32, np.float64):
        array = array.astype(np.float64)
    return np.ascontiguousarray(array)


def validate_camera(camera: Any) -> CameraPose | None:
    """Accept ``None`` or a :class:`CameraPose`; anything else is a PlannerInputError."""
    if camera is None or isinstance(camera, CameraPose):
        return camera
    raise PlannerInputError(f"camera must be a CameraPose or None, got {type(camera).__name__}")


def _timings(debug: Mapping[str, Any]) -> dict[str, float]:
    return {k: round(float(v), 3) for k, v in debug.get("timings_ms", {}).items()}


def _as_float_array(value: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise PlannerInputError(f"{name} must be a float array of shape {shape}") from err
    if array.shape != shape:
        raise PlannerInputError(f"{name} must have shape {shape}, got {array.shape}")
    if not np.isfinite(array).all():
        raise PlannerInputError(f"{name} must be finite, got {array.tolist()}")
    array.setflags(write=False)
    return array


def _check_rotation(rotation: np.ndarray) -> None:
    error = np.abs(rotation.T @ rotation - np.eye(3)).max()
    if error > ORTHONORMAL_TOL or abs(np.linalg.det(rotation) - 1.0) > ORTHONORMAL_TOL:
        raise PlannerInputError(
            "CameraPose.rotation must be a proper rotation (orthonormal, det +1); "
            f"|R^T R - I| = {error:.2e}, det = {np.linalg.det(rotation):.6f}"
        )
