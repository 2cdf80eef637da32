"""The README stays short and its links work; every page of the documentation's nav exists.

Plain file reads, no MkDocs and no network: ``mkdocs build --strict`` (CI) checks the pages'
own links and the API reference.
"""

from __future__ import annotations

import re
import unicodedata
from pathlib import Path
from urllib.parse import unquote

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"

# [text](target) and ![alt](target), with an optional "title"
LINK = re.compile(r"\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
# a nav entry of mkdocs.yml: "  - Title: page.md" or "  - page.md"
NAV_PAGE = re.compile(r"^\s*-\s+(?:[^:\n]+:\s+)?([\w./-]+\.md)\s*$")


def _relative_links(text: str) -> list[str]:
    """The relative link targets of a Markdown text, without their anchors."""
    targets = []
    for target in LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith(("#", "/")):
            continue  # a URL, a mail address, an anchor on the page, an absolute path
        targets.append(unquote(target.split("#", 1)[0].split("?", 1)[0]))
    return targets


def _anchors(page: Path) -> set[str]:
    """The heading anchors of a Markdown page, as Python-Markdown's toc (and GitHub) make them."""
    anchors = set()
    in_fence = False
    for line in page.read_text(encoding="utf-8").splitlines():
        in_fence ^= line.startswith("```")
        if in_fence or not (match := re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)):
            continue
        text = unicodedata.normalize("NFKD", match.group(1).replace("`", ""))
        text = re.sub(r"[^\w\s-]", "", text.encode("ascii", "ignore").decode()).strip().lower()
        anchors.add(re.sub(r"[-\s]+", "-", text))
    return anchors


def _nav_pages() -> list[str]:
    lines = (ROOT / "mkdocs.yml").read_text(encoding="utf-8").splitlines()
    start = lines.index("nav:")
    pages = []
    for line in lines[start + 1 :]:
        if line and not line[0].isspace():
            break  # the next top-level key
        if match := NAV_PAGE.match(line):
            pages.append(match.group(1))
    return pages


def test_readme_is_short():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 250, f"README.md has {len(lines)} lines; move details into docs/"


def test_readme_keeps_the_two_commands():
    text = README.read_text(encoding="utf-8")
    main = (
        "./scripts/setup.sh && MUJOCO_GL=egl .venv/bin/towelsim reproduce --table all "
        "--quick --out out/reproduce"
    )
    tests = "./scripts/setup.sh --test && MUJOCO_GL=egl .venv/bin/pytest"
    assert f"```bash\n{main}\n```" in text
    assert f"```bash\n{tests}\n```" in text


def test_readme_relative_links_exist():
    links = _relative_links(README.read_text(encoding="utf-8"))
    assert any(link.startswith("docs/") for link in links)
    missing = [link for link in links if not (ROOT / link).exists()]
    assert not missing, f"README.md links to missing files: {missing}"


def test_readme_anchors_into_docs_exist():
    """``docs/page.md#anchor`` links of the README name headings the page has."""
    text = README.read_text(encoding="utf-8")
    broken = []
    for target in LINK.findall(text):
        page, _, anchor = target.partition("#")
        if page.endswith(".md") and anchor and (ROOT / page).is_file():
            if anchor not in _anchors(ROOT / page):
                broken.append(target)
    assert not broken, f"README.md links to missing headings: {broken}"


def test_every_nav_page_exists():
    pages = _nav_pages()
    assert "index.md" in pages and "api.md" in pages, pages
    missing = [page for page in pages if not (ROOT / "docs" / page).is_file()]
    assert not missing, f"mkdocs.yml's nav names missing pages: {missing}"


def test_every_page_is_in_the_nav():
    pages = set(_nav_pages())
    on_disk = {path.name for path in (ROOT / "docs").glob("*.md")}
    assert on_disk <= pages, f"pages missing from mkdocs.yml's nav: {sorted(on_disk - pages)}"


def test_docs_relative_links_exist():
    """The pages' links to files, docs/ and beside it, as GitHub resolves them."""
    missing = []
    for page in sorted((ROOT / "docs").glob("*.md")):
        for link in _relative_links(page.read_text(encoding="utf-8")):
            if not (page.parent / link).exists():
                missing.append(f"{page.name}: {link}")
    assert not missing, f"docs pages link to missing files: {missing}"


def test_why_mujoco_is_pinned_heading_stays():
    text = (ROOT / "docs" / "dependencies.md").read_text(encoding="utf-8")
    assert "\n## Why MuJoCo is pinned\n" in text
