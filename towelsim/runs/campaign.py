"""A run of many experiments in one directory: identity, resume, progress, results.

:func:`run_campaign` is what ``towelsim reproduce`` and ``towelsim compare`` share:

1. the run directory's ``run.json`` records the run's *identity* (every experiment spec:
   seeds, pile sizes, tries, planners, physics preset; and the whole resolved settings of
   their stacks, ``towelsim.runs.stack.StackSpec.tree``). Restarting with the same arguments
   resumes; arguments, or code, that would give other experiments are refused with a
   :class:`~towelsim.errors.ConfigError` (use another directory). How the work is spread
   (``--workers``, ``--executor``) is not part of the identity: it does not change results.
2. a packed run is made plain again (``towelsim.runs.runfiles.unpack_run``), the try log is
   repaired (``towelsim.runs.checkpoint.repair_log``), finished experiments are read back, the
   others run (or resume) through ``towelsim.runs.executors``; piles that several experiments
   start from are built once (``towelsim.runs.piles``);
3. on a terminal, one progress bar per arm shows tries done, the running success rate and
   an ETA; elsewhere one plain line per finished experiment is printed.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

from towelsim.errors import ConfigError, RunStopped, install_hint
from towelsim.runs import checkpoint, piles, runfiles
from towelsim.runs.executors import run_all
from towelsim.runs.experiment import LOG, ExperimentResult, experiment_dir
from towelsim.runs.study import FIXED_TRIES, ExperimentSpec, experiment_key

RUN_FILE = checkpoint.RUN_FILE


@dataclasses.dataclass
class CampaignResult:
    """Results by experiment key; failed experiments with their error message; the
    experiments a time limit stopped (checkpointed, not finished)."""

    results: dict[str, ExperimentResult]
    errors: dict[str, str]
    wall_s: float
    resumed_tries: int
    dropped_log_lines: int
    stopped: list[str] = dataclasses.field(default_factory=list)


def identity(kind: str, specs: list[ExperimentSpec]) -> dict:
    """What a resumed run must match: every experiment, the physics presets by value, and
    the whole resolved settings of every experiment's stack (``towelsim.runs.stack``): a
    default changed between sessions (a preset's, the sensor's, a planner's, a towel
    kind's, the replanning's) must not mix into one run."""
    from towelsim.presets import get_preset
    from towelsim.runs.stack import settings_dict

    presets = {s.physics: settings_dict(get_preset(s.physics)) for s in specs}
    presets = json.loads(json.dumps(presets))  # as read back from run.json (lists, not tuples)
    stacks = {}
    for s in specs:
        tree = s.stack().tree(seed=False)  # the pile seed is the experiment's, above
        stacks[json.dumps(tree, sort_keys=True)] = tree
    return {
        "kind": kind,
        "experiments": [dataclasses.asdict(s) for s in specs],
        "presets": presets,
        "stacks": [stacks[k] for k in sorted(stacks)],
    }


def claim_run_dir(run_dir: Path, ident: dict, meta: dict) -> bool:
    """Write ``run.json`` for a new run, or check it for a resumed one (True)."""
    path = Path(run_dir) / RUN_FILE
    if path.exists():
        saved = checkpoint.read_json(path)
        if not same_identity(saved.get("identity"), ident):
            raise ConfigError(
                f"{run_dir} holds a run with other arguments ({_difference(saved, ident)}); "
                "resume it with the same arguments or choose another --out"
            )
        return True
    checkpoint.write_json(path, {"identity": ident, **meta})
    return False


def check_mujoco(run_dir: Path, saved: dict) -> None:
    """Refuse to resume a run (``saved``: its ``run.json``) under another MuJoCo: a run's
    tries, and its saved piles and checkpoints, all come from one MuJoCo version, the one
    ``run.json`` records (``towelsim.runs.merge`` checks its sources the same way). A run
    without that record passes."""
    import mujoco

    began = recorded_mujoco(saved)
    if began and began != mujoco.__version__:
        hint = install_hint(began, saved.get("git_revision"))
        raise ConfigError(
            f"{run_dir} was made under MuJoCo {began}, and this is MuJoCo {mujoco.__version__}; "
            f"to resume it, use the same MuJoCo ({hint}), or choose another --out for a run "
            "under this one"
        )


def recorded_mujoco(saved: dict) -> str | None:
    """The MuJoCo version a ``run.json`` records (``None`` for a run from before the record)."""
    return (saved.get("versions") or {}).get("mujoco")


def same_identity(saved: dict | None, ident: dict) -> bool:
    """The same experiments and presets, in any order: the order in which the experiments
    run (a choice of the protocol's code) does not change any of their results."""
    return saved is not None and _normalised(saved) == _normalised(ident)


def _normalised(ident: dict) -> dict:
    experiments = sorted(ident.get("experiments", []), key=lambda e: (e["arm"], e["experiment"]))
    return {**ident, "experiments": experiments}


def _difference(saved: dict, ident: dict) -> str:
    old = _normalised(saved.get("identity", {}))
    if old.get("kind") != ident["kind"]:
        return f"a {old.get('kind')} run"
    a, b = old.get("experiments", []), _normalised(ident)["experiments"]
    if len(a) != len(b):
        return f"{len(a)} experiments, not {len(b)}"
    for x, y in zip(a, b, strict=True):
        diff = [k for k in y if x.get(k) != y[k]]
        if diff:
            return f"{y['arm']} experiment {y['experiment']} differs in {', '.join(diff)}"
    if old.get("presets") != ident.get("presets"):
        return "a physics preset of the same name with other settings"
    if "stacks" not in old:
        return (
            "a run begun before towelsim recorded every setting of a run; resume it with "
            f"the towelsim revision it began under ({saved.get('git_revision', 'see run.json')})"
        )
    return _stack_difference(old["stacks"], ident["stacks"])


def _stack_difference(old: list[dict], new: list[dict]) -> str:
    """Which settings of the resolved stacks differ (``towelsim.runs.stack.StackSpec.tree``)."""
    from towelsim.runs.stack import differences

    if len(old) != len(new):
        return f"{len(old)} distinct stack settings, not {len(new)}"
    paths = sorted({p for a, b in zip(old, new, strict=True) for p in differences(a, b)})
    if not paths:
        return "different settings"
    shown = ", ".join(paths[:6]) + (f" and {len(paths) - 6} more" if len(paths) > 6 else "")
    return f"other settings of {shown}"


def run_campaign(
    kind: str,
    specs: list[ExperimentSpec],
    run_dir: Path,
    meta: dict,
    workers: int = 1,
    executor: str = "process",
    progress: bool = True,
    deadline: float | None = None,
) -> CampaignResult:
    """Run (or resume) every experiment of ``specs`` in ``run_dir``; after ``deadline``
    (``time.time()``) no try starts, and the experiments not finished are listed in
    ``stopped``."""
    run_dir = Path(run_dir)
    try:
        with checkpoint.exclusive(run_dir, wait=False):
            return _run_locked(kind, specs, run_dir, meta, workers, executor, progress, deadline)
    except BlockingIOError:
        raise ConfigError(f"{run_dir} is in use by another running towelsim process") from None


def _run_locked(
    kind, specs, run_dir, meta, workers, executor, progress, deadline
) -> CampaignResult:
    claim_run_dir(run_dir, identity(kind, specs), meta)
    check_mujoco(run_dir, checkpoint.read_json(run_dir / RUN_FILE))
    piles.mark_shared(run_dir, specs)
    runfiles.unpack_run(run_dir)  # a packed run appends to plain files, as any other
    dropped = checkpoint.repair_log(run_dir / LOG, run_dir / "experiments")
    done = {s.key: checkpoint.committed_tries(experiment_dir(run_dir, s)) for s in specs}
    bars = Progress(specs, done, enabled=progress)
    t0 = time.perf_counter()
    results, errors, stopped = {}, {}, []
    try:
        for spec, outcome in run_all(specs, run_dir, workers, executor, bars.on_try, deadline):
            if isinstance(outcome, RunStopped):
                stopped.append(spec.key)
            elif isinstance(outcome, Exception):
                errors[spec.key] = f"{type(outcome).__name__}: {outcome}"
                # at once, not only at the end: a long run may be killed before it ends
                print(f"experiment {spec.key} failed: {errors[spec.key]}", file=sys.stderr)
            else:
                results[spec.key] = outcome
            bars.experiment_done(spec, outcome)
    finally:
        bars.close()
        finished = {s.key for s in specs if checkpoint.has_result(experiment_dir(run_dir, s))}
        piles.release(run_dir, specs, finished)
    wall = time.perf_counter() - t0
    return CampaignResult(results, errors, wall, sum(done.values()), dropped, stopped)


def read_finished(kind: str, specs: list[ExperimentSpec], run_dir: Path) -> CampaignResult:
    """The experiments of a run that have finished, read back without running anything.

    What ``towelsim reproduce --report`` writes its tables from: a long run can be looked at
    while it goes on (in another process) or after it was stopped. The run directory must
    hold a run of exactly these experiments; the others are simply missing.
    """
    run_dir = Path(run_dir)
    if not (run_dir / RUN_FILE).exists():
        raise ConfigError(f"{run_dir} holds no run ({RUN_FILE} is missing)")
    _same_experiments(run_dir, checkpoint.read_json(run_dir / RUN_FILE), kind, specs)
    results = {}
    for spec in specs:
        data = checkpoint.read_result(experiment_dir(run_dir, spec))  # plain or packed
        if data is not None:
            results[spec.key] = ExperimentResult.from_dict(data)
    tries = sum(len(r.records) for r in results.values())
    return CampaignResult(results, {}, 0.0, tries, 0)


def _same_experiments(run_dir: Path, saved: dict, kind: str, specs: list) -> None:
    """A report reads what a run recorded, so it needs the run's experiments (kind and
    keys), not today's settings: a run made by older code, whose identity lacks a setting
    recorded since, still reports (its ``run.json`` says how it was made); resuming it is
    what :func:`claim_run_dir` refuses."""
    old = saved.get("identity") or {}
    if old.get("kind") != kind:
        raise ConfigError(f"{run_dir} holds a {old.get('kind')} run, not a {kind} run")
    have = {experiment_key(e["arm"], e["experiment"]) for e in old.get("experiments", [])}
    want = {s.key for s in specs}
    if have != want:
        extra, missing = sorted(have - want), sorted(want - have)
        raise ConfigError(
            f"{run_dir} holds other experiments (not asked for: {extra[:4]}, not there: "
            f"{missing[:4]}); report it with the arguments it was run with"
        )


def read_for_report(
    kind: str, specs: list[ExperimentSpec], run_dir: Path, stopped_by: str | None = None
):
    """What ``--report`` writes from: the finished experiments (:func:`read_finished`) and
    the run's metadata, with how much of the run the report shows (and, after a run that
    a time limit stopped, ``stopped_by`` says which)."""
    outcome = read_finished(kind, specs, run_dir)
    saved = checkpoint.read_json(Path(run_dir) / RUN_FILE)
    meta = {k: v for k, v in saved.items() if k != "identity"}
    meta.update(report_meta(len(outcome.results), len(specs), stopped_by))
    return outcome, meta


def report_meta(finished: int, total: int, stopped_by: str | None = None) -> dict:
    """What a ``--report`` adds to the run's metadata: how much of the run it shows."""
    if stopped_by is not None and finished < total:
        text = (
            f"stopped by {stopped_by}: {finished} of {total} experiments finished, the others "
            "checkpointed (the same command resumes the run)"
        )
        return {"report_only": text, "report_label": "partial report"}
    if finished == total:
        text = f"all {total} experiments finished; written by `--report` from their results"
        return {"report_only": text, "report_label": "report"}
    text = (
        f"{finished} of {total} experiments finished; written by `--report` without running "
        "anything (the same command without `--report` resumes the run)"
    )
    return {"report_only": text, "report_label": "partial report"}


class Progress:
    """One tqdm bar per arm (tries done of an estimate, success rate, ETA) on a terminal;
    elsewhere (a log file, CI, a batch job) one plain line per finished experiment, since
    bars written to a file are hundreds of carriage-return lines."""

    def __init__(
        self,
        specs: list[ExperimentSpec],
        done: dict[str, int],
        enabled: bool = True,
        stream=None,
    ):
        from tqdm.auto import tqdm

        self.stream = stream if stream is not None else sys.stderr
        self.plain = enabled and not _is_terminal(self.stream)
        self.started = time.perf_counter()
        if self.plain:
            enabled = False
        self.specs = {s.key: s for s in specs}
        self.tries = dict(done)
        self.finished: set[str] = set()
        self.seen = {(k, i) for k, n in done.items() for i in range(n)}
        arms = list(dict.fromkeys(s.arm for s in specs))
        self.success = dict.fromkeys(arms, 0)
        self.count = dict.fromkeys(arms, 0)
        self.bars = {
            arm: tqdm(
                total=self._total(arm),
                initial=sum(n for k, n in done.items() if self.specs[k].arm == arm),
                desc=arm,
                unit="try",
                position=position,
                disable=not enabled,
                dynamic_ncols=True,
                file=self.stream,
            )
            for position, arm in enumerate(arms)
        }

    def _total(self, arm: str) -> int:
        """Tries done where an experiment has finished, else at least the expected tries."""
        total = 0
        for key, spec in self.specs.items():
            if spec.arm == arm:
                n = self.tries[key]
                total += n if key in self.finished else max(n, _expected_tries(spec))
        return total

    def on_try(self, item) -> None:
        key, record = item
        if (key, record["try_index"]) in self.seen:
            return
        self.seen.add((key, record["try_index"]))
        arm = self.specs[key].arm
        self.tries[key] = max(self.tries[key], record["try_index"] + 1)
        self.count[arm] += 1
        self.success[arm] += record["gn"] == 1
        bar = self.bars[arm]
        bar.total = self._total(arm)
        bar.set_postfix(success=f"{self.success[arm] / self.count[arm]:.0%}", refresh=False)
        bar.update(1)

    def experiment_done(self, spec: ExperimentSpec, outcome) -> None:
        """An experiment may end with fewer tries than expected: correct the total."""
        if isinstance(outcome, ExperimentResult):
            self.tries[spec.key] = len(outcome.records)
        self.finished.add(spec.key)
        bar = self.bars[spec.arm]
        bar.total = self._total(spec.arm)
        bar.refresh()
        if self.plain:
            self._line(spec, outcome)

    def _line(self, spec: ExperimentSpec, outcome) -> None:
        """The plain progress line of a finished (or failed) experiment."""
        arm = spec.arm
        done = len(self.finished)
        what = (
            f"{len(outcome.records)} tries, {sum(r['gn'] == 1 for r in outcome.records)} GN = 1"
            if isinstance(outcome, ExperimentResult)
            else f"failed: {outcome}"
        )
        rate = self.success[arm] / self.count[arm] if self.count[arm] else 0.0
        minutes = (time.perf_counter() - self.started) / 60
        print(
            f"[{done}/{len(self.specs)} experiments, {minutes:.1f} min] {spec.key}: {what}; "
            f"{arm} so far {self.success[arm]}/{self.count[arm]} = {rate:.0%}",
            file=self.stream,
            flush=True,
        )

    def close(self) -> None:
        for bar in self.bars.values():
            bar.close()


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def _expected_tries(spec: ExperimentSpec) -> int:
    """Tries an experiment is expected to take (until empty: one per towel)."""
    return spec.tries if spec.protocol == FIXED_TRIES else min(spec.towels, spec.tries)
