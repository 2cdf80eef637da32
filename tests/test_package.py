"""Packaging contract: one import root, assets as package data, no import side effects."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _python(code: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, env=env, timeout=120
    )


def test_import_has_no_side_effects(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    code = (
        "import os, sys, towelsim, towelsim.sim.scene, towelsim.sensing.sensor, towelsim.planners\n"
        "assert 'MUJOCO_GL' not in os.environ, os.environ.get('MUJOCO_GL')\n"
    )
    result = _python(code, tmp_path, env)
    assert result.returncode == 0, result.stderr


def test_no_generic_top_level_modules(tmp_path):
    for name in ("planners", "envs", "experiments", "assets"):
        result = _python(f"import {name}", tmp_path)
        assert result.returncode != 0, f"'{name}' must not be importable as a top-level module"
    result = _python("import towelsim.planners, towelsim.envs, towelsim.experiments", tmp_path)
    assert result.returncode == 0, result.stderr


def test_console_script_runs(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "towelsim.cli", "--help"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0 and "scene" in result.stdout


def _pip(*args: str) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "pip", *args], capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-2000:]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """A wheel of this checkout, built without network (setuptools and wheel: test extra)."""
    # Built from a copy without *.egg-info: a stale egg-info of an editable install lists
    # files that a fresh clone's build would leave out, and so hides a missing package.
    source = tmp_path_factory.mktemp("source")
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, source / name)
    skip = shutil.ignore_patterns("*.egg-info", "__pycache__", "build", "results")
    for name in ("towelsim", "planners", "envs", "experiments", "assets"):
        shutil.copytree(ROOT / name, source / name, ignore=skip)
    out = tmp_path_factory.mktemp("wheel")
    _pip("wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(source))
    return next(out.glob("towelsim-*.whl"))


@pytest.mark.slow
def test_wheel_holds_assets_under_towelsim_only(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert top == {"towelsim"}, top
    for layout in ("basket", "table"):
        assert f"towelsim/assets/{layout}/scene.xml" in names
        assert f"towelsim/assets/{layout}/{layout}.xml" in names
    assert "towelsim/planners/convex_wrinkle.py" in names


@pytest.mark.slow
def test_wheel_holds_every_package_of_the_checkout(wheel):
    """Every folder with an ``__init__.py`` ships, so no subpackage is left out of a wheel."""
    names = set(zipfile.ZipFile(wheel).namelist())
    mapping = {"towelsim": "towelsim", "planners": "towelsim/planners", "envs": "towelsim/envs"}
    mapping |= {"experiments": "towelsim/experiments", "assets": "towelsim/assets"}
    for source, installed in mapping.items():
        for init in (ROOT / source).rglob("__init__.py"):
            relative = init.relative_to(ROOT / source).as_posix()
            assert f"{installed}/{relative}" in names, f"{source}/{relative} is not in the wheel"


@pytest.mark.slow
def test_assets_are_found_from_an_installed_wheel(wheel, tmp_path):
    target = tmp_path / "site"
    _pip("install", "--no-deps", "-q", "--target", str(target), str(wheel))
    env = dict(os.environ, PYTHONPATH=str(target))
    code = (
        "import towelsim, mujoco\n"
        "from towelsim.sim.scene import asset_path\n"
        f"assert towelsim.__file__.startswith({str(target)!r}), towelsim.__file__\n"
        "xml = asset_path('basket', 'scene.xml')\n"
        "assert xml.is_file(), xml\n"
        "mujoco.MjModel.from_xml_path(str(xml))\n"
    )
    result = _python(code, tmp_path, env)
    assert result.returncode == 0, result.stderr
    # every subcommand's module is installed (read from the files: in a checkout with an
    # editable install, its import hook would find a module the wheel left out)
    from towelsim.cli import BENCHES, COMMANDS

    for module, _ in [*COMMANDS.values(), *BENCHES.values()]:
        parts = module.split(".")
        assert (target.joinpath(*parts[:-1]) / f"{parts[-1]}.py").is_file(), module
