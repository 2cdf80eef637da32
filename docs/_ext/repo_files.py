"""A MkDocs hook: the repository's files that the pages link to go into the site too.

The pages link to the repository's files where they lie beside ``docs/``
(``../BENCHMARKS.md``, ``../experiments/results/...``), so that the links work when the
pages are read on GitHub. MkDocs knows only the files under ``docs/``: this hook adds each
file outside it that a page links to, and that exists, to the site under ``repo/``, copied
as it is (Markdown too: not rendered as a page), so that those links and pictures work in
the built site as well. A link to a file that does not exist is left to MkDocs, which
reports it (and fails the build under ``--strict``). Used by ``mkdocs.yml`` (``hooks``); it
is no part of the package.
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path

from mkdocs.config.defaults import MkDocsConfig
from mkdocs.structure.files import File, Files, InclusionLevel

# the target of a Markdown link or image: [text](target "title")
LINK = re.compile(r"\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")


class RepoFile(File):
    """A repository file outside ``docs/``, copied into the site as it is."""

    def is_documentation_page(self) -> bool:
        return False

    def is_static_page(self) -> bool:
        return False


def on_files(files: Files, config: MkDocsConfig) -> Files:
    docs = Path(config.docs_dir).resolve()
    root = Path(config.config_file_path).resolve().parent
    for page in [file for file in files if file.is_documentation_page()]:
        text = Path(page.abs_src_path).read_text(encoding="utf-8")
        for target in LINK.findall(text):
            path = target.split("#", 1)[0].split("?", 1)[0]
            if not path or ":" in path or path.startswith("/"):
                continue  # an anchor on the page, a URL, or an absolute path
            src_uri = posixpath.normpath(posixpath.join(posixpath.dirname(page.src_uri), path))
            if not src_uri.startswith("../") or files.get_file_from_path(src_uri):
                continue  # a file under docs/, or one already added
            abs_path = (docs / src_uri).resolve()
            if not abs_path.is_file() or root not in abs_path.parents:
                continue  # missing (MkDocs reports it), a folder, or outside the repository
            dest_uri = "repo/" + abs_path.relative_to(root).as_posix()
            files.append(
                RepoFile(
                    src_uri,
                    str(docs),
                    config.site_dir,
                    config.use_directory_urls,
                    dest_uri=dest_uri,
                    inclusion=InclusionLevel.INCLUDED,
                )
            )
    return files
