"""The package's layout: no import cycles, the core imports nothing from experiments/,
the old flat module paths still import as the same modules."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: source folder of each importable package (pyproject's package-dir)
PACKAGES = {"towelsim": "towelsim", "towelsim.planners": "planners", "towelsim.envs": "envs"}


def modules() -> dict[str, Path]:
    found = {}
    for base, folder in PACKAGES.items():
        for path in (ROOT / folder).rglob("*.py"):
            parts = [p for p in path.relative_to(ROOT / folder).with_suffix("").parts]
            parts = [p for p in parts if p != "__init__"]
            found[".".join([base, *parts])] = path
    return found


def imports(name: str, path: Path, known: dict) -> set[str]:
    """Every towelsim module ``path`` imports, at module level or inside a function."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([module] if module else []))
            for alias in node.names:
                sub = f"{module}.{alias.name}"
                out.add(sub if sub in known else module)
        elif isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
    return {m for m in out if m.startswith("towelsim") and m != name}


def test_no_module_imports_itself_back():
    """No cycle, lazy imports inside functions included (Tarjan's components)."""
    known = modules()
    graph = {m: {d for d in imports(m, p, known) if d in known} for m, p in known.items()}
    index, low, stack, on, cycles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    assert cycles == []


def test_the_core_imports_nothing_from_experiments():
    known = modules()
    core = {m: p for m, p in known.items() if not m.startswith(("towelsim.experiments",))}
    offenders = {
        m: sorted(d for d in imports(m, p, known) if d.startswith("towelsim.experiments"))
        for m, p in core.items()
    }
    assert {m: d for m, d in offenders.items() if d} == {}


#: the floors of the package, each importing only from floors below it (issue 40): the
#: world (``towelsim.world``) is composed above sim, robot and sensing
FORBIDDEN = {
    "towelsim.sim": (
        "towelsim.robot",
        "towelsim.sensing",
        "towelsim.world",
        "towelsim.runs",
        "towelsim.reporting",
        "towelsim.presets",
        "towelsim.known_cases",
    ),
    "towelsim.runs": ("towelsim.reporting", "towelsim.commands"),
}


@pytest.mark.parametrize("floor", sorted(FORBIDDEN))
def test_a_floor_imports_nothing_from_the_floors_above_it(floor):
    known = modules()
    offenders = {
        m: sorted(d for d in imports(m, p, known) if d.startswith(FORBIDDEN[floor]))
        for m, p in known.items()
        if m == floor or m.startswith(floor + ".")
    }
    assert {m: d for m, d in offenders.items() if d} == {}


def test_the_planners_import_no_mujoco():
    for name, path in modules().items():
        if name.startswith("towelsim.planners"):
            tree = ast.parse(path.read_text())
            names = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
            names |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
            assert not any(str(n).startswith(("mujoco", "dm_control")) for n in names), name


@pytest.mark.parametrize("old", ["towelsim.scene", "towelsim.trial", "towelsim.experiment"])
def test_an_old_flat_path_imports_the_same_module(old):
    from towelsim._moved import MOVED

    module = importlib.import_module(old)
    assert module is importlib.import_module(MOVED[old])
    assert module.__spec__.name == MOVED[old]  # the alias leaves the module's own spec


def test_every_old_path_resolves_and_the_old_robot_module_names_still_read():
    from towelsim._moved import MOVED
    from towelsim.robot import RobotConfig, robot_config
    from towelsim.robot.arm import RobotConfig as Arm

    assert RobotConfig is Arm and robot_config("table").base_pos
    for old, new in MOVED.items():
        assert (ROOT / "towelsim" / Path(*new.split(".")[1:])).with_suffix(".py").exists(), old
