"""How a run was made: command, date, git revision, machine, software versions."""

from __future__ import annotations

import datetime
import os
import platform
import shlex
import subprocess
import sys
from pathlib import Path


def git_revision(where: Path | None = None) -> str:
    """``git describe --always --dirty`` of the source tree, or ``unknown``."""
    where = where or Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--abbrev=12"],
            cwd=where,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else "unknown"


def machine() -> str:
    """CPU model, cores available to this process, memory."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    memory = ""
    try:
        kb = int(Path("/proc/meminfo").read_text().split()[1])
        memory = f", {kb / 2**20:.0f} GiB"
    except (OSError, ValueError, IndexError):
        pass
    return f"{cpu}, {cores} cores{memory}, {platform.system()} {platform.release()}"


def versions() -> dict[str, str]:
    import mujoco
    import numpy

    return {
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "numpy": numpy.__version__,
    }


def run_metadata(argv: list[str] | None = None) -> dict:
    """Everything recorded about a run when it starts."""
    argv = sys.argv if argv is None else argv
    return {
        "command": " ".join(shlex.quote(a) for a in ["towelsim", *argv[1:]]),
        "started_utc": now(),
        "git_revision": git_revision(),
        "machine": machine(),
        "versions": versions(),
        "mujoco_gl": os.environ.get("MUJOCO_GL", ""),
    }


def now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
