"""Experiments of other run directories taken into a run: one campaign, several runs.

A long campaign is often run in parts: Tables 1–4 on one machine and Tables 5–6 on
another, or one table per batch job. :func:`merge_runs` copies into a run directory the
experiments of other run directories that belong to it, so that one ``summary.md`` covers
them all (``towelsim reproduce --merge-from DIR``):

* an experiment is taken only if this run has the same spec (seeds, pile size, tries,
  planner, physics preset) and the preset has the same settings: the copied tries are
  exactly the tries this run would have made; a spec of the same key that differs is
  refused with a :class:`~towelsim.errors.ConfigError`;
* finished and unfinished experiments alike: an unfinished one is copied with its
  checkpoint, and the run resumes it;
* an experiment is copied only if the source holds more of its tries than this run, so
  the same command can be run again (after the sources made progress) and nothing is
  copied twice; the experiment's lines of ``tries.jsonl`` and its gallery pictures come
  with it (a packed source, ``towelsim.runs.runfiles``, is read as it is; the log of this run
  is made plain before it is written);
* every source must have been made under the MuJoCo version of this run (``run.json``
  records it): a run's tries all come from one MuJoCo;
* each source's command, revision, machine, versions and dates are kept in ``run.json`` under
  ``merged_from`` and shown in ``summary.md``: the copied tries were made by that code.

A source that a running towelsim process holds is refused: its checkpoints may be in the
middle of a write.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

from towelsim.errors import ConfigError, install_hint
from towelsim.runs import checkpoint, runfiles
from towelsim.runs.campaign import RUN_FILE, claim_run_dir, recorded_mujoco
from towelsim.runs.experiment import LOG
from towelsim.runs.study import ExperimentSpec, experiment_key

MERGED = "merged_from"
_SOURCE_META = ("command", "started_utc", "git_revision", "machine", "versions")


@dataclasses.dataclass
class MergeReport:
    """Per source directory, the experiment keys copied from it (with their tries)."""

    copied: dict[str, dict[str, int]]

    def text(self) -> str:
        if not any(self.copied.values()):
            return "nothing to copy (this run holds as many tries of every experiment)"
        parts = []
        for source, keys in self.copied.items():
            tries = sum(keys.values())
            noun = "experiment" if len(keys) == 1 else "experiments"
            parts.append(f"{source}: {len(keys)} {noun}, {tries} tries copied")
        return "; ".join(parts)


def merge_runs(run_dir: Path, ident: dict, meta: dict, sources: list[Path]) -> MergeReport:
    """Copy into ``run_dir`` (a run of identity ``ident``; created with ``meta`` if new) the
    experiments of ``sources`` that belong to it and that the sources hold more of."""
    run_dir = Path(run_dir)
    copied: dict[str, dict[str, int]] = {}
    try:
        with checkpoint.exclusive(run_dir, wait=False):
            claim_run_dir(run_dir, ident, meta)
            for source in sources:
                copied[str(source)] = _merge_one(run_dir, ident, Path(source))
    except BlockingIOError:
        raise ConfigError(f"{run_dir} is in use by another running towelsim process") from None
    return MergeReport(copied)


def merged_from(run_dir: Path) -> list[dict]:
    """The sources recorded in ``run_dir/run.json`` (empty for a run made in one piece)."""
    path = Path(run_dir) / RUN_FILE
    return checkpoint.read_json(path).get(MERGED, []) if path.exists() else []


def _merge_one(run_dir: Path, ident: dict, source: Path) -> dict[str, int]:
    if source.resolve() == run_dir.resolve():
        raise ConfigError(f"--merge-from {source} is the run directory itself")
    if not (source / RUN_FILE).exists():
        raise ConfigError(f"{source} holds no run ({RUN_FILE} is missing)")
    try:
        with checkpoint.exclusive(source, wait=False):
            saved = checkpoint.read_json(source / RUN_FILE)
            keys = _matching(ident, saved.get("identity", {}), source)
            if keys:
                _same_mujoco(source, saved, checkpoint.read_json(run_dir / RUN_FILE))
            copied = {}
            for key in keys:
                theirs = checkpoint.committed_tries(source / "experiments" / key)
                if theirs > checkpoint.committed_tries(run_dir / "experiments" / key):
                    _copy_experiment(source, run_dir, key)
                    copied[key] = theirs
    except BlockingIOError:
        raise ConfigError(
            f"{source} is in use by a running towelsim process: merge it after that run "
            "stops (--stop-after ends a run at a time limit)"
        ) from None
    if copied:
        _record_source(run_dir, source, saved, sorted(copied))
    return copied


def _matching(ident: dict, theirs: dict, source: Path) -> list[str]:
    """Keys of the source's experiments that this run holds with the same spec and preset."""
    if theirs.get("kind") != ident["kind"]:
        raise ConfigError(f"{source} holds a {theirs.get('kind')} run, not {ident['kind']}")
    ours = {experiment_key(e["arm"], e["experiment"]): e for e in ident["experiments"]}
    keys = []
    for spec in theirs.get("experiments", []):
        key = experiment_key(spec["arm"], spec["experiment"])
        if key not in ours:
            continue  # not part of this run (another table, say): left alone
        differ = sorted(k for k in set(spec) | set(ours[key]) if spec.get(k) != ours[key].get(k))
        if differ:
            raise ConfigError(
                f"{source}: experiment {key} differs from this run's in {', '.join(differ)}"
            )
        name = spec["physics"]
        if theirs.get("presets", {}).get(name) != ident["presets"][name]:
            raise ConfigError(
                f"{source}: physics preset {name!r} had other settings there; its tries are "
                "not tries of this run"
            )
        _same_stack(source, theirs, ours[key])
        keys.append(key)
    return keys


def _same_stack(source: Path, theirs: dict, spec: dict) -> None:
    """The source's run resolved this experiment's settings as this run does
    (``towelsim.runs.stack.StackSpec.tree``), or its tries are not tries of this run."""
    if "stacks" not in theirs:
        raise ConfigError(
            f"{source} was begun before towelsim recorded every setting of a run, so its "
            "tries cannot be shown to be tries of this run; finish it with the towelsim "
            "revision it began under (its run.json says which) and report it on its own"
        )
    tree = ExperimentSpec(**spec).stack().tree(seed=False)
    if tree not in theirs["stacks"]:
        raise ConfigError(
            f"{source}: experiment {experiment_key(spec['arm'], spec['experiment'])} was run "
            "with other settings there (towelsim.runs.stack); its tries are not tries of this run"
        )


def _same_mujoco(source: Path, theirs: dict, ours: dict) -> None:
    """A run's tries all come from one MuJoCo version (``towelsim.runs.campaign.check_mujoco``)."""
    a, b = recorded_mujoco(theirs), recorded_mujoco(ours)
    if a and b and a != b:
        raise ConfigError(
            f"{source} was made under MuJoCo {a}, and this run under MuJoCo {b}; a run's tries "
            f"all come from one MuJoCo: merge it into a run made under MuJoCo {a} "
            f"({install_hint(a, theirs.get('git_revision'))})"
        )


def _copy_experiment(source: Path, run_dir: Path, key: str) -> None:
    """The experiment's directory, its log lines and its gallery pictures, replacing what
    ``run_dir`` held of it (fewer tries of the same spec: the same tries, by the seed)."""
    dest = run_dir / "experiments" / key
    shutil.rmtree(dest, ignore_errors=True)
    shutil.copytree(source / "experiments" / key, dest, ignore=shutil.ignore_patterns(".lock"))
    gallery = run_dir / "gallery"
    for old in gallery.glob(f"{key}_*"):
        old.unlink()
    pictures = sorted((source / "gallery").glob(f"{key}_*"))
    if pictures:
        gallery.mkdir(exist_ok=True)
        for picture in pictures:
            shutil.copy2(picture, gallery / picture.name)
    runfiles.unpack_log(run_dir)
    kept = _log_lines(run_dir, lambda k: k != key)
    new = _log_lines(source, lambda k: k == key)
    checkpoint.write_atomic(run_dir / LOG, "".join(line + "\n" for line in kept + new))


def _log_lines(run_dir: Path, keep) -> list[str]:
    """The lines of a run's log (plain or packed) whose experiment ``keep`` accepts."""
    lines = []
    for line in runfiles.log_text(run_dir).splitlines():
        try:
            key = json.loads(line)["experiment_key"]
        except (ValueError, KeyError, TypeError):
            continue  # a torn line: repair_log drops those anyway
        if keep(key):
            lines.append(line)
    return lines


def _record_source(run_dir: Path, source: Path, saved: dict, keys: list[str]) -> None:
    path = run_dir / RUN_FILE
    data = checkpoint.read_json(path)
    entry = {"source": str(source), **{k: saved.get(k) for k in _SOURCE_META}}
    entries = [e for e in data.get(MERGED, []) if e.get("source") != str(source)]
    previous = next((e for e in data.get(MERGED, []) if e.get("source") == str(source)), {})
    entry["experiments"] = sorted(set(previous.get("experiments", [])) | set(keys))
    data[MERGED] = [*entries, entry]
    checkpoint.write_json(path, data)
