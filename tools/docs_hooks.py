"""MkDocs hooks of the documentation site (``hooks:`` in ``mkdocs.yml``; developer tool).

MkDocs only serves files under ``docs_dir``, but two things the site shows live elsewhere in the
repository, each committed once:

- the gallery ``viz/`` (figures, the recorded animation, the metrics JSON), which the results
  pages show and link to: :func:`on_files` adds its files to the site under ``viz/``;
- ``CHANGELOG.md`` at the repository root: :func:`on_files` adds it as the page ``changelog.md``.

Every page's links are written relative to the page's place *in the repository* (so that they
also work when the Markdown is read on a forge or in an editor: ``../../viz/fig3_tracking.png``
from ``docs/results/paper.md``, ``docs/api.md`` from ``CHANGELOG.md``);
:func:`on_page_markdown` maps each such link onto the site. A link to anything else outside
``docs/`` is left alone, and the strict build reports it. A generated block (the content of a
gallery file, :mod:`exopin.reports.readme`) may open with its own ``#`` title: on the site its
headings are nested under the section that includes it (:func:`nest_block_headings`), so that the
page keeps one title and its table of contents its order.

The code's docstrings are Google style with reStructuredText roles (``:func:`x```) and bare
doctests (``>>>`` lines outside an ``Examples:`` section); :class:`MarkdownDocstrings`, a griffe
extension that mkdocstrings loads (``extensions:`` in ``mkdocs.yml``), turns each role into inline
code and each bare doctest into a fenced ``pycon`` block, so that the API reference shows them as
code and not as Markdown prose.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import griffe
from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File, Files

#: The repository root (the folder of ``mkdocs.yml``).
ROOT = Path(__file__).resolve().parents[1]
#: The gallery folder and the site folder its files are served under.
GALLERY = ROOT / "viz"
#: The gallery's files the site serves: figures, animations, JSON (not its Markdown fragments,
#: which the results pages include as generated blocks).
GALLERY_SUFFIXES = (".png", ".svg", ".html", ".json")
#: Pages that live outside ``docs/``: the page's name on the site → its file in the repository.
EXTERNAL_PAGES = {"changelog.md": ROOT / "CHANGELOG.md"}
#: A Markdown link or image target: ``](target)`` or ``](target "title")``.
LINK = re.compile(r"(\]\()(<[^>]*>|[^)\s]+)((?:\s+\"[^\"]*\")?\))")


def on_files(files: Files, config: Any) -> Files:
    """Add the gallery's files and the pages kept outside ``docs/`` to the site.

    Raises:
        PluginError: a page kept outside ``docs/`` (``CHANGELOG.md``) is missing.
    """
    for path in sorted(GALLERY.iterdir()):
        if path.is_file() and path.suffix in GALLERY_SUFFIXES:
            files.append(File.generated(config, f"viz/{path.name}", abs_src_path=str(path)))
    for name, path in EXTERNAL_PAGES.items():
        if not path.is_file():
            raise PluginError(
                f"{path.relative_to(ROOT)} does not exist; the docs page {name} shows it "
                "(tools/docs_hooks.py): restore it"
            )
        files.append(File.generated(config, name, content=path.read_text(encoding="utf-8")))
    return files


def _source(page_uri: str, docs: Path) -> Path:
    """Where a page lives in the repository."""
    return EXTERNAL_PAGES.get(page_uri, docs / page_uri)


def site_target(target: str, page_uri: str, docs: Path) -> str:
    """A link target written from the page's place in the repository, as the site resolves it.

    Args:
        target: the link as written (``../../viz/fig3_tracking.png#x``).
        page_uri: the page's path on the site (``results/paper.md``).
        docs: the docs folder.

    Returns:
        The target relative to the page on the site: unchanged for a URL, an anchor, an absolute
        path, or a file outside ``docs/`` and the gallery.
    """
    if re.match(r"^[a-zA-Z][\w+.-]*:", target) or target.startswith(("#", "/")):
        return target
    path, hash_, anchor = target.partition("#")
    if not path:
        return target
    resolved = Path(os.path.normpath(_source(page_uri, docs).parent / path))
    if resolved.is_relative_to(docs):
        on_site = resolved
    elif resolved.is_relative_to(GALLERY) and resolved.suffix in GALLERY_SUFFIXES:
        on_site = docs / "viz" / resolved.relative_to(GALLERY)
    else:
        return target
    relative = Path(os.path.relpath(on_site, (docs / page_uri).parent)).as_posix()
    return relative + hash_ + anchor


#: A Markdown heading (ATX): its hashes and its text.
HEADING = re.compile(r"^(#{1,6})(\s.*)$")


def nest_block_headings(markdown: str) -> str:
    """Nest the headings of each generated block one level below the heading that precedes it.

    A block's top heading gets the level after the last heading before the block (outside fenced
    code); its other headings keep their distance from the top one, at most level 6.
    """
    from exopin.reports.readme import BEGIN, END

    lines = markdown.split("\n")
    level, fenced, block = 1, False, None
    for i, line in enumerate(lines):
        if line.lstrip().startswith("```"):
            fenced = not fenced
        if fenced:
            continue
        if BEGIN.match(line):
            block = []
        elif line.strip() == END and block is not None:
            found = [(j, len(m.group(1))) for j in block if (m := HEADING.match(lines[j]))]
            if found:
                shift = level + 1 - min(n for _, n in found)
                for j, n in found:
                    lines[j] = "#" * min(6, max(1, n + shift)) + lines[j][n:]
            block = None
        elif block is not None:
            block.append(i)
        elif match := HEADING.match(line):
            level = len(match.group(1))
    return "\n".join(lines)


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    """Map the page's links onto the site; nest the headings of its generated blocks."""
    docs = Path(config["docs_dir"]).resolve()
    markdown = nest_block_headings(markdown)

    def fix(match: re.Match) -> str:
        target = match.group(2)
        bare = target[1:-1] if target.startswith("<") else target
        return match.group(1) + site_target(bare, page.file.src_uri, docs) + match.group(3)

    return LINK.sub(fix, markdown)


#: A reStructuredText role: ``:func:`name```, ``:class:`~a.b.C```, ``:meth:`text <a.b>```.
ROLE = re.compile(r":(?:py:)?[a-z]+:`(~?)([^`<]*?)\s*(?:<([^`>]*)>)?`")


def _role(match: re.Match) -> str:
    tilde, text, target = match.groups()
    shown = text or target or ""
    if tilde:
        shown = shown.rsplit(".", 1)[-1]
    return f"`{shown}`"


def markdown_docstring(text: str) -> str:
    """A docstring with its reStructuredText roles as inline code and its bare doctests fenced.

    A bare doctest is a run of lines from one starting with ``>>>`` at the docstring's own
    indentation to the next blank line (an indented one belongs to a section, such as
    ``Examples:``, which mkdocstrings formats itself). ``tests/test_docs.py`` shows both.
    """
    out, fenced, doctest = [], False, False
    for line in ROLE.sub(_role, text).split("\n"):
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif not fenced and not doctest and line.startswith(">>>"):
            out.append("```pycon")
            doctest = True
        elif doctest and not line.strip():
            out.append("```")
            doctest = False
        out.append(line)
    if doctest:
        out.append("```")
    return "\n".join(out)


class MarkdownDocstrings(griffe.Extension):
    """The griffe extension of :func:`markdown_docstring` (``extensions:`` in ``mkdocs.yml``)."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        """Rewrite the object's docstring as it is loaded."""
        if obj.docstring is not None:
            obj.docstring.value = markdown_docstring(obj.docstring.value)
