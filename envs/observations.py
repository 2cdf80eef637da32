"""The observation of a towel-picking environment: D435 depth, optional cloud and ROI mask.

Every observation is a dict of fresh arrays (never views of the environment's buffers):

* ``"depth"``: (H, W) float32, metres, 0 = no depth (as the D435 reports it);
* ``"cloud"`` (``observe_cloud``): (H, W, 3) float32, the organised camera-frame cloud,
  0 where the depth is invalid;
* ``"roi_mask"`` (``observe_roi_mask``): (H, W) int8, 1 where the pixel's point lies in
  the scene's ROI.

H, W are the D435 mode divided by ``decimation``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from gymnasium import spaces
from towelsim.planners.base import Intrinsics

from towelsim.sensing.sensor import D435Config, NoiseConfig, deproject

from .actions import ViewGeometry
from .config import TowelPickConfig


def sensor_config(cfg: TowelPickConfig) -> D435Config:
    width, height = cfg.resolution
    return D435Config(width=width, height=height, noise=NoiseConfig() if cfg.noise else None)


def observed_intrinsics(cfg: TowelPickConfig) -> Intrinsics:
    """Intrinsics of the decimated image: block ``(i, j)`` of ``k × k`` pixels is one pixel
    at the blocks' centre."""
    full = sensor_config(cfg).intrinsics()
    k = cfg.decimation
    height, width = cfg.observed_shape
    return Intrinsics(
        width,
        height,
        full.fx / k,
        full.fy / k,
        (full.cx + 0.5) / k - 0.5,
        (full.cy + 0.5) / k - 0.5,
    )


def observation_space(cfg: TowelPickConfig) -> spaces.Dict:
    sensor = sensor_config(cfg)
    shape = cfg.observed_shape
    items = {"depth": spaces.Box(0.0, sensor.max_range, shape=shape, dtype=np.float32)}
    if cfg.observe_cloud:
        k = observed_intrinsics(cfg)
        reach_x = sensor.max_range * max(k.cx, k.width - 1 - k.cx) / k.fx
        reach_y = sensor.max_range * max(k.cy, k.height - 1 - k.cy) / k.fy
        low = np.broadcast_to(np.float32([-reach_x, -reach_y, 0.0]), (*shape, 3))
        high = np.broadcast_to(np.float32([reach_x, reach_y, sensor.max_range]), (*shape, 3))
        items["cloud"] = spaces.Box(low * 1.001, high * 1.001, dtype=np.float32)
    if cfg.observe_roi_mask:
        items["roi_mask"] = spaces.MultiBinary(shape)
    return spaces.Dict(items)


def decimate(depth: np.ndarray, k: int) -> np.ndarray:
    """Median of the valid (> 0) pixels of every ``k × k`` block (the lower median for an
    even count); 0 where a block has none. ``k = 1`` returns a copy."""
    if k == 1:
        return np.array(depth, dtype=np.float32)
    h, w = depth.shape[0] // k, depth.shape[1] // k
    blocks = depth[: h * k, : w * k].reshape(h, k, w, k).transpose(0, 2, 1, 3).reshape(h, w, -1)
    valid = blocks > 0
    count = valid.sum(axis=-1)
    ordered = np.sort(np.where(valid, blocks, np.inf), axis=-1)
    index = np.maximum(count - 1, 0) // 2
    median = np.take_along_axis(ordered, index[..., None], axis=-1)[..., 0]
    return np.where(count > 0, median, 0.0).astype(np.float32)


def subsample(image: np.ndarray, k: int) -> np.ndarray:
    """The centre pixel of every ``k × k`` block (for labels, which have no median)."""
    if k == 1:
        return image.copy()
    h, w = image.shape[0] // k, image.shape[1] // k
    return image[k // 2 : h * k : k, k // 2 : w * k : k][:h, :w].copy()


def make_observation(depth: np.ndarray, view: ViewGeometry, cfg: TowelPickConfig) -> dict:
    """The observation dict for an observed (already decimated) depth image."""
    obs = {"depth": depth.copy()}
    if not (cfg.observe_cloud or cfg.observe_roi_mask):
        return obs
    cloud = deproject(depth, view.intrinsics)
    if cfg.observe_roi_mask:
        world = view.camera.to_world(cloud.reshape(-1, 3)).reshape(cloud.shape)
        obs["roi_mask"] = view.roi.contains(world).astype(np.int8)
    if cfg.observe_cloud:
        obs["cloud"] = np.nan_to_num(cloud, nan=0.0).astype(np.float32)
    return obs


def with_decimation(view: ViewGeometry, cfg: TowelPickConfig) -> ViewGeometry:
    return dataclasses.replace(view, intrinsics=observed_intrinsics(cfg))


def mask_axis(depth: np.ndarray, view: ViewGeometry, grasp, radius: float) -> np.ndarray:
    """``depth`` with 0 (no depth) wherever the deprojected point lies within ``radius``
    of ``grasp``'s approach axis: the observed image's form of
    ``towelsim.runs.replan.without_axis``, which removes those points from a planner's cloud."""
    from towelsim.runs.replan import off_axis_distance

    cloud = deproject(depth, view.intrinsics).reshape(-1, 3)
    valid = np.isfinite(cloud).all(axis=1)
    near = np.zeros(len(cloud), dtype=bool)
    near[valid] = off_axis_distance(cloud[valid], view.camera, grasp) < radius
    out = np.array(depth, dtype=np.float32, copy=True)
    out.reshape(-1)[near] = 0.0
    return out
