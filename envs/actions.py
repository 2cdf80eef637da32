"""The action of a towel-picking environment and its conversion to a 3-D grasp.

An action is ``(u, v, w)`` or ``(u, v, w, width)``, each in [-1, 1]:

* ``u``, ``v``: the grasp pixel of the observed depth image, normalised: ``-1`` is the
  centre of the first column (row), ``+1`` the centre of the last;
* ``w``: the rotation about the approach axis, ``w * pi/2`` radians from the camera x axis
  (the planners' convention, ``towelsim.planners.base.Grasp``);
* ``width``: the finger opening, mapped linearly onto ``TowelPickConfig.width_range``.

The 3-D grasp point is the observed (noisy) depth at that pixel deprojected with the
camera intrinsics: what a real system would do with the same image. Where the pixel has no
depth (a hole: stereo shadow, dropout, edge), the nearest valid pixel within
``hole_radius`` is used instead; if there is none, the try is a ``no_grasp``, and so is a
point outside the ROI's footprint (``roi_only``: the basket interior, the table's reachable
working area). The gripper approaches along the camera's optical axis, as the paper's planners do.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from gymnasium import spaces
from towelsim.planners.base import CameraPose, Grasp, Intrinsics, fold_angle

from towelsim.errors import TowelsimError
from towelsim.sim.layouts import Box

from .config import TowelPickConfig


class InvalidActionError(TowelsimError, ValueError):
    """An action that is not a finite vector of the action space's shape."""


@dataclasses.dataclass(frozen=True)
class ViewGeometry:
    """What is needed to turn pixels of the observation into world points and back.

    Attributes:
        intrinsics: pinhole intrinsics of the *observed* depth image (after decimation).
        camera: camera-to-world pose (OpenCV camera frame).
        roi: the scene's region of interest (world box) handed to planners.
    """

    intrinsics: Intrinsics
    camera: CameraPose
    roi: Box

    def to_dict(self) -> dict:
        """A fresh JSON-ready dict (for ``info["view"]``)."""
        return {
            "intrinsics": dataclasses.asdict(self.intrinsics),
            "camera": self.camera.to_dict(),
            "roi": {"lo": list(self.roi.lo), "hi": list(self.roi.hi)},
        }

    @classmethod
    def from_dict(cls, d: dict) -> ViewGeometry:
        return cls(
            Intrinsics(**d["intrinsics"]),
            CameraPose(np.asarray(d["camera"]["position"]), np.asarray(d["camera"]["rotation"])),
            Box(tuple(d["roi"]["lo"]), tuple(d["roi"]["hi"])),
        )


@dataclasses.dataclass
class ExecutedGrasp:
    """The grasp an action became (world frame)."""

    pixel: tuple[int, int]  # (u, v) of the observed image whose depth was used
    requested_pixel: tuple[int, int]
    position: np.ndarray
    approach: np.ndarray
    closing: np.ndarray
    w: float
    width: float

    def as_grasp(self, camera: CameraPose) -> Grasp:
        """The planners' :class:`Grasp` of this action (what ``towelsim.runs.trial.PickTry``
        executes and records; its closing direction is :attr:`closing`)."""
        return Grasp(
            self.position, self.approach, self.w, self.width, "action", camera.rotation[:, 0]
        )

    def to_dict(self) -> dict:
        return {
            "pixel": list(self.pixel),
            "requested_pixel": list(self.requested_pixel),
            "position": [float(x) for x in self.position],
            "approach": [float(x) for x in self.approach],
            "closing": [float(x) for x in self.closing],
            "w": float(self.w),
            "width": float(self.width),
        }


def action_space(cfg: TowelPickConfig) -> spaces.Box:
    """``Box(-1, 1, (3,))``, or ``(4,)`` with the opening width."""
    return spaces.Box(-1.0, 1.0, shape=(4 if cfg.action_width else 3,), dtype=np.float32)


def action_pixel(action: np.ndarray, shape: tuple[int, int]) -> tuple[int, int]:
    """The pixel (u, v) an action points at, for an image of ``shape`` (height, width)."""
    height, width = shape
    u = round((float(action[0]) + 1.0) * 0.5 * (width - 1))
    v = round((float(action[1]) + 1.0) * 0.5 * (height - 1))
    return int(u), int(v)


def nearest_valid_pixel(
    depth: np.ndarray, pixel: tuple[int, int], radius: int
) -> tuple[int, int] | None:
    """The valid (finite, > 0) pixel nearest to ``pixel`` within a square of ``radius``;
    ties go to the first in row-major order. ``None`` if there is none."""
    u, v = pixel
    height, width = depth.shape
    u0, u1 = max(0, u - radius), min(width, u + radius + 1)
    v0, v1 = max(0, v - radius), min(height, v + radius + 1)
    window = depth[v0:v1, u0:u1]
    valid = np.isfinite(window) & (window > 0)
    if not valid.any():
        return None
    rows, cols = np.nonzero(valid)
    dist2 = (rows + v0 - v) ** 2 + (cols + u0 - u) ** 2
    k = int(np.argmin(dist2))
    return int(cols[k] + u0), int(rows[k] + v0)


def grasp_from_action(
    action: np.ndarray, depth: np.ndarray, view: ViewGeometry, cfg: TowelPickConfig
) -> ExecutedGrasp | str:
    """Turn an action into a grasp on the observed ``depth``; a reason string if it cannot
    be executed ("no depth ...", "outside the ROI ...")."""
    action = check_action(action, 4 if cfg.action_width else 3)
    requested = action_pixel(action, depth.shape)
    radius = max(0, round(cfg.hole_radius / cfg.decimation))
    found = nearest_valid_pixel(depth, requested, radius)
    if found is None:
        return f"no depth within {radius} px of pixel {requested}"
    u, v = found
    position = deproject(view, u, v, float(depth[v, u]))
    if cfg.roi_only and not in_footprint(view.roi, position):
        return f"outside the ROI: pixel {found} is world point {np.round(position, 3).tolist()}"
    w = float(action[2]) * 0.5 * math.pi
    approach = view.camera.optical_axis
    width = _width(action, cfg)
    grasp = Grasp(position, approach, w, width, "action", view.camera.rotation[:, 0])
    return ExecutedGrasp(
        pixel=found,
        requested_pixel=requested,
        position=position,
        approach=approach,
        closing=grasp.closing_direction(),
        w=w,
        width=width,
    )


def deproject(view: ViewGeometry, u, v, z) -> np.ndarray:
    """World points of pixels ``(u, v)`` seen at depth ``z`` (scalars or arrays of one
    shape): shape ``(..., 3)``."""
    k = view.intrinsics
    u, v, z = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (u, v, z)))
    cam = np.stack([(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z], axis=-1)
    return view.camera.to_world(cam.reshape(-1, 3)).reshape(*u.shape, 3)


def footprint_mask(roi: Box, points: np.ndarray) -> np.ndarray:
    """:func:`in_footprint` of every point of ``(..., 3)`` ``points``."""
    p = np.asarray(points, dtype=np.float64)
    lo, hi = roi.lo, roi.hi
    inside = (p[..., 0] >= lo[0]) & (p[..., 0] <= hi[0])
    return inside & (p[..., 1] >= lo[1]) & (p[..., 1] <= hi[1]) & (p[..., 2] <= hi[2])


def in_footprint(roi: Box, point: np.ndarray) -> bool:
    """Is ``point`` above the ROI's x-y footprint and below its top? (Its floor is left out:
    the ROI starts a few millimetres above the support, and a grasp on a towel lying flat
    is a grasp like any other.)"""
    return bool(footprint_mask(roi, point))


def check_action(action, size: int) -> np.ndarray:
    """The action as a float array clipped to [-1, 1]; non-finite or misshapen: an error."""
    a = np.asarray(action, dtype=np.float64).reshape(-1)
    if a.shape != (size,) or not np.isfinite(a).all():
        names = "u, v, w, width" if size == 4 else "u, v, w"
        raise InvalidActionError(
            f"an action is {size} finite numbers in [-1, 1] ({names}), "
            f"got {np.asarray(action).tolist()}"
        )
    return np.clip(a, -1.0, 1.0)


def _width(action: np.ndarray, cfg: TowelPickConfig) -> float:
    if not cfg.action_width:
        return cfg.width
    lo, hi = cfg.width_range
    return lo + 0.5 * (float(action[3]) + 1.0) * (hi - lo)


def action_from_grasp(
    position: np.ndarray, w: float, width: float, view: ViewGeometry, cfg: TowelPickConfig
) -> np.ndarray:
    """The action that points at world ``position`` with rotation ``w`` and ``width``:
    the inverse of :func:`grasp_from_action` up to pixel rounding and the measured depth."""
    k = view.intrinsics
    u, v = k.project(view.camera.to_camera(np.asarray(position, dtype=float)[None]))[0]
    a = [2.0 * u / (k.width - 1) - 1.0, 2.0 * v / (k.height - 1) - 1.0]
    a.append(fold_angle(w) / (0.5 * math.pi))
    if cfg.action_width:
        lo, hi = cfg.width_range
        a.append(2.0 * (float(np.clip(width, lo, hi)) - lo) / (hi - lo) - 1.0)
    return np.clip(np.asarray(a, dtype=np.float32), -1.0, 1.0)
