"""towelsim: picking towels from a pile, in MuJoCo.

A simulation benchmark and Gymnasium environment reproducing *Picking Towels in Point
Clouds* (Wang et al., Sensors 2019). Importing this package registers the Gymnasium ids and
the old flat module paths (``towelsim._moved``), gives the ``towelsim`` logger a
``NullHandler`` (``towelsim.logs``: MuJoCo's warnings reach no terminal unless the program
configures logging) and does nothing else: it sets no environment variable, imports no
MuJoCo, compiles nothing and downloads nothing.
"""

from __future__ import annotations

__version__ = "0.1.0"

# A library's logging: records go nowhere unless the program configures logging (the
# ``towelsim`` command does, into a run's log file: towelsim.logs).
from towelsim.logs import install_null_handler as _install_null_handler  # noqa: E402

_install_null_handler()

# Register the Gymnasium environments (by entry-point string: nothing is compiled or
# imported from MuJoCo here). ``gymnasium.register_envs(towelsim)`` works as well.
from towelsim.envs.registration import register_envs as _register_envs  # noqa: E402

_register_envs()

# The core's modules moved into subpackages (towelsim.sim, .robot, .sensing, .runs,
# .reporting, .paper); their old flat paths still import, as the same modules.
from towelsim._moved import install as _install_moved  # noqa: E402

_install_moved()
