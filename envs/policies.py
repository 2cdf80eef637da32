"""Policies for the towel-picking environments: the paper's planners, and random grasps.

A policy is a callable ``policy(obs, info) -> action``. Planners need the geometry of the
view (intrinsics of the observed image, camera pose, ROI); a :class:`PlannerPolicy` takes
it from ``info["view"]``, which every ``reset`` and ``step`` returns, or from ``view=``
(``env.unwrapped.view`` after a reset)::

    env = gymnasium.make("towelsim/TowelPickTable-v0", num_towels=3)
    policy = PlannerPolicy("convex_wrinkle")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(policy(obs, info))

The planner sees what an agent sees: the observed (noisy, possibly decimated) depth,
deprojected and cropped to the ROI. Its parameters (point counts of wrinkles) are the
paper's, set for full-resolution frames: compare planners with ``decimation=1``.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from towelsim import planners
from towelsim.errors import ConfigError
from towelsim.sensing.sensor import deproject

from .actions import ViewGeometry, action_from_grasp
from .config import TowelPickConfig


def no_grasp_action(config: TowelPickConfig) -> np.ndarray:
    """The action a policy takes when it has no grasp: the image corner (-1, -1), outside
    the ROI, with w = 0 (and the smallest width)."""
    action = [-1.0, -1.0, 0.0, -1.0] if config.action_width else [-1.0, -1.0, 0.0]
    return np.asarray(action, dtype=np.float32)


class PlannerPolicy:
    """A registered planner (``towelsim.planners.names()``) as a policy.

    Args:
        planner: planner name, e.g. "convex_wrinkle" or "highest_point".
        view: the view geometry; if ``None``, taken from ``info["view"]`` at every call.
        config: the environment's config (for ``action_width``; default: no width).
        **overrides: planner config fields (``planners.get(name, **overrides)``).

    When the planner finds no grasp (``NoGrasp``; ``last_reason`` says why), the action
    is :func:`no_grasp_action`, the image corner (-1, -1): it lies outside the ROI of both
    scenes, so the environment scores a ``no_grasp`` try without moving the robot, as
    ``towelsim.runs.trial.TrialRunner`` does.
    """

    def __init__(
        self,
        planner: str,
        view: ViewGeometry | None = None,
        config: TowelPickConfig | None = None,
        **overrides,
    ):
        self.name = planner
        self.planner = planners.get(planner, **overrides)
        self.view = view
        self.config = config or TowelPickConfig()
        self.last_grasp = None
        self.last_reason = ""

    def __call__(self, obs: dict, info: dict | None = None) -> np.ndarray:
        view = self._view(info)
        cloud = deproject(obs["depth"], view.intrinsics)
        world = view.camera.to_world(cloud.reshape(-1, 3))
        roi_cloud = cloud.reshape(-1, 3)[view.roi.contains(world)]
        grasp = self.planner.plan(roi_cloud, view.camera)
        self.last_grasp, self.last_reason = grasp, "" if grasp.ok else grasp.reason
        if not grasp.ok:
            return no_grasp_action(self.config)
        return action_from_grasp(grasp.position, grasp.w, grasp.width, view, self.config)

    def _view(self, info: dict | None) -> ViewGeometry:
        if self.view is not None:
            return self.view
        if info is None or "view" not in info:
            raise ConfigError("PlannerPolicy needs view= or the env's info (info['view'])")
        return ViewGeometry.from_dict(info["view"])


class RandomPolicy:
    """Uniform random actions from the action space, seeded."""

    name = "random"

    def __init__(self, action_space: spaces.Space, seed: int | None = None):
        self.action_space = action_space
        self.action_space.seed(seed)

    def __call__(self, obs=None, info=None) -> np.ndarray:
        return self.action_space.sample()
