"""MkDocs hook (mkdocs.yml: ``hooks``): links from a page to a repository file outside docs/.

A page links such a file by its relative path, e.g. ``../../examples/rl/learning_curve.png``
from docs/guides/, which is right where the Markdown is read in the repository. MkDocs sees
only docs/, so on the site that link would be broken (and ``--strict`` fails on it): this
hook adds each such file to the site under ``_repo/`` (a Markdown file becomes a page there,
outside the nav) and points the link at it. A link to a file that does not exist is left as
written, for MkDocs to report.
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path

from mkdocs.structure.files import File, InclusionLevel

ROOT = Path(__file__).resolve().parent.parent
PREFIX = "_repo"
# [text](target) and ![alt](target); the target ends at a space (a title), "#" or ")".
LINK = re.compile(r"(?P<head>\]\()(?P<target>[^)\s#]+)(?P<tail>[^)]*\))")


def _outside(docs: Path, src_uri: str, target: str) -> Path | None:
    """The repository file outside docs/ that ``target`` names from page ``src_uri``."""
    if "://" in target or target.startswith(("/", "mailto:")):
        return None
    path = ((docs / src_uri).parent / target).resolve()
    if path.is_relative_to(docs) or not path.is_relative_to(ROOT) or not path.is_file():
        return None
    return path


def _uri(path: Path) -> str:
    return f"{PREFIX}/{path.relative_to(ROOT).as_posix()}"


def on_files(files, config, **kwargs):
    # Before the pages are made, so that a linked Markdown file becomes a page of its own.
    docs = Path(config.docs_dir).resolve()
    for page in list(files.documentation_pages()):
        if page.src_uri.startswith(PREFIX + "/"):
            continue
        for match in LINK.finditer(page.content_string):
            path = _outside(docs, page.src_uri, match["target"])
            if path is not None and files.get_file_from_path(_uri(path)) is None:
                # Not in the nav, and said so: a strict build would warn of the page otherwise.
                added = File.generated(
                    config, _uri(path), abs_src_path=str(path), inclusion=InclusionLevel.NOT_IN_NAV
                )
                files.append(added)
    return files


def on_page_markdown(markdown, page, config, files, **kwargs):
    docs = Path(config.docs_dir).resolve()

    def point(match: re.Match) -> str:
        path = _outside(docs, page.file.src_uri, match["target"])
        if path is None:
            return match[0]
        link = posixpath.relpath(_uri(path), posixpath.dirname(page.file.src_uri) or ".")
        return match["head"] + link + match["tail"]

    return LINK.sub(point, markdown)


TABLE_CELL = re.compile(r"<td[^>]*>.*?</td>", re.S)
# The docstrings' Sphinx roles, :class:`Name` or :func:`~mjsat.x.name`, as Markdown renders
# them: the role's text before a code span.
ROLE = re.compile(
    r":(?:py:)?(?:attr|class|const|data|exc|func|meth|mod|obj):<code>(~?)([^<]*)</code>"
)


def _role(match: re.Match) -> str:
    name = match[2].rsplit(".", 1)[-1] if match[1] else match[2]  # "~" shows the last part
    return f"<code>{name}</code>"


def on_page_content(html, page, config, files, **kwargs):
    # GitHub's tables need a pipe inside a code span written as "\|" (the README's command
    # table, shown here through pymdownx.snippets); Python-Markdown keeps the backslash there.
    html = TABLE_CELL.sub(lambda cell: cell[0].replace("\\|", "|"), html)
    return ROLE.sub(_role, html)
