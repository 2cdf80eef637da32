"""A simulated Intel RealSense D435: depth rendering, stereo noise, deprojection, ROI.

Intrinsics (datasheet, Intel RealSense D400 series, rev. 2023): the depth field of view is
87° × 58° in the 16:9 depth modes (1280 × 720, 848 × 480, 640 × 360, 480 × 270, 424 × 240),
giving at 848 × 480 ``fx = 424 / tan 43.5° ≈ 446.8`` px and ``fy = 240 / tan 29° ≈ 433.0``
px. At 640 × 480 the D435 crops its imager horizontally; we keep square pixels at the same
vertical focal length (``fx = fy ≈ 433`` px, 73° × 58°).
Range: min-Z ≈ 0.28 m at 848 × 480; we report no depth beyond 3 m (the datasheet's ideal
range is 0.3–3 m). Both are :class:`D435Config` fields.

Noise (:class:`NoiseConfig`), applied in disparity space, as the camera measures it:

* **Axial noise.** A stereo camera measures disparity ``d = f B / z``; an RMS subpixel error
  ``σ_d`` becomes ``σ_z = z² σ_d / (f B)``, growing with z² (Grunnet-Jepsen et al., *Intel
  RealSense D400 Series Depth Camera Depth Quality*, Intel white paper, 2018). Baseline
  ``B = 50 mm``; ``σ_d ≈ 0.08`` px is the white paper's typical subpixel RMS.
* **Disparity quantisation.** Disparity is computed to 1/32 px (5 subpixel bits) and depth
  is reported in 1 mm units (Z16 with depth scale 0.001).
* **Lateral edge noise.** Pixels at a depth discontinuity get either side's depth or none
  (the "flying pixel" smear of a 5 × 5 census window): within ``edge_width`` px of a jump
  larger than ``edge_jump``, a pixel is invalidated with ``edge_invalid_prob`` or takes the
  depth of a random neighbour.
* **Invalid pixels (zero depth)**: outside the min/max range; in the stereo *shadow*, where
  the right imager (offset by the baseline along camera +x) cannot see the surface the left
  (reference) imager sees; and a small fraction of random dropouts.

Noise is drawn from the ``numpy.random.Generator`` passed to :meth:`D435.capture`;
``noise=None`` gives the exact rendered depth (ground truth).

Rendering is offscreen through ``mujoco.Renderer``; the GL backend is chosen by the
``MUJOCO_GL`` environment variable (``egl`` or ``osmesa`` on a headless machine), which
this module reads and never sets.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from towelsim.errors import SensorError
from towelsim.planners.base import CameraPose, Intrinsics
from towelsim.sim.layouts import Box, Layout

CAMERA_NAME = "d435"
#: rotation from a MuJoCo camera frame (x right, y up, looking -z) to OpenCV's
MJ_TO_CV = np.diag([1.0, -1.0, -1.0])
#: depth modes (width, height) -> (horizontal, vertical) field of view in degrees; ``None``:
#: square pixels at the vertical focal length (the 4:3 mode crops the imager)
RESOLUTIONS = {
    (1280, 720): (87.0, 58.0),
    (848, 480): (87.0, 58.0),
    (640, 480): (None, 58.0),
    (640, 360): (87.0, 58.0),
    (480, 270): (87.0, 58.0),
    (424, 240): (87.0, 58.0),
}


@dataclasses.dataclass(frozen=True)
class NoiseConfig:
    """Stereo depth noise; see the module docstring for the sources."""

    baseline: float = 0.050
    subpixel: float = 0.08
    disparity_step: float = 1.0 / 32.0
    depth_unit: float = 0.001
    edge_jump: float = 0.02
    edge_width: int = 1
    edge_invalid_prob: float = 0.5
    dropout: float = 0.001
    shadows: bool = True


@dataclasses.dataclass(frozen=True)
class D435Config:
    """Resolution and range of the simulated D435.

    Attributes:
        width, height: a D435 depth mode (:data:`RESOLUTIONS`), 848 × 480 by default.
        min_range, max_range: depth outside [min, max] metres is reported invalid (0).
        noise: the noise model, or ``None`` for exact depth.
    """

    width: int = 848
    height: int = 480
    min_range: float = 0.28
    max_range: float = 3.0
    noise: NoiseConfig | None = dataclasses.field(default_factory=NoiseConfig)

    def intrinsics(self) -> Intrinsics:
        """Pinhole intrinsics for this resolution (see the module docstring)."""
        if self.width < 1 or self.height < 1:
            raise SensorError(f"resolution must be positive, got {self.width}x{self.height}")
        if (self.width, self.height) not in RESOLUTIONS:
            raise SensorError(
                f"the D435 model supports {sorted(RESOLUTIONS)}, got {self.width}x{self.height}"
            )
        hfov, vfov = RESOLUTIONS[(self.width, self.height)]
        fy = 0.5 * self.height / math.tan(math.radians(vfov) / 2)
        fx = fy if hfov is None else 0.5 * self.width / math.tan(math.radians(hfov) / 2)
        return Intrinsics(
            self.width, self.height, fx, fy, (self.width - 1) / 2, (self.height - 1) / 2
        )


def add_camera(spec: mujoco.MjSpec, layout: Layout) -> None:
    """Mount the D435 above the workspace, looking straight down (see ``layouts``)."""
    body = spec.worldbody.add_body(name="d435_mount", pos=[0.0, 0.0, layout.camera_height])
    cam = body.add_camera(name=CAMERA_NAME)
    k = D435Config(noise=None).intrinsics()  # the default mode; D435() sets its own
    cam.sensor_size = [float(k.width), float(k.height)]  # the sensor measured in pixels
    cam.focal_pixel = [k.fx, k.fy]
    cam.resolution = [k.width, k.height]
    spec.visual.global_.offwidth = max(spec.visual.global_.offwidth, 1280)
    spec.visual.global_.offheight = max(spec.visual.global_.offheight, 720)
    spec.visual.map.znear = 0.02
    spec.visual.map.zfar = 20.0


@dataclasses.dataclass
class Frame:
    """One capture: depth (metres, 0 = invalid), optional RGB and towel ids, and geometry."""

    depth: np.ndarray
    intrinsics: Intrinsics
    camera: CameraPose
    rgb: np.ndarray | None = None
    segmentation: np.ndarray | None = None

    def cloud(self) -> np.ndarray:
        """Organised (H, W, 3) cloud in the camera frame; NaN where depth is invalid."""
        return deproject(self.depth, self.intrinsics)

    def world_cloud(self) -> np.ndarray:
        """Organised (H, W, 3) cloud in the world frame; NaN where depth is invalid."""
        cloud = self.cloud()
        return self.camera.to_world(cloud.reshape(-1, 3)).reshape(cloud.shape)

    def roi_cloud(self, roi: Box) -> np.ndarray:
        """(N, 3) camera-frame points whose world position lies in ``roi``."""
        mask = roi.contains(self.world_cloud())
        return self.cloud()[mask]


def deproject(depth: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """Depth image (H, W) in metres → organised camera-frame cloud (H, W, 3).

    Pixels with zero, negative or non-finite depth become NaN points.
    """
    depth = np.asarray(depth, dtype=np.float64)
    if depth.shape != (intrinsics.height, intrinsics.width):
        raise SensorError(
            f"depth shape {depth.shape} does not match intrinsics "
            f"{intrinsics.height}x{intrinsics.width}"
        )
    u = np.arange(intrinsics.width)
    v = np.arange(intrinsics.height)[:, None]
    z = np.where(np.isfinite(depth) & (depth > 0), depth, np.nan)
    x = (u - intrinsics.cx) * z / intrinsics.fx
    y = (v - intrinsics.cy) * z / intrinsics.fy
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1).astype(np.float32)


def add_noise(
    depth: np.ndarray,
    fx: float,
    cfg: NoiseConfig,
    min_range: float,
    max_range: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """Apply the D435 noise model to an exact depth image; 0 marks invalid pixels."""
    valid = np.isfinite(depth) & (depth > 0)
    z = np.where(valid, depth, 0.0)
    fb = fx * cfg.baseline
    if cfg.shadows:
        valid &= ~stereo_shadow(z, fb)
    valid &= rng.random(z.shape) >= cfg.dropout
    disparity = np.where(valid, fb / np.where(valid, z, 1.0), 0.0)
    disparity += rng.normal(0.0, cfg.subpixel, size=z.shape)
    disparity = np.round(disparity / cfg.disparity_step) * cfg.disparity_step
    valid &= disparity > 0
    z = np.where(valid, fb / np.where(valid, disparity, 1.0), 0.0)
    z = np.round(z / cfg.depth_unit) * cfg.depth_unit
    z = edge_noise(z, cfg, rng)
    z[(z < min_range) | (z > max_range)] = 0.0
    return z.astype(np.float32)


def stereo_shadow(depth: np.ndarray, fb: float) -> np.ndarray:
    """Pixels of the left (reference) view that the right imager cannot see.

    The right imager sits ``B`` to the camera's +x; a pixel at column ``u`` with disparity
    ``d`` is seen there at ``u - d``. It is occluded if a pixel further right in its row maps
    to the left of it in the right image (that surface is closer and covers it).
    """
    valid = depth > 0
    width = depth.shape[1]
    disparity = np.where(valid, fb / np.where(valid, depth, 1.0), 0.0)
    right_u = np.arange(width) - disparity
    right_u = np.where(valid, right_u, np.inf)
    # minimum over columns strictly to the right
    suffix_min = np.minimum.accumulate(right_u[:, ::-1], axis=1)[:, ::-1]
    beyond = np.concatenate([suffix_min[:, 1:], np.full((depth.shape[0], 1), np.inf)], axis=1)
    return valid & (beyond < right_u - 0.5)


def edge_noise(depth: np.ndarray, cfg: NoiseConfig, rng: np.random.Generator) -> np.ndarray:
    """Smear depth discontinuities: invalidate or swap edge pixels with a random neighbour."""
    z = depth.copy()
    padded = np.pad(z, 1, mode="edge")
    h, w = z.shape
    shifts = [(dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if (dy, dx) != (0, 0)]
    neighbours = np.stack([padded[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] for dy, dx in shifts])
    jump = (np.abs(neighbours - z) > cfg.edge_jump) & (neighbours > 0) & (z > 0)
    edge = jump.any(axis=0)
    for _ in range(cfg.edge_width - 1):
        edge = _dilate(edge)
    draw = rng.random(z.shape)
    pick = rng.integers(0, len(shifts), size=z.shape)
    swapped = np.take_along_axis(neighbours, pick[None], axis=0)[0]
    z[edge & (draw < cfg.edge_invalid_prob)] = 0.0
    swap = edge & (draw >= cfg.edge_invalid_prob)
    z[swap] = swapped[swap]
    return z


def _dilate(mask: np.ndarray) -> np.ndarray:
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    return out


class D435:
    """The simulated camera, bound to a compiled model that has a ``d435`` camera.

    Args:
        model: the compiled scene model (see :func:`add_camera`).
        cfg: resolution, range and noise.

    Raises:
        SensorError: the model has no D435 camera, or the resolution is not supported.
    """

    def __init__(self, model: mujoco.MjModel, cfg: D435Config | None = None):
        self.cfg = cfg or D435Config()
        self.intrinsics = self.cfg.intrinsics()
        self.model = model
        self.cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA_NAME)
        if self.cam_id < 0:
            raise SensorError(f"the model has no camera named {CAMERA_NAME!r}; see add_camera")
        k = self.intrinsics
        model.cam_sensorsize[self.cam_id] = [k.width, k.height]
        model.cam_intrinsic[self.cam_id] = [k.fx, k.fy, 0.0, 0.0]
        model.cam_resolution[self.cam_id] = [k.width, k.height]
        self._renderer: mujoco.Renderer | None = None

    @property
    def renderer(self) -> mujoco.Renderer:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(
                self.model, self.intrinsics.height, self.intrinsics.width
            )
        return self._renderer

    def pose(self, data: mujoco.MjData) -> CameraPose:
        """The camera pose in the world (OpenCV camera frame)."""
        rotation = data.cam_xmat[self.cam_id].reshape(3, 3) @ MJ_TO_CV
        return CameraPose(data.cam_xpos[self.cam_id].copy(), rotation)

    def render_depth(self, data: mujoco.MjData) -> np.ndarray:
        """Exact z-depth in metres (H, W); 0 where the camera sees nothing within range."""
        r = self.renderer
        r.enable_depth_rendering()
        r.update_scene(data, camera=self.cam_id)
        depth = r.render().astype(np.float64)
        r.disable_depth_rendering()
        far = self.model.vis.map.zfar * self.model.stat.extent
        depth[~np.isfinite(depth) | (depth >= 0.999 * far)] = 0.0
        return depth

    def render_rgb(self, data: mujoco.MjData) -> np.ndarray:
        r = self.renderer
        r.update_scene(data, camera=self.cam_id)
        return r.render().copy()

    def render_segmentation(self, data: mujoco.MjData, flex_to_towel: dict[int, int]) -> np.ndarray:
        """Per-pixel towel id (1-based, 0 = not a towel) from segmentation rendering."""
        r = self.renderer
        r.enable_segmentation_rendering()
        r.update_scene(data, camera=self.cam_id)
        seg = r.render()
        r.disable_segmentation_rendering()
        ids = np.zeros(seg.shape[:2], dtype=np.uint8)
        is_flex = seg[..., 1] == int(mujoco.mjtObj.mjOBJ_FLEX)
        for flex_id, towel in flex_to_towel.items():
            ids[is_flex & (seg[..., 0] == flex_id)] = towel + 1
        return ids

    def capture(
        self,
        data: mujoco.MjData,
        rng: np.random.Generator | None = None,
        *,
        rgb: bool = False,
        segmentation: dict[int, int] | None = None,
    ) -> Frame:
        """Render a frame. Noise (if configured) needs ``rng``.

        Raises:
            SensorError: no valid depth at all (the camera faces nothing within range).
        """
        exact = self.render_depth(data)
        if self.cfg.noise is None:
            depth = exact.astype(np.float32)
            depth[(depth < self.cfg.min_range) | (depth > self.cfg.max_range)] = 0.0
        else:
            if rng is None:
                raise SensorError("a noisy D435 needs a numpy Generator: capture(data, rng)")
            depth = add_noise(
                exact,
                self.intrinsics.fx,
                self.cfg.noise,
                self.cfg.min_range,
                self.cfg.max_range,
                rng,
            )
        if not np.any(depth > 0):
            raise SensorError(
                "the depth image has no valid pixel: the camera sees nothing within "
                f"{self.cfg.min_range}-{self.cfg.max_range} m"
            )
        return Frame(
            depth=depth,
            intrinsics=self.intrinsics,
            camera=self.pose(data),
            rgb=self.render_rgb(data) if rgb else None,
            segmentation=None
            if segmentation is None
            else self.render_segmentation(data, segmentation),
        )

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
