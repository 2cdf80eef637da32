"""Writing a captured scene to disk: images, depth, cloud, segmentation, metadata."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from towelsim.sensing.sensor import Frame

#: distinct colours for towel ids in the preview image (id 0 = background, black)
_PALETTE = np.array(
    [
        [0, 0, 0],
        [230, 25, 75],
        [60, 180, 75],
        [255, 225, 25],
        [0, 130, 200],
        [245, 130, 48],
        [145, 30, 180],
        [70, 240, 240],
        [240, 50, 230],
        [210, 245, 60],
        [250, 190, 212],
        [0, 128, 128],
        [220, 190, 255],
        [170, 110, 40],
        [255, 250, 200],
        [128, 0, 0],
        [170, 255, 195],
        [128, 128, 0],
        [255, 215, 180],
        [0, 0, 128],
        [128, 128, 128],
    ],
    dtype=np.uint8,
)


def colour_depth(depth: np.ndarray, lo: float | None = None, hi: float | None = None) -> np.ndarray:
    """(H, W) depth in metres → (H, W, 3) uint8 turbo colour map; invalid pixels black."""
    from matplotlib import colormaps

    valid = depth > 0
    if not valid.any():
        return np.zeros((*depth.shape, 3), np.uint8)
    lo = float(np.percentile(depth[valid], 1)) if lo is None else lo
    hi = float(np.percentile(depth[valid], 99)) if hi is None else hi
    scaled = np.clip((depth - lo) / max(hi - lo, 1e-6), 0.0, 1.0)
    rgb = (colormaps["turbo"](scaled)[..., :3] * 255).astype(np.uint8)
    rgb[~valid] = 0
    return rgb


def colour_segmentation(ids: np.ndarray) -> np.ndarray:
    """(H, W) towel ids → (H, W, 3) uint8 preview, one colour per towel."""
    return _PALETTE[np.asarray(ids) % len(_PALETTE)]


def write_frame(out: Path, frame: Frame, roi_cloud: np.ndarray | None = None) -> dict[str, str]:
    """Write every product of a frame into ``out``; returns {product: file name}.

    ``cloud.ply`` is the camera-frame cloud (optical axis +z), as a D435 saves it; when
    ``roi_cloud`` is given, ``cloud_roi.ply`` holds the points inside the ROI.
    ``segmentation.png`` stores the towel id per pixel as its grey value (0 = no towel);
    ``segmentation_preview.png`` colours it for viewing.
    """
    import imageio.v3 as iio

    from towelsim.planners.io import write_cloud

    out.mkdir(parents=True, exist_ok=True)
    files = {}
    if frame.rgb is not None:
        iio.imwrite(out / "rgb.png", frame.rgb)
        files["rgb"] = "rgb.png"
    np.save(out / "depth.npy", frame.depth.astype(np.float32))
    span = (None, None)
    if roi_cloud is not None and len(roi_cloud):  # colour range of the towels, not the floor
        span = (float(np.nanmin(roi_cloud[:, 2])), float(np.nanmax(roi_cloud[:, 2])))
    iio.imwrite(out / "depth.png", colour_depth(frame.depth, *span))
    files.update(depth="depth.npy", depth_preview="depth.png")
    cloud = frame.cloud().reshape(-1, 3)
    write_cloud(out / "cloud.ply", cloud)
    files["cloud"] = "cloud.ply"
    if roi_cloud is not None and len(roi_cloud):
        write_cloud(out / "cloud_roi.ply", roi_cloud)
        files["cloud_roi"] = "cloud_roi.ply"
    if frame.segmentation is not None:
        iio.imwrite(out / "segmentation.png", frame.segmentation.astype(np.uint8))
        iio.imwrite(out / "segmentation_preview.png", colour_segmentation(frame.segmentation))
        files.update(
            segmentation="segmentation.png", segmentation_preview="segmentation_preview.png"
        )
    return files


def write_json(path: Path, record: dict) -> None:
    path.write_text(json.dumps(record, indent=2, sort_keys=False, default=jsonable) + "\n")


def jsonable(value):
    """``json.dumps(..., default=jsonable)``: NumPy arrays and scalars, paths."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
