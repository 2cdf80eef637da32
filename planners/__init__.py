"""Grasp planners on point clouds; they import no MuJoCo and run on real D435 captures too.

Every planner maps ``(cloud, camera)`` to a :class:`Grasp` or a :class:`NoGrasp`::

    from towelsim import planners
    grasp = planners.get("convex_wrinkle").plan(cloud, camera)

Importing this package compiles nothing and imports neither Open3D nor MuJoCo; numba kernels
compile (and are cached on disk) on first use.
"""

from __future__ import annotations

from .base import CameraPose, Grasp, Intrinsics, NoGrasp, Planner, fold_angle
from .convex_wrinkle import ConvexWrinkleConfig, ConvexWrinklePlanner
from .highest_point import HighestPointConfig, HighestPointPlanner
from .preprocess import PreprocessConfig, RoiConfig
from .registry import REGISTRY, default_config, get, names, register, unregister

__all__ = [
    "REGISTRY",
    "CameraPose",
    "ConvexWrinkleConfig",
    "ConvexWrinklePlanner",
    "Grasp",
    "HighestPointConfig",
    "HighestPointPlanner",
    "Intrinsics",
    "NoGrasp",
    "Planner",
    "PreprocessConfig",
    "RoiConfig",
    "default_config",
    "fold_angle",
    "get",
    "names",
    "register",
    "unregister",
]
