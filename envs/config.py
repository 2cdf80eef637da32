"""The configuration of a towel-picking environment: one typed dataclass.

``gymnasium.make(id, **kwargs)`` passes its keyword arguments here (through
:meth:`TowelPickConfig.replace`), so every option is a field below, validated in one place.
Variants (the registered ids, the cheap settings used for learning) are rows of
``towelsim.envs.registration.VARIANTS``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from towelsim.assets import gripper_stroke

from towelsim.errors import ConfigError
from towelsim.runs.replan import ReplanConfig

#: D435 depth resolutions the sensor model supports (the keys of
#: ``towelsim.sensing.sensor.RESOLUTIONS``, repeated so that a config imports no MuJoCo; a test
#: keeps the two equal)
SENSOR_RESOLUTIONS = ((1280, 720), (848, 480), (640, 480), (640, 360), (480, 270), (424, 240))


@dataclasses.dataclass(frozen=True)
class TowelPickConfig:
    """Everything a :class:`~towelsim.envs.TowelPickEnv` is built from.

    Attributes:
        scene: "basket" or "table".
        towel: towel kind ("towel" = white towel, "square_towel" = white square towel).
        num_towels: towels dropped into the pile at every reset.
        preset: physics preset name (``towelsim.presets``); ``None`` = the default preset.
        grasp_model: how cloth between the pads is held: ``"pinch"`` (the default) or
            ``"contact"`` (``towelsim.robot.grasp``).
        generator: how the pile's towels are crumpled (``towelsim.presets.GENERATORS``);
            ``None`` = the preset's.
        resolution: D435 depth mode, one of :data:`SENSOR_RESOLUTIONS` (848 x 480 default).
        decimation: the observed depth is the D435 frame decimated by this factor (median
            of the valid pixels of each block, like librealsense's decimation filter); 1, 2,
            4 or 8, dividing both image sides. The cheap way to a small observation: the
            sensor model renders only the D435's native modes.
        noise: apply the D435 noise model to the observed depth.
        observe_cloud: add ``"cloud"``, the organised camera-frame cloud, to the observation.
        observe_roi_mask: add ``"roi_mask"``, the pixels whose point lies in the ROI.
        action_width: add the finger opening as a fourth action component.
        width: finger opening (m) when the action does not set it (the paper's 30 mm).
        width_range: opening (m) that action values -1 and +1 map to (up to the gripper's
            stroke, read from its asset: ``towelsim.assets.gripper_stroke``).
        roi_only: grasps whose 3-D point lies outside the x-y footprint of the scene's ROI
            (the basket interior, the table's reachable working area) or above it are not
            executed (``no_grasp``).
        hole_radius: when the depth at the action's pixel is invalid, the nearest valid
            pixel within this many full-resolution pixels is used; none there: ``no_grasp``.
        double_grasp_penalty: reward of a try with GN >= 2 is ``-double_grasp_penalty``.
        max_tries: the episode is truncated after this many tries; ``None`` = 2 per towel.
        pile_cache: directory of pre-settled piles (``.npz``, keyed by the whole scene
            config and MuJoCo version), reused instead of dropping and settling again;
            ``True`` = ``~/.cache/towelsim/piles`` (``$XDG_CACHE_HOME``); ``None`` = none.
        info_ids: put the ground-truth towel id of every observed pixel in ``info``.
        info_timings: put wall-clock timings in ``info`` (``info["timings"]``, the wall
            times of the pile's settle record and of ``info["record"]``). Off by default:
            they differ between identical runs, so with them ``check_env``'s determinism
            check fails; turn on to profile.
        render_size: (width, height) of the ``rgb_array`` side view.
        replan: what a step does with a grasp the arm cannot execute, the benchmark's
            rule (``towelsim.runs.trial.ReplanConfig``, default the same as ``towelsim
            reproduce``): the grasp is rejected before the arm moves, the step is not a
            try (reward 0, ``info["rejected"]``, the same frame observed again with the
            points near the rejected approach axis masked out), and after
            ``max_replans`` rejections the next unreachable grasp is the try
            (``failure = "unreachable"``). ``ReplanConfig(max_replans=0)`` makes every
            unreachable grasp a try. A dict of its fields is accepted.
    """

    scene: str = "table"
    towel: str = "square_towel"
    num_towels: int = 5
    preset: str | None = None
    grasp_model: str = "pinch"
    generator: str | None = None
    resolution: tuple[int, int] = (848, 480)
    decimation: int = 1
    noise: bool = True
    observe_cloud: bool = False
    observe_roi_mask: bool = False
    action_width: bool = False
    width: float = 0.030
    width_range: tuple[float, float] = (0.015, gripper_stroke())
    roi_only: bool = True
    hole_radius: int = 8
    double_grasp_penalty: float = 0.5
    max_tries: int | None = None
    pile_cache: str | Path | bool | None = None
    info_ids: bool = True
    info_timings: bool = False
    render_size: tuple[int, int] = (480, 360)
    replan: ReplanConfig = dataclasses.field(default_factory=ReplanConfig)

    def replace(self, **changes) -> TowelPickConfig:
        """A copy with ``changes`` applied; unknown names are a :class:`ConfigError`."""
        known = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise ConfigError(
                f"unknown TowelPickEnv argument(s) {unknown}; the arguments are {sorted(known)}"
            )
        if "resolution" in changes:
            changes["resolution"] = tuple(changes["resolution"])
        if isinstance(changes.get("replan"), dict):
            changes["replan"] = ReplanConfig(**changes["replan"])
        return dataclasses.replace(self, **changes)

    @property
    def tries_limit(self) -> int:
        return 2 * self.num_towels if self.max_tries is None else self.max_tries

    @property
    def observed_shape(self) -> tuple[int, int]:
        """(height, width) of the observed depth image."""
        width, height = self.resolution
        return height // self.decimation, width // self.decimation

    def validate(self) -> None:
        """Raise :class:`ConfigError` on a value out of range (scene and towel names are
        checked when the scene is built)."""
        if tuple(self.resolution) not in SENSOR_RESOLUTIONS:
            raise ConfigError(
                f"resolution must be one of {list(SENSOR_RESOLUTIONS)} (the D435 modes the "
                f"sensor model renders), got {self.resolution}; use decimation for less"
            )
        from towelsim.robot.grasp import GRASP_MODELS

        if self.grasp_model not in GRASP_MODELS:
            raise ConfigError(
                f"unknown grasp_model {self.grasp_model!r}; choose from {list(GRASP_MODELS)}"
            )
        if self.generator is not None:
            from towelsim.presets import hang_config

            hang_config(self.generator)  # refuses an unknown name
        width, height = self.resolution
        if self.decimation < 1 or width % self.decimation or height % self.decimation:
            raise ConfigError(
                f"decimation must be a positive divisor of {width} and {height}, "
                f"got {self.decimation}"
            )
        if not 1 <= self.num_towels <= 50:
            raise ConfigError(f"num_towels must be within 1..50, got {self.num_towels}")
        if self.tries_limit < 1:
            raise ConfigError(f"max_tries must be at least 1, got {self.max_tries}")
        lo, hi = self.width_range
        stroke = gripper_stroke()
        if not 0.0 < lo < hi <= stroke or not lo <= self.width <= hi:
            raise ConfigError(
                f"need 0 < width_range[0] <= width <= width_range[1] <= {stroke} m (the "
                f"gripper's stroke), got width={self.width}, width_range={self.width_range}"
            )
        if self.hole_radius < 0 or self.double_grasp_penalty < 0:
            raise ConfigError("hole_radius and double_grasp_penalty must not be negative")
