"""``towelsim view``: MuJoCo's viewer on a pile and on pick tries, run headless under Xvfb."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

from towelsim.cli import main


def test_without_a_display_it_stops_before_building_anything(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "--towels", "1"]) == 2
    assert "needs a display" in capsys.readouterr().err


@pytest.mark.skipif(
    shutil.which("xvfb-run") is None,
    reason="xvfb-run is not installed (scripts/setup.sh --test installs it)",
)
def test_the_viewer_shows_a_pile_and_a_pick_try_under_xvfb():
    command = [sys.executable, "-m", "towelsim.cli", "view", "--towels", "1", "--tries", "1"]
    out = subprocess.run(
        ["xvfb-run", "-a", *command, "--seconds", "2"],
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")},
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "try 0: GN" in out.stdout
