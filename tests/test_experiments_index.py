"""The index of the experiments (``experiments/README.md``) lists every module of
``experiments/bench``, ``rl`` and ``studies``, and every module it names exists. Each of them
imports, and nothing is simulated. ``docs/experiments.md`` is the index with its links
rebased for ``docs/``.

``python tests/test_experiments_index.py --write`` rewrites ``docs/experiments.md`` from the
index.
"""

from __future__ import annotations

import importlib
import posixpath
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ROOT / "experiments"
INDEX = EXPERIMENTS / "README.md"
DOCS_PAGE = ROOT / "docs" / "experiments.md"
#: the folders of experiments/, each a subpackage of towelsim.experiments
FOLDERS = ("bench", "rl", "studies")

# [text](target) and ![alt](target), with an optional "title" (as tests/test_docs.py reads them)
LINK = re.compile(r"\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
# a module named in the index: by its file (bench/bench_pick.py) or its path (python -m ...)
FILE = re.compile(r"(?<![\w/.])(bench|rl|studies)/(\w+)\.py\b")
DOTTED = re.compile(r"\btowelsim\.experiments\.(bench|rl|studies)\.(\w+)\b")

DOCS_HEADER = (
    "<!-- A copy of experiments/README.md with its links rebased, written by "
    "`python tests/test_experiments_index.py --write`: edit experiments/README.md. -->\n\n"
)


def module_files() -> dict[str, Path]:
    """``towelsim.experiments.FOLDER.NAME`` -> its file, for every module of the folders."""
    return {
        f"towelsim.experiments.{folder}.{path.stem}": path
        for folder in FOLDERS
        for path in sorted((EXPERIMENTS / folder).glob("*.py"))
        if path.name != "__init__.py"
    }


def _rows(text: str, heading: str) -> list[list[str]]:
    """The body rows of the first table under ``## heading``, as lists of cells."""
    section = text.split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("|")]
    return [[cell.strip() for cell in row.strip("|").split(" | ")] for row in rows[2:]]


def _named(text: str) -> set[tuple[str, str]]:
    return {m.groups() for m in FILE.finditer(text)} | {m.groups() for m in DOTTED.finditer(text)}


def docs_page(index: str) -> str:
    """The index as ``docs/experiments.md``: each relative link rebased from
    ``experiments/`` to ``docs/`` (a link into ``docs/`` becomes one within it)."""

    def rebase(match: re.Match) -> str:
        target = match.group(1)
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith(("#", "/")):
            return match.group(0)  # a URL or an anchor on the page
        path, hash_, anchor = target.partition("#")
        path = posixpath.normpath(posixpath.join("experiments", path))
        path = path[len("docs/") :] if path.startswith("docs/") else "../" + path
        return match.group(0).replace(target, path + hash_ + anchor, 1)

    return DOCS_HEADER + LINK.sub(rebase, index)


def test_no_script_lies_beside_the_folders():
    """A new script goes into bench/, rl/ or studies/ (and into the index)."""
    stray = [p.name for p in EXPERIMENTS.glob("*.py") if p.name != "__init__.py"]
    assert stray == [], f"experiments/ holds scripts outside {FOLDERS}: {stray}"


def test_every_folder_is_a_package_that_pyproject_ships():
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    for folder in FOLDERS:
        assert (EXPERIMENTS / folder / "__init__.py").is_file(), folder
        assert f'"towelsim.experiments.{folder}"' in pyproject, f"{folder} not in packages"


@pytest.mark.parametrize("module", sorted(module_files()))
def test_every_module_imports(module):
    importlib.import_module(module)


def test_every_module_file_is_in_the_index():
    index = INDEX.read_text(encoding="utf-8")
    missing = [
        f"{path.parent.name}/{path.name}"
        for path in module_files().values()
        if f"]({path.parent.name}/{path.name})" not in index
    ]
    assert not missing, f"experiments/README.md does not list: {missing}"


def test_every_module_the_index_names_exists():
    index = INDEX.read_text(encoding="utf-8")
    rows = _rows(index, "Studies")
    removed = {cells[0] for cells in rows if cells[-1].lower().startswith("removed")}
    named = _named(index) - set().union(*(_named(cell) for cell in removed))
    missing = sorted(f"{f}/{n}.py" for f, n in named if not (EXPERIMENTS / f / f"{n}.py").is_file())
    assert not missing, f"experiments/README.md names missing modules: {missing}"


def test_each_study_has_its_question_command_answer_and_status():
    rows = _rows(INDEX.read_text(encoding="utf-8"), "Studies")
    listed = {n for cells in rows for f, n in _named(cells[0]) if f == "studies"}
    on_disk = {p.stem for p in module_files().values() if p.parent.name == "studies"}
    assert on_disk <= listed, f"studies missing from the Studies table: {on_disk - listed}"
    for cells in rows:
        assert len(cells) == 5 and all(cells), cells
        assert "results/" in cells[3] or "docs/" in cells[3] or ".md" in cells[3], cells[0]
        assert re.match(r"(yes|no|removed)\b", cells[4]), cells


def test_every_towelsim_bench_name_is_a_listed_bench_module():
    from towelsim.cli import BENCHES

    index = INDEX.read_text(encoding="utf-8")
    for name, (module, _) in BENCHES.items():
        assert module in module_files(), module
        assert module.startswith("towelsim.experiments.bench."), module
        assert f"`towelsim bench {name}`" in index, name


def test_the_docs_page_is_the_index():
    expected = docs_page(INDEX.read_text(encoding="utf-8"))
    assert DOCS_PAGE.read_text(encoding="utf-8") == expected, (
        "docs/experiments.md differs from experiments/README.md: "
        "run `python tests/test_experiments_index.py --write`"
    )


if __name__ == "__main__":
    if sys.argv[1:] == ["--write"]:
        DOCS_PAGE.write_text(docs_page(INDEX.read_text(encoding="utf-8")), encoding="utf-8")
        print(f"wrote {DOCS_PAGE.relative_to(ROOT)}")
    else:
        raise SystemExit(__doc__)
