"""Pictures like the paper's Figures 1d, 6 and 9 (matplotlib, headless Agg backend).

* :func:`plot_wrinkles` - the cloud seen from above, convex wrinkles in blue, the candidate in
  green and the grasp point as a red disc of 1 cm radius (the paper's sphere), the fingers'
  closing direction as a red bar of the opening width.
* :func:`plot_grasp_on_image` - the grasp projected onto the depth image (Figure 1d).
* :func:`plot_segments` - one panel of segments (Figure 6), used by the k sweep.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .base import CameraPose, Grasp, Intrinsics, NoGrasp

#: segments at least this convex (N_convex / N_total) are drawn as convex wrinkles
CONVEX_RATIO = 0.5


def _figure(ncols: int = 1, size: float = 6.0):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=(size * ncols, size * 0.8), squeeze=False)
    return plt, fig, axes[0]


def wrinkle_colors(analysis, candidate, min_size: int) -> np.ndarray:
    """RGB per point: grey, blue for convex wrinkles, green for the candidate."""
    colors = np.tile([0.75, 0.75, 0.75], (len(analysis.labels), 1))
    if candidate is None:
        return colors
    wrinkle = (candidate.ratios >= CONVEX_RATIO) & (candidate.sizes >= min_size)
    colors[wrinkle[analysis.labels]] = [0.15, 0.35, 0.95]
    colors[analysis.labels == candidate.label] = [0.1, 0.75, 0.2]
    return colors


def plot_wrinkles(result: Grasp | NoGrasp, path: str | Path, min_size: int = 350) -> Path:
    """Figure 9: the cloud from above with wrinkles, candidate and grasp."""
    analysis = result.debug.get("analysis")
    frame = analysis.frame if analysis is not None else result.debug.get("frame")
    plt, fig, (ax,) = _figure()
    if frame is not None and len(frame.points):
        points = frame.points
        if analysis is not None:
            colors = wrinkle_colors(analysis, result.debug.get("candidate"), min_size)
        else:
            colors = plt.cm.viridis(_normalise(points @ frame.up))[:, :3]
        ax.scatter(points[:, 0], points[:, 1], c=colors, s=1.0, linewidths=0)
    if isinstance(result, Grasp):
        _draw_grasp(ax, result)
    ax.set_aspect("equal")
    if frame is not None and frame.up[2] < 0:
        ax.invert_yaxis()  # camera frame: y points down, as in the image
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(_title(result))
    return _save(plt, fig, path)


def grasp_pictures(grasp, cloud, camera, run_dir: str | Path, name: str) -> dict[str, str]:
    """One try's grasp as two pictures under ``run_dir``: ``NAME_cloud.png`` (the cloud with
    its wrinkles and the grasp, Figure 9 b/e) and ``NAME_image.png`` (the grasp on the depth
    image); their paths relative to ``run_dir``."""
    run_dir = Path(run_dir)
    cloud_png, image_png = f"{name}_cloud.png", f"{name}_image.png"
    plot_wrinkles(grasp, run_dir / cloud_png)
    plot_grasp_on_image(grasp, cloud, run_dir / image_png, camera=camera)
    return {"cloud_png": cloud_png, "image_png": image_png}


def _draw_grasp(ax, grasp: Grasp) -> None:
    import matplotlib.patches as patches

    x, y = grasp.position[:2]
    ax.add_patch(patches.Circle((x, y), 0.01, color="red", alpha=0.8))
    c = grasp.closing_direction()[:2]
    half = 0.5 * grasp.width * c / max(np.linalg.norm(c), 1e-12)
    ax.plot([x - half[0], x + half[0]], [y - half[1], y + half[1]], color="red", lw=2.5)


def plot_grasp_on_image(
    result: Grasp | NoGrasp,
    cloud: np.ndarray,
    path: str | Path,
    intrinsics: Intrinsics | None = None,
    camera: CameraPose | None = None,
) -> Path:
    """Figure 1d: the depth image with the grasp drawn as the two fingers' positions."""
    intrinsics = intrinsics or Intrinsics.d435()
    depth = depth_image(cloud, intrinsics)
    plt, fig, (ax,) = _figure()
    ax.imshow(depth, cmap="gray_r")
    if isinstance(result, Grasp):
        centre = result.position if camera is None else camera.to_camera(result.position[None])[0]
        half = 0.5 * result.width * result.closing_direction()
        if camera is not None:
            half = camera.rotation.T @ half
        fingers = intrinsics.project(np.stack([centre - half, centre, centre + half]))
        ax.plot(fingers[[0, 2], 0], fingers[[0, 2], 1], color="red", lw=2)
        ax.plot(fingers[[0, 2], 0], fingers[[0, 2], 1], "s", color="red", ms=7)
        ax.plot(*fingers[1], "o", color="yellow", ms=5)
    ax.set_xlim(0, intrinsics.width)
    ax.set_ylim(intrinsics.height, 0)
    ax.set_title(_title(result))
    return _save(plt, fig, path)


def depth_image(cloud: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """Z-buffer the camera-frame cloud into an image (NaN where nothing projects)."""
    cloud = np.asarray(cloud, dtype=float).reshape(-1, 3)
    cloud = cloud[np.isfinite(cloud).all(axis=1) & (cloud[:, 2] > 0)]
    image = np.full((intrinsics.height, intrinsics.width), np.inf)
    if len(cloud):
        uv = np.round(intrinsics.project(cloud)).astype(np.int64)
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < intrinsics.width)
        inside &= (uv[:, 1] >= 0) & (uv[:, 1] < intrinsics.height)
        np.minimum.at(image, (uv[inside, 1], uv[inside, 0]), cloud[inside, 2])
    image[np.isinf(image)] = np.nan
    return image


def plot_segments(ax, analysis, candidate_ratios, sizes, min_size: int, title: str) -> None:
    """One Figure-6 panel: each convex wrinkle its own colour, the rest grey."""
    rng = np.random.default_rng(0)
    palette = rng.uniform(0.1, 0.9, (len(sizes), 3))
    wrinkle = (candidate_ratios >= CONVEX_RATIO) & (sizes >= min_size)
    colors = np.where(wrinkle[analysis.labels, None], palette[analysis.labels], 0.8)
    points = analysis.frame.points
    ax.scatter(points[:, 0], points[:, 1], c=colors, s=0.6, linewidths=0)
    ax.set_aspect("equal")
    ax.set_title(title)
    ax.set_xticks([])
    ax.set_yticks([])


def _title(result: Grasp | NoGrasp) -> str:
    if isinstance(result, Grasp):
        w_deg, width_mm = np.degrees(result.w), 1e3 * result.width
        return f"{result.planner}: w = {w_deg:.1f} deg, width {width_mm:.0f} mm"
    return f"{result.planner}: no grasp ({result.code})"


def _normalise(values: np.ndarray) -> np.ndarray:
    span = np.ptp(values) if len(values) else 0.0
    return (values - values.min()) / span if span > 0 else np.zeros_like(values)


def _save(plt, fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
