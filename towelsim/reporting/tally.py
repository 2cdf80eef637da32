"""Counting tries: GN columns, failure classes, timings (from try-record dicts)."""

from __future__ import annotations

import collections
import dataclasses
import statistics
from pathlib import Path

from towelsim.robot.outcome import gn_column


@dataclasses.dataclass(frozen=True)
class GNCounts:
    """Tries of one experiment (or a total) by the paper's GN columns (2 = "2 or more")."""

    gn0: int
    gn1: int
    gn2: int

    @property
    def tries(self) -> int:
        return self.gn0 + self.gn1 + self.gn2

    @property
    def success_rate(self) -> float:
        return self.gn1 / self.tries if self.tries else float("nan")

    def as_tuple(self) -> tuple[int, int, int]:
        return self.gn0, self.gn1, self.gn2

    def __add__(self, other: GNCounts) -> GNCounts:
        return GNCounts(self.gn0 + other.gn0, self.gn1 + other.gn1, self.gn2 + other.gn2)


ZERO = GNCounts(0, 0, 0)


def gn_counts(records: list[dict]) -> GNCounts:
    """GN columns of some tries."""
    columns = collections.Counter(gn_column(r["gn"]) for r in records)
    return GNCounts(columns[0], columns[1], columns[2])


def total(counts) -> GNCounts:
    return sum(counts, ZERO)


def failure_counts(records: list[dict]) -> dict[str, int]:
    """How many tries ended in each failure class (``none`` = success)."""
    return dict(collections.Counter(r["failure"] for r in records).most_common())


def replan_counts(records: list[dict]) -> dict[str, int]:
    """Tries that asked the planner again around an unreachable grasp, and the grasps
    rejected in all (``TryRecord.replans``; absent in records older than it: 0)."""
    replans = [r.get("replans", 0) for r in records]
    return {"tries": sum(n > 0 for n in replans), "grasps": sum(replans)}


def replans_text(counts: dict[str, int]) -> str:
    return (
        f"{counts['tries']} tries replanned around an unreachable grasp "
        f"({counts['grasps']} grasps rejected before the one executed or scored)"
    )


def warning_counts(records: list[dict]) -> dict:
    """Tries during which MuJoCo raised a warning that does not reset a try, and the
    warnings by name (``TryRecord.mujoco_warnings``); ``recorded`` is how many of the
    records carry the field (records older than it say nothing either way)."""
    recorded = [r["mujoco_warnings"] for r in records if "mujoco_warnings" in r]
    by_name: collections.Counter = collections.Counter()
    for warnings in recorded:
        by_name.update(warnings)
    return {
        "recorded": len(recorded),
        "tries": sum(bool(w) for w in recorded),
        "warnings": dict(sorted(by_name.items())),
    }


def warnings_text(counts: dict) -> str:
    if not counts.get("recorded"):
        return "MuJoCo's non-fatal warnings: not recorded (tries logged before the count)"
    names = ", ".join(f"{k} {v}" for k, v in counts["warnings"].items()) or "none"
    return (
        f"{counts['tries']} of {counts['recorded']} tries raised MuJoCo warnings that do "
        f"not reset a try ({names}; `towelsim.sim.stability.COUNTED_WARNINGS`)"
    )


def warning_tries(records: list[dict]) -> dict[str, int]:
    """How many tries raised each MuJoCo warning that does not reset a try, by name."""
    by_name: collections.Counter = collections.Counter()
    for r in records:
        by_name.update(name for name, n in r.get("mujoco_warnings", {}).items() if n)
    return dict(sorted(by_name.items()))


def warnings_line(counts: dict, log: Path | None = None) -> str:
    """The console's one line on those warnings: how many tries raised them, the tries
    per warning (``tries_by_name``, from :func:`warning_tries`; else the warnings' own
    counts) and the run's log file ``log``, which holds MuJoCo's text, when there is one
    (MuJoCo also warns outside the tries, e.g. while a pile settles)."""
    recorded = counts.get("recorded", 0)
    where = f"; the run's log is {log}" if log is not None else ""
    if not recorded:
        return f"MuJoCo warnings: not counted (no try, or tries logged before the count){where}"
    if not counts["tries"]:
        return f"MuJoCo warnings: none in {recorded} tries{where}"
    by_name = counts.get("tries_by_name") or counts["warnings"]
    names = ", ".join(f"{name} {n}" for name, n in by_name.items())
    where = f"; their text is in {log}" if log is not None else ""
    return f"MuJoCo warnings: {counts['tries']} of {recorded} tries raised them ({names}){where}"


def timings(records: list[dict]) -> dict[str, float]:
    """Median wall seconds per try and median planner latency (ms)."""
    if not records:
        return {}
    return {
        "median_try_wall_s": round(statistics.median(r["wall_s"] for r in records), 2),
        "mean_try_wall_s": round(statistics.fmean(r["wall_s"] for r in records), 2),
        "median_plan_ms": round(statistics.median(r["plan_ms"] for r in records), 1),
        "tries": len(records),
    }
