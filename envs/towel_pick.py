"""``TowelPickEnv``: one step is one pick try on a seeded pile of towels."""

from __future__ import annotations

import json
import time

import gymnasium as gym
import numpy as np
from towelsim.planners.base import NoGrasp

from towelsim.errors import SimulationUnstableError
from towelsim.presets import get_preset
from towelsim.robot.grasp import Picker
from towelsim.runs.stack import StackSpec, build
from towelsim.runs.trial import PickTry
from towelsim.sensing.sensor import D435
from towelsim.sim.scene import TowelScene

from .actions import ViewGeometry, action_space, grasp_from_action
from .config import TowelPickConfig
from .observations import (
    decimate,
    make_observation,
    mask_axis,
    observation_space,
    sensor_config,
    subsample,
    with_decimation,
)
from .pile_cache import PileSource

#: new piles tried when dropping one goes unstable, before reset gives up
PILE_ATTEMPTS = 3


class TowelPickEnv(gym.Env):
    """Pick one towel at a time from a pile, seen by a simulated RealSense D435.

    ## Description

    The paper's setting (Wang et al., *Picking Towels in Point Clouds*, Sensors 2019): a
    pile of terry towels (MuJoCo flex cloth) in a laundry basket or on a table, a D435
    looking straight down, and a UR5e with a two-finger gripper. Every step is
    one pick try, executed by the grasp primitive ``towelsim.robot.grasp.Picker``: pre-grasp
    10 cm above the grasp, a straight descent along the camera's optical axis to 10 mm
    past the grasp point, closing under a 20 N force limit, a 40 cm lift, the carry
    beside the support, a 1 s hold, GN read, the picked towels taken out of the scene,
    the pile re-settles. Cloth between the pads is held by the config's grasp model
    (``grasp_model``: ``pinch``, the default, a friction-limited pinch with Coulomb's
    limit, or ``contact``, MuJoCo's contact friction alone). The physics is the named
    preset's (``towelsim.presets``); nothing is scripted.

    ## Action Space

    ``Box(-1, 1, (3,), float32)``: ``(u, v, w)``; with ``action_width=True``
    ``Box(-1, 1, (4,), float32)``: ``(u, v, w, width)``.

    | index | meaning | mapping |
    |---|---|---|
    | 0 | u, image column | -1 = first column centre, +1 = last (observed image) |
    | 1 | v, image row | -1 = first row centre, +1 = last |
    | 2 | w, rotation about the approach | ``w * pi/2`` rad from the camera x axis |
    | 3 | opening width (optional) | linear onto ``width_range`` (m) |

    The grasp point is the observed depth at (u, v), deprojected (``towelsim.envs.actions``).
    An invalid pixel (depth 0) is replaced by the nearest valid one within
    ``hole_radius`` pixels; with none, or a point outside the x-y footprint of the scene's
    ROI (``roi_only``), the try is not executed: ``failure = "no_grasp"``, reward 0, the
    pile unchanged.

    ## Observation Space

    ``Dict``: ``"depth"``, ``Box(0, 3, (H, W), float32)``, metres with the D435 noise
    model, 0 = no depth; H × W = 480 × 848 (or 480 × 640) divided by ``decimation``.
    Optional ``"cloud"`` (``Box((H, W, 3), float32)``, camera frame, 0 where invalid) and
    ``"roi_mask"`` (``MultiBinary((H, W))``). The camera intrinsics of the observed
    image, the camera pose and the ROI are ``env.unwrapped.view`` and ``info["view"]``.
    Ground truth (towel id per pixel) is only in ``info["towel_ids"]``.

    ## Rewards

    +1 for GN = 1 (exactly one towel lifted: the paper's success), 0 for GN = 0
    (including tries not executed), ``-double_grasp_penalty`` for GN >= 2 (default 0.5).

    ## Starting State

    ``reset(seed=...)`` draws a pile seed from the environment's generator and drops
    ``num_towels`` towels one by one, each crumpled by a seeded pre-deformation, until the
    pile is at rest; the same seed gives the same pile and the same first observation, bit
    for bit on the same machine. ``options={"pile_seed": s}`` picks the pile directly. With
    ``pile_cache`` the settled pile is read from disk when it was built before (identical
    to building it again). Dropping is retried with the next pile seed (up to 3 piles) if
    the simulation goes unstable.

    A grasp the arm cannot execute (out of reach, or its descent would touch the basket)
    is handled as ``towelsim reproduce`` handles it (``replan``, a
    ``towelsim.runs.trial.ReplanConfig``, the benchmark's by default): it is rejected before
    the arm moves, and the step is *not a try*: reward 0, ``info["rejected"] = True``,
    ``info["failure"] = "unreachable"``, the try counter unchanged, and the observation is
    the same frame with the pixels near the rejected approach axis set to 0 (no depth), as
    the benchmark's replanning removes those points from its planner's cloud. After
    ``max_replans`` rejections in a row the next unreachable grasp is scored as the try.
    Every step and the benchmark's runner make their tries with one primitive,
    ``towelsim.runs.trial.PickTry``: for the same pile, grasp and camera noise, ``info["record"]``
    is the record ``towelsim reproduce`` writes to ``tries.jsonl``.

    ## Episode End

    Terminated when the pile is empty (every towel lifted out). Truncated after
    ``max_tries`` tries (default: 2 per towel).

    ## Arguments

    ``gymnasium.make("towelsim/TowelPickTable-v0", render_mode=None, **kwargs)``, where
    ``kwargs`` are fields of :class:`~towelsim.envs.TowelPickConfig` (``scene``, ``towel``,
    ``num_towels``, ``preset``, ``resolution``, ``decimation``, ``noise``,
    ``observe_cloud``, ``observe_roi_mask``, ``action_width``, ``width``, ``width_range``,
    ``roi_only``, ``hole_radius``, ``double_grasp_penalty``, ``max_tries``,
    ``pile_cache``, ``info_ids``, ``info_timings``, ``render_size``, ``replan``), or
    ``config=`` a whole ``TowelPickConfig`` (the id's defaults, ``scene``, ``towel`` and
    ``num_towels``, and any keyword arguments are applied on top of it). ``render_mode``:
    ``"rgb_array"`` (side view of the scene, uint8 (h, w, 3)) or ``"depth_array"`` (exact
    D435 depth at the sensor resolution, float32 m).

    ``info`` of every step: ``gn``, ``lifted`` (towel ids), ``failure`` (a
    ``towelsim.robot.outcome.Failure`` value), ``grasp`` (the executed grasp: pixel, world
    position, approach, closing direction, w, width; ``None`` if not executed),
    ``detail``, ``rejected``, ``record`` (the try's ``TryRecord`` as a dict, wall times
    only with ``info_timings``; absent on a rejected step, which has ``replans_left``),
    ``towels_left``, ``tries``, ``sim_time_s``, ``pile_seed``, ``view``,
    ``towel_ids`` (``info_ids``) and ``timings`` (``info_timings``: wall seconds of the
    capture and of every pick phase). ``reset``'s ``info`` has the same keys but the
    try's, plus ``pile``: the settle record of the pile (``TowelScene.settle_info``).

    ## Version History

    * v0: first version (towelsim 0.1). Since the pinch grasp model became the default
      (``grasp_model="pinch"``, piles built intersection-free, GN read after the carry),
      rewards differ from the first v0 runs; ``grasp_model="contact"`` gives the friction
      grasp of those runs (piles then differ: ``intersection_free_drop``). Since the one
      try primitive (``towelsim.runs.trial.PickTry``), an unreachable grasp is a rejected step,
      not a try, as in the benchmark (``replan``); ``replan={"max_replans": 0}`` gives the
      earlier behaviour. ``info`` gained ``rejected`` and ``record``.
    """

    metadata = {"render_modes": ["rgb_array", "depth_array"], "render_fps": 1}

    def __init__(
        self, render_mode: str | None = None, config: TowelPickConfig | None = None, **kwargs
    ):
        self.cfg = (config or TowelPickConfig()).replace(**kwargs)
        self.cfg.validate()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise gym.error.Error(f"render_mode must be one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.preset = get_preset(self.cfg.preset)
        self.action_space = action_space(self.cfg)
        self.observation_space = observation_space(self.cfg)
        self.piles = PileSource(self.cfg.pile_cache)
        self.scene: TowelScene | None = None
        self.view: ViewGeometry | None = None
        self._sensor: D435 | None = None
        self._side = None
        self._picker: Picker | None = None
        self._depth: np.ndarray | None = None
        self._tries = 0
        self._try: PickTry | None = None
        self._pile_seed = -1
        self._pile_info: dict = {}

    # -- episode -----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        t0 = time.perf_counter()
        pile_seed = options.get("pile_seed")
        if pile_seed is None:
            pile_seed = int(self.np_random.integers(0, 2**31 - 1))
        self._new_pile(int(pile_seed))
        self._tries = 0
        self._try = None
        wall = {"pile_s": round(time.perf_counter() - t0, 4)}
        obs = self._observe(wall)
        info = self._info(wall)
        info["pile"] = dict(self._pile_info)
        return obs, info

    def step(self, action):
        if self.scene is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        executed = grasp_from_action(action, self._depth, self.view, self.cfg)
        if self._try is None:  # the first grasp offered on this observation
            self._try = PickTry(
                self._tries,
                self.scene,
                self._picker,
                np.empty((0, 3)),
                self.view.camera,
                self.cfg.replan,
                "action",
            )
        t0 = time.perf_counter()
        if isinstance(executed, str):
            offered, executed = NoGrasp(executed, "action", code="invalid_action"), None
        else:
            offered = executed.as_grasp(self.view.camera)
        record = self._try.offer(offered)
        wall = {"pick_s": round(time.perf_counter() - t0, 4)}
        if record is None:  # rejected before the arm moved: not a try
            return self._rejected(executed, wall)
        self._try = None
        wall.update(record.phase_wall_s)
        self._tries += 1
        terminated = not self.scene.in_pile
        truncated = not terminated and self._tries >= self.cfg.tries_limit
        obs = self._observe(wall)
        info = self._info(wall)
        info.update(
            gn=int(record.gn),
            lifted=[int(i) for i in record.lifted],
            failure=record.failure,
            grasp=None if executed is None else executed.to_dict(),
            detail=record.detail,
            sim_time_s=round(float(record.sim_time_s), 6),
            rejected=False,
            record=self._record(record),
        )
        return obs, self.reward(record.gn), terminated, truncated, info

    def _rejected(self, executed, wall: dict):
        """The step of a grasp rejected as unreachable: the same frame again, the points
        near the rejected approach axis masked out (as the benchmark's replanning removes
        them from the planner's cloud), reward 0, no try counted."""
        attempt = self._try
        grasp, _, why = attempt.rejected[-1]
        radius = self.cfg.replan.exclusion_radius
        self._depth = mask_axis(self._depth, self.view, grasp, radius)
        obs = make_observation(self._depth, self.view, self.cfg)
        info = self._info(wall)
        info.update(
            gn=0,
            lifted=[],
            failure="unreachable",
            grasp=executed.to_dict(),
            detail=why,
            sim_time_s=0.0,
            rejected=True,
            replans_left=self.cfg.replan.max_replans - len(attempt.rejected) + 1,
        )
        return obs, 0.0, False, False, info

    def _record(self, record) -> dict:
        """The try's record (``towelsim.runs.trial.TryRecord``, as ``towelsim reproduce`` logs
        it), without its wall times unless ``info_timings``."""
        out = json.loads(record.to_json())
        out["seed"] = self._pile_seed
        if not self.cfg.info_timings:
            for key in ("plan_ms", "phase_wall_s", "wall_s"):
                out.pop(key)
        return out

    def reward(self, gn: int) -> float:
        """+1 for GN = 1, 0 for GN = 0, ``-double_grasp_penalty`` for GN >= 2."""
        if gn == 1:
            return 1.0
        return -float(self.cfg.double_grasp_penalty) if gn >= 2 else 0.0

    # -- building ------------------------------------------------------------------------------
    def stack_spec(self, pile_seed: int) -> StackSpec:
        """The resolved settings of the pile with seed ``pile_seed`` (``towelsim.runs.stack``):
        the same tree ``towelsim reproduce`` builds from, without a planner."""
        c = self.cfg
        return StackSpec.from_preset(
            self.preset,
            scene=c.scene,
            towel=c.towel,
            num_towels=c.num_towels,
            seed=pile_seed,
            grasp_model=c.grasp_model,
            generator=c.generator,
            sensor=sensor_config(c),
            replan=c.replan,
        )

    def scene_config(self, pile_seed: int):
        """The ``SceneConfig`` of the pile with seed ``pile_seed`` (robot included)."""
        return self.stack_spec(pile_seed).scene

    def _new_pile(self, pile_seed: int) -> None:
        self._close_scene()
        for attempt in range(PILE_ATTEMPTS):
            spec = self.stack_spec(pile_seed + attempt)
            try:
                self.scene = self.piles.get(spec.scene)
                break
            except SimulationUnstableError:
                if attempt == PILE_ATTEMPTS - 1:
                    raise
        self._pile_seed = self.scene.cfg.seed
        info = dict(self.scene.settle_info, attempts=attempt + 1)
        if not self.cfg.info_timings:  # wall times differ between identical runs
            info = {k: v for k, v in info.items() if "wall" not in k}
        self._pile_info = info
        self._picker = build(spec, scene=self.scene).picker
        self._sensor = D435(self.scene.model, spec.sensor)
        pose = self._sensor.pose(self.scene.data)
        self.view = with_decimation(
            ViewGeometry(self._sensor.intrinsics, pose, self.scene.layout.roi), self.cfg
        )

    def _observe(self, wall: dict) -> dict:
        t0 = time.perf_counter()
        frame = self._sensor.capture(self.scene.data, self.np_random)
        self._depth = decimate(frame.depth, self.cfg.decimation)
        wall["capture_s"] = round(time.perf_counter() - t0, 4)
        return make_observation(self._depth, self.view, self.cfg)

    def _info(self, wall: dict) -> dict:
        info = {
            "towels_left": len(self.scene.in_pile),
            "tries": self._tries,
            "pile_seed": self._pile_seed,
            "view": self.view.to_dict(),
        }
        if self.cfg.info_ids:
            info["towel_ids"] = self.towel_ids()
        if self.cfg.info_timings:
            info["timings"] = dict(wall)
        return info

    def towel_ids(self) -> np.ndarray:
        """Ground truth: the towel id + 1 seen at every observed pixel (0 = no towel)."""
        flex = {t.flex_id: i for i, t in enumerate(self.scene.towels)}
        ids = self._sensor.render_segmentation(self.scene.data, flex)
        return subsample(ids, self.cfg.decimation)

    # -- rendering -----------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: pass render_mode to make()")
            return None
        if self.scene is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        if self.render_mode == "depth_array":
            return self._sensor.render_depth(self.scene.data).astype(np.float32)
        return self._side_view()

    def _side_view(self) -> np.ndarray:
        if self._side is None:
            from towelsim.sensing.video import SideCamera

            lookat = [0.0, 0.0, self.scene.layout.support_height + 0.1]
            self._side = SideCamera(
                self.scene.model, self.scene.data, lookat, size=self.cfg.render_size
            )
        self._side.snap()
        self._side.labels.clear()
        return self._side.frames.pop()

    def close(self) -> None:
        self._close_scene()
        super().close()

    def _close_scene(self) -> None:
        for viewer in (self._sensor, self._side):
            if viewer is not None:
                viewer.close()
        self._sensor = self._side = None
        self.scene = self._picker = None
