"""Running one experiment (one pile) to the end, resumable after a crash.

:func:`run_experiment` builds the seeded pile of an :class:`~towelsim.runs.study.ExperimentSpec`
(or resumes it from its checkpoint), makes its tries and returns an
:class:`ExperimentResult`. After every try it appends the try's JSON line to the run's
``tries.jsonl`` and commits a checkpoint (scene state, camera-noise generator, records), so
a killed run resumes at the first try not committed and gives the same results as an
uninterrupted one. It is a plain function of picklable arguments, so a process pool or a
Ray task can run it (``towelsim.runs.executors``).

A pile that several experiments of the run start from (Tables 5 and 6, every planner of a
comparison) is dropped and settled once and loaded by the others (``towelsim.runs.piles``).

Protocols (``towelsim.runs.study``): ``until_empty`` picks until no towel is left (at most
``tries`` tries, so a planner that never lifts anything cannot run forever; reaching the
cap is recorded as ``stopped = "cap"``); ``fixed_tries`` makes exactly ``tries`` tries and
drops the lifted towels again whenever the pile empties (``refills``).
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from towelsim.errors import RunStopped
from towelsim.runs import checkpoint, piles
from towelsim.runs.study import FIXED_TRIES, ExperimentSpec
from towelsim.world import build_scene, make_pile

#: name of the try log in a run directory
LOG = "tries.jsonl"
DROP = "drop.npz"  # the pile's drop, saved after each towel until the first checkpoint


@dataclasses.dataclass
class ExperimentResult:
    """What an experiment gave: its tries (``TryRecord`` dicts) and how it ended."""

    spec: ExperimentSpec
    records: list[dict]
    refills: int = 0
    stopped: str = ""  # "empty", "tries" or "cap"
    pile: dict = dataclasses.field(default_factory=dict)
    wall_s: float = 0.0
    gallery: list[dict] = dataclasses.field(default_factory=list)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> ExperimentResult:
        return cls(**{**data, "spec": ExperimentSpec(**data["spec"])})


def experiment_dir(run_dir: Path, spec: ExperimentSpec) -> Path:
    return Path(run_dir) / "experiments" / spec.key


def run_experiment(
    spec: ExperimentSpec, run_dir: Path, report=None, deadline: float | None = None
) -> ExperimentResult:
    """Run (or resume, or just read back) one experiment; ``report.put(item)`` is told of
    every try as ``(spec.key, record dict)``.

    With a ``deadline`` (``time.time()`` seconds), no try starts after it: the experiment
    stops with :class:`~towelsim.errors.RunStopped`, checkpointed after its last try."""
    run_dir = Path(run_dir)
    exp_dir = experiment_dir(run_dir, spec)
    done = exp_dir / checkpoint.RESULT
    finished = checkpoint.read_result(exp_dir)  # plain or packed (towelsim.runs.runfiles)
    if finished is not None:
        return ExperimentResult.from_dict(finished)
    _check_deadline(deadline, spec)  # not even a pile is built after it
    with checkpoint.exclusive(exp_dir):  # waits for a dying run still on this experiment
        finished = checkpoint.read_result(exp_dir)
        if finished is not None:
            return ExperimentResult.from_dict(finished)
        job = _Job(spec, run_dir, exp_dir, report, deadline)
        try:
            result = job.run()
        finally:
            job.runner.camera.close()  # its GL context, at once rather than at the next GC
        checkpoint.write_json(done, result.to_dict())
        for state in exp_dir.glob("state_*.npz"):
            state.unlink()
        (exp_dir / checkpoint.CHECKPOINT).unlink(missing_ok=True)
    return result


def _now() -> float:
    """The clock a deadline is read on (``time.time``: the same in every worker process)."""
    return time.time()


def _check_deadline(deadline: float | None, spec: ExperimentSpec, tries: int = 0) -> None:
    if deadline is not None and _now() >= deadline:
        raise RunStopped(f"{spec.key}: time limit reached after {tries} tries")


class _Job:
    """The state of one running experiment."""

    def __init__(self, spec: ExperimentSpec, run_dir: Path, exp_dir: Path, report, deadline=None):
        from towelsim.runs.stack import build

        spec.validate()
        self.spec, self.exp_dir, self.report = spec, exp_dir, report
        self.deadline = deadline
        self.run_dir = run_dir
        self.log = run_dir / LOG
        stack_spec = spec.stack()
        cfg = stack_spec.scene
        saved = checkpoint.load_checkpoint(exp_dir)
        self.started = time.perf_counter()
        if saved is None:
            if piles.is_shared(run_dir, spec):
                scene, reused = piles.settled_pile(run_dir, spec, cfg)
            else:  # a fine 20-towel pile drops for hours: resumable towel by towel
                scene, reused = make_pile(cfg, checkpoint=exp_dir / DROP), False
            info = {**scene.settle_info, "reused": reused}
            self.result = ExperimentResult(spec, [], pile=info)
        else:
            scene = build_scene(cfg)
            scene.load(exp_dir / saved["state"])
            self.result = ExperimentResult.from_dict(saved["result"])
        rng = np.random.default_rng(spec.camera_seed)
        self.runner = build(stack_spec, scene=scene, rng=rng).runner
        self.scene = scene
        if saved is None:
            self._commit()
            (exp_dir / DROP).unlink(missing_ok=True)  # the experiment's checkpoint has the pile
        else:
            self.runner.set_rng_state(saved["camera_rng"])
        self.runner.on_plan = self._keep_view
        self._view = None
        self._refilled = False

    def run(self) -> ExperimentResult:
        from towelsim.runs.trial import drive

        for try_record in drive(self.runner, self._stop_before, len(self.result.records)):
            record = json.loads(try_record.to_json())
            self._picture(record)
            self.result.records.append(record)
            self._log(record, self._refilled)
            self._commit()
            if self.report is not None:
                self.report.put((self.spec.key, record))
        return self.result

    def _stop_before(self, k: int) -> bool:
        """Before try ``k``: is the experiment over? If not, the deadline is checked and an
        empty pile of the fixed-tries protocol refilled."""
        if self._finished():
            return True
        _check_deadline(self.deadline, self.spec, k)
        self._refilled = self._refill_if_empty()
        return False

    def _finished(self) -> bool:
        spec, result = self.spec, self.result
        if spec.protocol != FIXED_TRIES and not self.scene.in_pile:
            result.stopped = "empty"
            return True
        if len(result.records) >= spec.tries:
            result.stopped = "tries" if spec.protocol == FIXED_TRIES else "cap"
            return True
        return False

    def _refill_if_empty(self) -> bool:
        """Fixed-tries protocol: drop the towels taken out again when none is left."""
        if self.scene.in_pile or self.spec.protocol != FIXED_TRIES:
            return False
        self.scene.drop_all()
        self.scene.settle()
        self.result.refills += 1
        return True

    def _log(self, record: dict, refilled: bool) -> None:
        row = {
            "experiment_key": self.spec.key,
            "arm": self.spec.arm,
            "experiment": self.spec.experiment,
            "refilled_before": refilled,
            **record,
        }
        checkpoint.append_line(self.log, json.dumps(row))

    def _commit(self) -> None:
        self.result.wall_s = round(self.result.wall_s + time.perf_counter() - self.started, 3)
        self.started = time.perf_counter()
        data = {
            "next_try": len(self.result.records),
            "camera_rng": self.runner.rng_state(),
            "result": self.result.to_dict(),
        }
        checkpoint.save_checkpoint(self.exp_dir, self.scene, data)

    # -- pictures of a bounded number of grasps ---------------------------------------------
    def _keep_view(self, index, cloud, camera, grasp) -> None:
        self._view = (index, cloud, camera, grasp) if self.spec.gallery else None

    def _picture(self, record: dict) -> None:
        if self._view is None:
            return
        index, cloud, camera, grasp = self._view
        self._view = None
        outcome = "success" if record["gn"] == 1 else "failure"
        if sum(g["outcome"] == outcome for g in self.result.gallery) >= self.spec.gallery:
            return
        from towelsim.planners.viz import grasp_pictures

        name = f"gallery/{self.spec.key}_t{index:02d}"
        paths = grasp_pictures(grasp, cloud, camera, self.run_dir, name)
        keep = {k: record[k] for k in ("try_index", "gn", "failure")}
        self.result.gallery.append({"outcome": outcome, **keep, **paths})
