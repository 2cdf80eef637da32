"""Old import paths of modules that moved into subpackages, kept working.

Until towelsim 0.1 the core was one flat package (``towelsim.scene``, ``towelsim.trial``,
...). Those names still import, as the *same module objects* as their new homes
(``import towelsim.scene`` gives ``towelsim.sim.scene``), through a finder on
``sys.meta_path`` that resolves nothing else and imports nothing until asked. New code
uses the new paths; the table below is the map.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys

#: old module path -> new module path
MOVED: dict[str, str] = {
    f"towelsim.{old}": f"towelsim.{new}"
    for old, new in {
        "scene": "sim.scene",
        "towels": "sim.towels",
        "crumple": "sim.crumple",
        "layouts": "sim.layouts",
        "stability": "sim.stability",
        "sim.presets": "presets",  # a preset joins sim's physics and robot's pick settings
        "sim.known_cases": "known_cases",  # the known cases are laid out and picked
        "material_tests": "sim.material_tests",
        "robot_names": "robot.names",
        "grasp": "robot.grasp",
        "pinch": "robot.pinch",
        "capture": "robot.capture",
        "outcome": "robot.outcome",
        "sensor": "sensing.sensor",
        "outputs": "sensing.outputs",
        "video": "sensing.video",
        "stack": "runs.stack",
        "trial": "runs.trial",
        "replan": "runs.replan",
        "study": "runs.study",
        "experiment": "runs.experiment",
        "campaign": "runs.campaign",
        "executors": "runs.executors",
        "checkpoint": "runs.checkpoint",
        "piles": "runs.piles",
        "merge": "runs.merge",
        "run_info": "runs.run_info",
        "runfiles": "runs.runfiles",
        "tally": "reporting.tally",
        "stats": "reporting.stats",
        "report": "reporting.report",
        "summary": "reporting.summary",
        "figures": "reporting.figures",
        "experiments.protocols": "paper.protocols",
        "experiments.paper": "paper.tables",
    }.items()
}


class _Alias(importlib.abc.Loader):
    def __init__(self, target: str):
        self.target = target

    def create_module(self, spec):
        module = importlib.import_module(self.target)
        self._spec = module.__spec__  # the import system sets __spec__ to the alias's
        return module

    def exec_module(self, module) -> None:  # already executed under its new name
        module.__spec__ = self._spec


class _MovedFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.util.spec_from_loader(fullname, _Alias(new))


def install() -> None:
    """Put the finder on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _MovedFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _MovedFinder())
