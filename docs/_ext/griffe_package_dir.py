"""Griffe extensions for the API pages: ``package-dir`` subpackages, and Sphinx roles.

towelsim ships ``planners/`` as ``towelsim.planners`` and ``envs/`` as ``towelsim.envs``
(``[tool.setuptools] package-dir`` in ``pyproject.toml``). Griffe, which reads the source
for mkdocstrings, finds ``towelsim`` in ``towelsim/`` and scans only that folder, so those
subpackages would be missing from the API reference. When the ``towelsim`` package is
loaded, this extension loads every mapped folder that lies elsewhere as the subpackage
pyproject names.

The docstrings name other objects with Sphinx roles (``:class:`~towelsim.envs.TowelPickEnv```,
``:func:`build```), which Markdown would show as they are written; :class:`SphinxRoles`
shows each as the name in code (the last part of it after a ``~``, as Sphinx does).

Used by ``mkdocs.yml`` (``plugins: mkdocstrings: ... extensions``); no part of the package.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import griffe

# :class:`Name`, :func:`~pkg.mod.name`, ...
ROLE = re.compile(r":(?:py:)?(?:class|func|meth|attr|data|mod|obj|exc|const):`(~?)([^`]+)`")

ROOT = Path(__file__).resolve().parents[2]


def package_dir(pyproject: Path = ROOT / "pyproject.toml") -> dict[str, str]:
    """``[tool.setuptools] package-dir`` of ``pyproject.toml``: package name → folder."""
    text = pyproject.read_text(encoding="utf-8")
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10: the one-line inline table, read by pattern
        line = re.search(r"^package-dir\s*=\s*\{(.*)\}\s*$", text, re.MULTILINE)
        pairs = re.findall(r'"([^"]+)"\s*=\s*"([^"]+)"', line.group(1) if line else "")
        return dict(pairs)
    return tomllib.loads(text)["tool"]["setuptools"]["package-dir"]


class PackageDir(griffe.Extension):
    """Load the folders that ``package-dir`` maps into a package as its subpackages."""

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs: Any) -> None:
        for name, folder in sorted(package_dir().items()):
            parent, _, child = name.rpartition(".")
            init = ROOT / folder / "__init__.py"
            if parent != pkg.path or child in pkg.members or not init.is_file():
                continue  # another package, already found in the parent's folder, or no package
            module = loader._load_module(child, init, submodules=True, parent=pkg)
            pkg.set_member(child, module)


def _role_as_code(match: re.Match[str]) -> str:
    tilde, target = match.groups()
    return f"`{target.rsplit('.', 1)[-1] if tilde else target}`"


class SphinxRoles(griffe.Extension):
    """Show the docstrings' Sphinx cross-reference roles as code."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = ROLE.sub(_role_as_code, obj.docstring.value)
