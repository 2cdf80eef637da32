"""``towelsim view``: MuJoCo's interactive viewer on a pile, and on pick tries as they run.

Builds the pile of the arguments (the same seeded drop and settle as ``towelsim scene`` and
``towelsim pick``) and opens ``mujoco.viewer`` on it. With ``--tries N`` the robot makes
the pick tries of ``towelsim pick`` with the same arguments, shown as they are simulated
(the same seed gives the same tries: a replay of that pick); without, the pile is simulated
on in the viewer (drag a towel with the mouse: double-click it, then Ctrl + right drag).
The window stays open until it is closed, or for ``--seconds`` of wall time once the tries
are done (for scripts; the tries themselves are never cut short by it).

The viewer needs a display: on a machine without one, run it under ``xvfb-run`` (the tests
do) or it stops with exit status 2 before building anything.
"""

from __future__ import annotations

import argparse
import os
import time


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from towelsim.commands import add_pick_stack

    add_pick_stack(parser)
    parser.add_argument(
        "--tries", type=int, default=0, help="pick tries to make and show (0: the pile only)"
    )
    parser.add_argument(
        "--seconds",
        type=float,
        default=None,
        help="close the viewer this long (wall) after the tries",
    )


def run(args: argparse.Namespace) -> int:
    from towelsim.errors import ConfigError

    if args.tries < 0:
        raise ConfigError(f"--tries must be 0 or more, got {args.tries}")
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigError(
            "the viewer needs a display and there is none (DISPLAY is unset): run it on a "
            "desktop, or under xvfb-run"
        )
    import mujoco.viewer

    from towelsim.commands import pick_stack_spec
    from towelsim.runs.stack import build

    stack = build(pick_stack_spec(args))
    scene = stack.scene
    if args.tries:
        # the D435's offscreen GL context is made before the viewer's (made after it, on
        # the same display, the two contexts' buffer swaps collide)
        stack.runner.camera.renderer  # noqa: B018
    ends = None  # set once the tries are done: a slow machine still shows them all
    with mujoco.viewer.launch_passive(scene.model, scene.data) as viewer:

        def open_() -> bool:
            return viewer.is_running() and (ends is None or time.monotonic() < ends)

        def show(_phase: str = "") -> None:
            if open_():
                viewer.sync()

        stack.picker.observer = show
        for k in range(args.tries):
            if not open_() or not scene.in_pile:
                break
            record = stack.runner.one_try(k)
            print(f"try {k}: GN {record.gn}, {record.failure}", flush=True)
        stack.close()  # the D435's GL context, while the viewer's is still alive
        if args.seconds is not None:
            ends = time.monotonic() + args.seconds
        while open_():  # the pile, simulated on
            step_start = time.monotonic()
            scene.step(1)
            viewer.sync()
            time.sleep(max(0.0, scene.model.opt.timestep - (time.monotonic() - step_start)))
    _wait_closed(viewer)
    return 0


def _wait_closed(viewer, timeout: float = 10.0) -> None:
    """Leaving ``launch_passive`` only asks its thread to close the window; wait until it
    has, or exiting the process tears GL down under it (EGL's exit handler: a crash)."""
    ends = time.monotonic() + timeout
    while viewer.is_running() and time.monotonic() < ends:
        time.sleep(0.01)
    import threading

    for thread in threading.enumerate():  # the viewer's own thread, to its end
        if thread is not threading.current_thread() and "launch" in (thread.name or ""):
            thread.join(max(0.0, ends - time.monotonic()))
