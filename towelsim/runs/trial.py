"""One pick try, end to end: observe → plan → execute → score → record.

:class:`PickTry` is the try itself, the one primitive that the benchmark's runner, the
CLI and the Gymnasium environment all use; :class:`TrialRunner` feeds it a planner's
grasps; :func:`drive` is the one loop that makes tries, and ``run_tries`` drives a pile
through several and appends one JSON line per try to a file as it goes (flushed), so an
interrupted run loses nothing already done.

A grasp the arm cannot execute (out of reach, or touching the basket on the way down) is
not a try: a real cell's motion planner rejects it before the arm moves. The runner then
asks the planner again, without the rejected spot (:class:`ReplanConfig`), and only the
grasp that is executed is scored; ``TryRecord.replans`` counts the rejected ones.

``TrialRunner.rng`` (the camera noise) is the runner's only random state; ``rng_state`` and
``set_rng_state`` give it as JSON-ready data, so a checkpoint of the scene (``scene.save``)
and of this state continues a run bit for bit (``towelsim.runs.experiment``).
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from towelsim import planners
from towelsim.robot.grasp import Picker, PickResult
from towelsim.robot.outcome import Failure
from towelsim.runs.replan import ReplanConfig, without_axis
from towelsim.sensing.outputs import jsonable
from towelsim.sensing.sensor import D435, D435Config
from towelsim.sim import stability
from towelsim.sim.scene import TowelScene


@dataclasses.dataclass
class TryRecord:
    """One line of ``tries.jsonl``."""

    try_index: int
    seed: int
    scene: str
    towel: str
    planner: str
    towels_before: int
    gn: int
    lifted: list[int]
    failure: str
    grasp: dict | None
    no_grasp_reason: str | None
    pinched_after_close: bool
    plan_ms: float
    phase_wall_s: dict[str, float]
    sim_time_s: float
    wall_s: float
    detail: str = ""
    #: grasps planned and rejected as unreachable before the one scored (ReplanConfig)
    replans: int = 0
    #: how cloth was held (``PickConfig.grasp_model``)
    grasp_model: str = ""
    #: towels bound to the pads after the close, and still bound when GN was read (pinch)
    captured: list[int] = dataclasses.field(default_factory=list)
    held: list[int] = dataclasses.field(default_factory=list)
    #: towels moved by the try without being counted
    dragged: list[int] = dataclasses.field(default_factory=list)
    #: towels that slipped out of the pinch: time, towel, load and capacity (N) then
    slips: list[dict] = dataclasses.field(default_factory=list)
    #: MuJoCo warnings raised during the try that do not reset it, by name and count
    #: (``towelsim.sim.stability.COUNTED_WARNINGS``; absent in older records)
    mujoco_warnings: dict[str, int] = dataclasses.field(default_factory=dict)
    #: the try's multi-resolution patch (``PickConfig.refine``): towels refined, vertices
    #: added, the fallback's reason if it ran coarse; empty when not refined
    refinement: dict = dataclasses.field(default_factory=dict)
    #: towels frozen for the try (``PickConfig.freeze_depth``; absent in older records)
    frozen: list[int] = dataclasses.field(default_factory=list)

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), default=jsonable)


class PickTry:
    """One try in the making: the primitive every driver of tries uses.

    A try is planned on one frame. Grasps are *offered* (:meth:`offer`) until one is
    executed and scored, and then the try's :class:`TryRecord` is returned: a grasp the
    arm cannot execute (``unreachable``) is rejected before the arm moves, the points
    around its approach axis leave :attr:`cloud` (:class:`ReplanConfig`), and ``offer``
    returns ``None``: plan again on :attr:`cloud`. After ``max_replans`` rejections the
    next unreachable grasp ends the try as ``unreachable``; a :class:`NoGrasp` offered
    after a rejection ends it the same way (the last rejected grasp is the try's grasp).

    :class:`TrialRunner` offers a planner's grasps; ``TowelPickEnv.step`` offers the
    grasp of each action (a rejected action is a step that is not a try). Both make the
    same record for the same pile, grasp and camera noise.

    Args:
        index: the try's number in its pile (``TryRecord.try_index``).
        scene: the scene (built with ``robot=True``).
        picker: what executes a grasp (``towelsim.robot.grasp.Picker``).
        cloud: the ROI cloud in the camera frame the first grasp is planned on.
        camera: the camera pose of ``cloud`` (for :func:`without_axis`).
        replan: how rejected grasps are replaced.
        planner: the planner's name, for the record.
    """

    def __init__(
        self,
        index: int,
        scene: TowelScene,
        picker,
        cloud: np.ndarray,
        camera,
        replan: ReplanConfig,
        planner: str,
    ):
        self.index, self.scene, self.picker = index, scene, picker
        self.camera, self.replan, self.planner = camera, replan, planner
        #: the cloud the next grasp is to be planned on (rejected spots removed)
        self.cloud = cloud
        #: the grasp the record was made of, and the cloud it was planned on (once done)
        self.grasp = None
        self.planned_on = cloud
        self.rejected: list[tuple] = []
        self.plan_ms = 0.0
        self.towels_before = len(scene.in_pile)
        self.started = time.perf_counter()
        self.warnings_before = stability.counted_warnings(scene.data)
        self.record: TryRecord | None = None

    @property
    def done(self) -> bool:
        return self.record is not None

    def offer(self, grasp, plan_ms: float = 0.0) -> TryRecord | None:
        """Execute ``grasp`` (a ``Grasp`` or ``NoGrasp``) unless it is rejected; the try's
        record once it is decided, ``None`` while another grasp is wanted."""
        if self.done:
            raise RuntimeError(f"try {self.index} is already decided; start a new PickTry")
        self.plan_ms += plan_ms
        if not grasp.ok:
            if self.rejected:  # no executable grasp: the last rejected one is the try's
                return self._unreachable()
            result = PickResult(0, [], Failure.NO_GRASP, detail=grasp.reason)
            return self._decide(grasp, result, None, grasp.reason)
        result = self.picker.pick(
            grasp.position, grasp.approach, grasp.closing_direction(), grasp.width
        )
        if result.failure is not Failure.UNREACHABLE:
            return self._decide(grasp, result, grasp.to_dict(), None)
        self.rejected.append((grasp, self.cloud, result.detail))
        if len(self.rejected) > self.replan.max_replans:
            return self._unreachable()
        self.cloud = without_axis(self.cloud, self.camera, grasp, self.replan.exclusion_radius)
        return None

    def _unreachable(self) -> TryRecord:
        grasp, cloud, why = self.rejected[-1]
        n = len(self.rejected)
        detail = why if n == 1 else f"{n} grasps unreachable: {why}"
        self.cloud = cloud
        result = PickResult(0, [], Failure.UNREACHABLE, detail=detail)
        return self._decide(grasp, result, grasp.to_dict(), None, replans=n - 1)

    def _decide(self, grasp, result: PickResult, grasp_dict, reason, replans=None) -> TryRecord:
        self.grasp, self.planned_on = grasp, self.cloud
        self.record = TryRecord(
            try_index=self.index,
            seed=self.scene.cfg.seed,
            scene=self.scene.cfg.scene,
            towel=self.scene.cfg.towel,
            planner=self.planner,
            towels_before=self.towels_before,
            gn=result.gn,
            lifted=result.lifted,
            failure=result.failure.value,
            grasp=grasp_dict,
            no_grasp_reason=reason,
            pinched_after_close=result.pinched_after_close,
            plan_ms=round(self.plan_ms, 2),
            phase_wall_s=result.phase_wall_s,
            sim_time_s=round(result.sim_time_s, 3),
            wall_s=round(time.perf_counter() - self.started, 3),
            detail=result.detail,
            replans=len(self.rejected) if replans is None else replans,
            grasp_model=getattr(getattr(self.picker, "cfg", None), "grasp_model", ""),
            captured=result.captured,
            held=result.held,
            dragged=result.dragged,
            slips=[r for r in result.releases if r["bindings_left"] == 0],
            mujoco_warnings=stability.warnings_since(self.scene.data, self.warnings_before),
            refinement=result.refinement,
            frozen=result.frozen,
        )
        return self.record


class TrialRunner:
    """Runs tries of one planner on one scene (built with ``robot=True``).

    Build one with :func:`towelsim.runs.stack.build`, which resolves every setting from one
    spec; the defaults here (the default preset's pick settings, the benchmark's
    replanning, the D435's defaults) are the builder's.
    """

    def __init__(
        self,
        scene: TowelScene,
        planner_name: str,
        camera: D435Config | None = None,
        rng: np.random.Generator | None = None,
        picker: Picker | None = None,
        replan: ReplanConfig | None = None,
        planner=None,
    ):
        self.scene = scene
        self.planner_name = planner_name
        self.planner = planner if planner is not None else planners.get(planner_name)
        self.camera = D435(scene.model, camera)
        self.rng = rng if rng is not None else np.random.default_rng([scene.cfg.seed, 2])
        if picker is None:
            from towelsim.presets import get_preset

            picker = Picker(scene, get_preset().pick_config())
        self.picker = picker
        self.replan = replan or ReplanConfig()
        #: called as ``on_plan(index, cloud, camera, grasp)`` after planning (e.g. to keep
        #: pictures of the grasp); ``cloud`` is the ROI cloud in the camera frame
        self.on_plan: Callable | None = None

    def rng_state(self) -> dict:
        """The camera-noise generator's state (JSON-ready)."""
        return self.rng.bit_generator.state

    def set_rng_state(self, state: dict) -> None:
        """Restore a state from :meth:`rng_state`."""
        self.rng.bit_generator.state = state

    def start_try(self, index: int) -> PickTry:
        """Take the try's picture and open a :class:`PickTry` on its ROI cloud."""
        t0 = time.perf_counter()
        frame = self.camera.capture(self.scene.data, self.rng)
        cloud = frame.roi_cloud(self.scene.layout.roi)
        attempt = PickTry(
            index, self.scene, self.picker, cloud, frame.camera, self.replan, self.planner_name
        )
        attempt.started = t0  # the try's wall time includes its picture
        return attempt

    def one_try(self, index: int) -> TryRecord:
        """Observe, plan (again while grasps are rejected), execute, score."""
        attempt = self.start_try(index)
        record = None
        while record is None:
            t0 = time.perf_counter()
            grasp = self.planner.plan(attempt.cloud, attempt.camera)
            record = attempt.offer(grasp, 1e3 * (time.perf_counter() - t0))
        if self.on_plan is not None:
            self.on_plan(index, attempt.planned_on, attempt.camera, attempt.grasp)
        return record


def drive(
    runner: TrialRunner, finished: Callable[[int], bool], start: int = 0
) -> Iterator[TryRecord]:
    """The one loop that drives tries: ``runner.one_try(k)`` for ``k = start, start + 1,
    ...`` until ``finished(k)`` is true before try ``k`` (it may also refill the pile, or
    raise to stop: a checkpoint's caller decides). Yields each record as it is made."""
    k = start
    while not finished(k):
        yield runner.one_try(k)
        k += 1


def run_tries(
    runner: TrialRunner, tries: int, out: Path, progress: bool = False
) -> list[TryRecord]:
    """Run up to ``tries`` tries (stopping when the pile is empty), appending to ``out``."""
    from tqdm.auto import tqdm

    records = []
    out.parent.mkdir(parents=True, exist_ok=True)

    def finished(k: int) -> bool:
        return k >= tries or not runner.scene.in_pile

    with out.open("a") as f, tqdm(total=tries, disable=not progress, unit="try") as bar:
        for record in drive(runner, finished):
            f.write(record.to_json() + "\n")
            f.flush()
            records.append(record)
            success = sum(r.gn == 1 for r in records) / len(records)
            bar.set_postfix(gn=record.gn, success=f"{success:.0%}")
            bar.update(1)
    return records
