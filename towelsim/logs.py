"""Where towelsim's log records go: nowhere for a library user, into a run's log file for
the command line.

towelsim logs through Python's ``logging`` under the logger ``towelsim``; today those
records are MuJoCo's warning text (the logger ``towelsim.mujoco``, see
``towelsim.sim.mujoco_log``). Importing towelsim gives the ``towelsim`` logger a
``NullHandler``, as the logging HOWTO advises for libraries: a program that configures no
logging sees none of it (no raw MuJoCo text on its terminal), one that configures logging
receives every record as usual.

The ``towelsim`` command sends them to a log file for the length of a command
(:func:`run_log`), appended: ``OUT/towelsim.log`` for a command with an ``--out`` folder,
else :func:`state_log_file` (``$XDG_STATE_HOME/towelsim/towelsim.log``, or
``~/.local/state/towelsim/towelsim.log``); ``--log-file PATH`` chooses another file
(:func:`log_file`). Records of towelsim's other loggers, at INFO and above, still reach
standard error; with ``-v`` MuJoCo's warnings do too. Worker processes that a command
spawns read the same settings from their environment (:func:`from_environment`, called
where MuJoCo's warnings are routed, before any simulation).
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
from collections.abc import Iterator
from pathlib import Path

#: the top-level logger of towelsim
LOGGER_NAME = "towelsim"
#: the logger MuJoCo's warnings go to (``towelsim.sim.mujoco_log.LOGGER``)
MUJOCO_LOGGER_NAME = "towelsim.mujoco"
#: the log file's name in a command's ``--out`` folder
FILE_NAME = "towelsim.log"
#: environment variables through which a command's worker processes find its log
FILE_ENV = "TOWELSIM_LOG_FILE"
VERBOSE_ENV = "TOWELSIM_LOG_VERBOSE"

_FILE_FORMAT = "%(asctime)s %(processName)s %(name)s %(levelname)s: %(message)s"
_STDERR_FORMAT = "%(name)s: %(levelname)s: %(message)s"


class _LogFile(logging.FileHandler):
    """Appends to the log file, made (with its folder) at the first record, not before;
    a file that cannot be written is said once on standard error, not at every record."""

    def __init__(self, path: Path):
        super().__init__(path, mode="a", encoding="utf-8", delay=True)
        self._failed = False

    def _open(self):
        Path(self.baseFilename).parent.mkdir(parents=True, exist_ok=True)
        return super()._open()

    def emit(self, record: logging.LogRecord) -> None:
        try:
            super().emit(record)
        except OSError:  # the file could not be opened (FileHandler lets that through)
            self.handleError(record)

    def handleError(self, record: logging.LogRecord) -> None:
        if not self._failed:
            self._failed = True
            error = sys.exc_info()[1]
            print(f"towelsim: cannot write the log {self.baseFilename}: {error}", file=sys.stderr)


class _Stderr(logging.StreamHandler):
    """Standard error, for the records a user should see (not MuJoCo's, unless ``-v``)."""

    def __init__(self, verbose: bool):
        super().__init__(sys.stderr)
        if not verbose:
            self.addFilter(_not_mujoco)


def _not_mujoco(record: logging.LogRecord) -> bool:
    name = record.name
    return not (name == MUJOCO_LOGGER_NAME or name.startswith(MUJOCO_LOGGER_NAME + "."))


def install_null_handler() -> None:
    """Give the ``towelsim`` logger a ``NullHandler`` (once): records reach no terminal
    unless the program configures logging."""
    logger = logging.getLogger(LOGGER_NAME)
    if not any(isinstance(h, logging.NullHandler) for h in logger.handlers):
        logger.addHandler(logging.NullHandler())


def state_log_file() -> Path:
    """The log of commands without ``--out``: ``$XDG_STATE_HOME/towelsim/towelsim.log``
    (``~/.local/state`` when the variable is unset or not an absolute path)."""
    base = os.environ.get("XDG_STATE_HOME", "")
    root = Path(base) if os.path.isabs(base) else Path.home() / ".local" / "state"
    return root / "towelsim" / FILE_NAME


def log_file(args) -> Path:
    """The log file of a command: ``--log-file``, else ``OUT/towelsim.log`` for a command
    with an ``--out`` folder, else :func:`state_log_file`."""
    chosen = getattr(args, "log_file", None)
    if chosen:
        return Path(chosen)
    out = getattr(args, "out", None)
    if isinstance(out, (str, os.PathLike)):
        return Path(out) / FILE_NAME
    return state_log_file()


def written_log(path: Path | None) -> Path | None:
    """``path`` if a log file is there (records were written to it), else None."""
    return path if path is not None and Path(path).is_file() else None


def _ours(logger: logging.Logger) -> list[logging.Handler]:
    return [h for h in logger.handlers if isinstance(h, (_LogFile, _Stderr))]


def install(path: Path, verbose: bool = False) -> list[logging.Handler]:
    """Send towelsim's records (INFO and above) to the log file ``path`` and the ones a
    user should see to standard error (MuJoCo's too with ``verbose``); replaces handlers
    an earlier call installed. Returns the handlers (for :func:`uninstall`)."""
    uninstall(_ours(logging.getLogger(LOGGER_NAME)))
    return _add(path, verbose)


def _add(path: Path, verbose: bool) -> list[logging.Handler]:
    logger = logging.getLogger(LOGGER_NAME)
    handlers = [_LogFile(Path(path)), _Stderr(verbose)]
    handlers[0].setFormatter(logging.Formatter(_FILE_FORMAT))
    handlers[1].setFormatter(logging.Formatter(_STDERR_FORMAT))
    for handler in handlers:
        logger.addHandler(handler)
    if logger.level == logging.NOTSET or logger.level > logging.INFO:
        logger.setLevel(logging.INFO)
    return handlers


def uninstall(handlers: list[logging.Handler]) -> None:
    logger = logging.getLogger(LOGGER_NAME)
    for handler in handlers:
        logger.removeHandler(handler)
        handler.close()


@contextlib.contextmanager
def run_log(path: Path, verbose: bool = False) -> Iterator[Path]:
    """For the length of a command: towelsim's records to ``path`` (:func:`install`),
    in this process and in the worker processes it starts (through :data:`FILE_ENV`);
    afterwards logging and the environment are as they were (a command run inside
    another, as ``bench smoke`` runs ``reproduce``, gives the outer one its log back)."""
    logger = logging.getLogger(LOGGER_NAME)
    level = logger.level
    saved = {name: os.environ.get(name) for name in (FILE_ENV, VERBOSE_ENV)}
    outer = _ours(logger)
    for handler in outer:
        logger.removeHandler(handler)
    handlers = _add(path, verbose)
    os.environ[FILE_ENV] = str(Path(path).absolute())
    os.environ[VERBOSE_ENV] = "1" if verbose else "0"
    try:
        yield Path(path)
    finally:
        uninstall(handlers)
        for handler in outer:
            logger.addHandler(handler)
        logger.setLevel(level)
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def from_environment() -> None:
    """In a process that a ``towelsim`` command started (a worker of a spawned pool): send
    the records where the command sends its own, as :data:`FILE_ENV` says. Nothing when
    the variable is unset or this process's records already have a log."""
    path = os.environ.get(FILE_ENV)
    if path and not _ours(logging.getLogger(LOGGER_NAME)):
        install(Path(path), os.environ.get(VERBOSE_ENV) == "1")
