"""The exception hierarchy of towelsim.

Every error the library raises on purpose derives from :class:`TowelsimError`, so a caller
can catch one type. Messages say what was wrong and what to do about it.
"""

from __future__ import annotations


class TowelsimError(Exception):
    """Base class of every error raised by towelsim."""


class ConfigError(TowelsimError, ValueError):
    """A configuration value is out of range or inconsistent."""


class SensorError(TowelsimError, ValueError):
    """The sensor was given, or produced, unusable input (empty depth, bad resolution)."""


class PlannerInputError(TowelsimError, ValueError):
    """A planner was given input it cannot interpret (wrong shape, non-finite camera pose)."""


class SimulationUnstableError(TowelsimError, RuntimeError):
    """The physics diverged: NaN state, MuJoCo warnings, or vertices escaping the scene.

    Attributes:
        seed: the seed of the scene that went unstable, so the failure can be replayed.
        reason: a short machine-readable reason ("nan", "warning", "escaped", or "stalled":
            a step's solve ran past its iteration budget).
    """

    def __init__(self, message: str, *, seed: int | None = None, reason: str = "unknown"):
        super().__init__(f"{message} (seed={seed}, reason={reason})")
        self.seed = seed
        self.reason = reason


class RunStopped(TowelsimError):
    """A run reached its time limit (``--stop-after``): no new try was started.

    The experiment it names is checkpointed after its last finished try; the same command
    resumes it.
    """


def install_hint(version: str, revision: str | None = None) -> str:
    """How to get MuJoCo ``version`` back, for the messages that refuse a run, a merge or a
    saved state made under another MuJoCo. towelsim pins the MuJoCo its tests and runs come
    from (``pyproject.toml``), so another one is installed in a checkout of a towelsim
    revision that allows it, such as the one that made the run (``revision``, from
    ``run.json``), in one pip command with towelsim, so that pip also picks the dm-control
    that goes with it (a newer dm-control may require a newer MuJoCo)."""
    where = f"towelsim {revision}" if revision else "the towelsim revision that made it"
    return f'pip install -e . "mujoco=={version}" in a checkout of {where}'
