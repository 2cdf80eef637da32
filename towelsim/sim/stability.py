"""Detecting a simulation that went unstable: NaN state, MuJoCo warnings, escaped vertices.

An unstable run must never pass silently into a result. :class:`StabilityMonitor` is
called by the scene every few steps and raises
:class:`~towelsim.errors.SimulationUnstableError` (with the seed) on the first sign. A step
of the intersection-free contact whose solve runs past an iteration budget (MuJoCo puts no
cap on it) is a *stalled* simulation, raised the same way (:meth:`StabilityMonitor.check_step`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from towelsim.errors import SimulationUnstableError
from towelsim.sim.layouts import Box

#: MuJoCo warnings that mean the state can no longer be trusted.
FATAL_WARNINGS = {
    mujoco.mjtWarning.mjWARN_BADQACC: "bad acceleration (solver diverged)",
    mujoco.mjtWarning.mjWARN_BADQVEL: "bad velocity",
    mujoco.mjtWarning.mjWARN_BADQPOS: "bad position",
    mujoco.mjtWarning.mjWARN_CNSTRFULL: "constraint arena full (raise PhysicsConfig memory)",
    mujoco.mjtWarning.mjWARN_CONTACTFULL: "contact buffer full",
}

#: MuJoCo warnings that leave the state usable but mark steps as less accurate: counted
#: per try (``TryRecord.mujoco_warnings``) so a result shows how often they came, never a
#: reset. ``inertia`` is raised when the mass-matrix solve did not converge ("Flex
#: stiffness is too ill-conditioned": the CG solver's ``M + h^2 K`` solve hit its
#: iteration cap) or the matrix is near singular; ``bad_ctrl`` when a control was not
#: finite and was zeroed.
COUNTED_WARNINGS = {
    mujoco.mjtWarning.mjWARN_INERTIA: "inertia",
    mujoco.mjtWarning.mjWARN_BADCTRL: "bad_ctrl",
}


def counted_warnings(data: mujoco.MjData) -> dict[str, int]:
    """MuJoCo's running counts of the :data:`COUNTED_WARNINGS` in ``data``, by name."""
    return {name: int(data.warning[w].number) for w, name in COUNTED_WARNINGS.items()}


def warnings_since(data: mujoco.MjData, before: dict[str, int]) -> dict[str, int]:
    """The counted warnings raised since ``before`` (from :func:`counted_warnings`),
    only those that rose."""
    rises = {name: n - before.get(name, 0) for name, n in counted_warnings(data).items()}
    return {name: rise for name, rise in rises.items() if rise > 0}


class StabilityMonitor:
    """Checks one ``MjData`` for signs of divergence.

    Args:
        model: the compiled model.
        bounds: vertices of towels in the scene must stay inside this box.
        seed: seed of the scene, quoted in every error so the failure can be replayed.
    """

    def __init__(self, model: mujoco.MjModel, bounds: Box, seed: int | None):
        self.model = model
        self.bounds = bounds
        self.seed = seed
        self._seen = {w: 0 for w in FATAL_WARNINGS}
        #: while set, a step whose solver ran more iterations than this (in any island) is
        #: stalled (:meth:`check_step`); the scene sets it for its intersection-free blocks
        self.max_iterations: int | None = None

    def sync(self, data: mujoco.MjData) -> None:
        """Take the warnings already counted in ``data`` as seen (after a restore)."""
        self._seen = {w: int(data.warning[w].number) for w in FATAL_WARNINGS}

    def check(self, data: mujoco.MjData, active_vertices: np.ndarray) -> None:
        """Raise if the state is non-finite, a new fatal warning appeared, or a vertex left."""
        if not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
            self._fail(data, "non-finite state (NaN or inf in qpos/qvel)", "nan")
        for warning, meaning in FATAL_WARNINGS.items():
            count = int(data.warning[warning].number)
            if count > self._seen[warning]:
                self._seen[warning] = count
                self._fail(data, f"MuJoCo warning: {meaning}", "warning")
        if len(active_vertices) and not self.bounds.contains(active_vertices).all():
            self._fail(data, "towel vertices escaped the scene bounds", "escaped")

    def check_step(self, data: mujoco.MjData) -> None:
        """Raise if the step just taken ran more solver iterations than
        :attr:`max_iterations` (``reason="stalled"``): the intersection-free contact's solve
        has no iteration cap of its own, and a step that needs tens of thousands of
        iterations takes minutes, every step after it as well."""
        if self.max_iterations is None:
            return
        used = int(data.solver_niter[: max(1, data.nisland)].max())
        if used > self.max_iterations:
            self._fail(
                data,
                f"the step's solve took {used} iterations, over the budget of "
                f"{self.max_iterations} (PhysicsConfig.ipc_max_iterations)",
                "stalled",
            )

    def _fail(self, data: mujoco.MjData, what: str, reason: str) -> None:
        raise SimulationUnstableError(
            f"simulation unstable at t={data.time:.3f} s: {what}", seed=self.seed, reason=reason
        )
