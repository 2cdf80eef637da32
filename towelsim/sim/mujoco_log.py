"""MuJoCo's warnings into Python's logging, not onto the terminal or into a stray file.

MuJoCo's default warning handler prints to standard error and appends to
``MUJOCO_LOG.TXT`` in the current directory. :func:`route_warnings` (called when
``towelsim.sim.scene`` is imported, i.e. before any towelsim simulation) hands every
warning to the logger ``towelsim.mujoco`` instead. The ``towelsim`` logger has a
``NullHandler`` (``towelsim.logs``): a program that configures no logging sees none of
this text, one that does receives it like any other record; the ``towelsim`` command
writes it to the run's log file (``OUT/towelsim.log``; on standard error too with ``-v``).
Instability itself is still detected from ``mjData.warning`` counters
(``towelsim.sim.stability``), and the warnings that do not reset a try are counted per try,
not read from these messages.
"""

from __future__ import annotations

import logging

import mujoco

from towelsim import logs

#: the logger MuJoCo's warnings go to
LOGGER = logging.getLogger(logs.MUJOCO_LOGGER_NAME)


def _log(message: str) -> None:
    LOGGER.warning(message)


def route_warnings() -> None:
    """Install the handler, unless another handler is already set (a user's own). In a
    worker process of a ``towelsim`` command, first send towelsim's records to the
    command's log file (``towelsim.logs.from_environment``)."""
    logs.from_environment()
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_log)
