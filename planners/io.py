"""Reading and writing point clouds (PLY, PCD, XYZ) through Open3D, imported lazily."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from towelsim.errors import PlannerInputError

SUFFIXES = (".ply", ".pcd", ".xyz", ".xyzn", ".pts")


def read_cloud(path: str | Path) -> np.ndarray:
    """The ``(N, 3)`` float64 points of a cloud file (for a D435 PLY: the camera frame).

    Raises:
        PlannerInputError: the file is missing, has an unknown suffix, or holds no points.
    """
    path = Path(path)
    if not path.is_file():
        raise PlannerInputError(f"no such cloud file: {path}")
    if path.suffix.lower() not in SUFFIXES:
        raise PlannerInputError(f"{path}: unknown cloud format; use one of {', '.join(SUFFIXES)}")
    o3d = open3d()
    cloud = o3d.io.read_point_cloud(str(path))
    points = np.asarray(cloud.points, dtype=np.float64)
    if points.size == 0:
        raise PlannerInputError(f"{path}: no points could be read")
    return points.reshape(-1, 3)


def write_cloud(path: str | Path, points: np.ndarray) -> Path:
    """Write finite rows of ``points`` to a PLY/PCD file; returns the path."""
    o3d = open3d()
    path = Path(path)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    points = points[np.isfinite(points).all(axis=1)]
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    if not o3d.io.write_point_cloud(str(path), cloud):
        raise PlannerInputError(f"could not write {path}")
    return path


def open3d():
    """Open3D, imported on first use, its C++ log at errors only: its warnings go to
    standard output, where they would break ``towelsim plan --json`` (what a failed read
    means is raised here as a ``PlannerInputError`` instead)."""
    import open3d as o3d

    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    return o3d
