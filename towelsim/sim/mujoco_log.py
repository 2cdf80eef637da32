"""MuJoCo's warnings into Python's logging, not into a file in the working directory.

MuJoCo's default warning handler prints to standard error and appends to
``MUJOCO_LOG.TXT`` in the current directory. :func:`route_warnings` (called when
``towelsim.sim.scene`` is imported, i.e. before any towelsim simulation) hands every
warning to the logger ``towelsim.mujoco`` instead: shown on standard error as before
(Python's last-resort handler prints warnings when nothing is configured), filtered or
redirected like any other log, and no stray file. Instability itself is still detected
from ``mjData.warning`` counters (``towelsim.sim.stability``), not from these messages.
"""

from __future__ import annotations

import logging

import mujoco

#: the logger MuJoCo's warnings go to
LOGGER = logging.getLogger("towelsim.mujoco")


def _log(message: str) -> None:
    LOGGER.warning(message)


def route_warnings() -> None:
    """Install the handler, unless another handler is already set (a user's own)."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_log)
