"""The documentation site: it builds strictly, every page is in the nav, every citation resolves.

The site is MkDocs + mkdocstrings (``mkdocs.yml``; the ``docs`` extra, which the ``test`` extra
includes). A citation of the docs in the code, comments, configs or URDFs is written
``docs/<page>.md`` or ``docs/<page>.md#<anchor>``; each must name a page that exists and, with an
anchor, a heading of that page. No file may cite a document the repository does not contain.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import markdown
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

#: Citations of documents the repository does not contain (written split, so that this file does
#: not cite them itself).
FORBIDDEN = ("METHOD" + ".md", "METHOD" + " §", "../" + "shared")
#: A citation of a docs page: ``docs/<path>.md``, optionally with ``#anchor``.
CITATION = re.compile(r"(?<![\w./-])docs/((?:[\w-]+/)*[\w.-]+\.md)(?:#([\w-]+))?")
#: Tracked files that are data, not text that cites: the mutation runs' JSON.
NOT_CITING = ("docs/mutation/",)
#: The Markdown extensions of mkdocs.yml, for the heading anchors MkDocs gives a page.
EXTENSIONS = ("toc", "tables", "fenced_code", "admonition", "attr_list")


def _hooks():
    """The site's hooks module (tools/docs_hooks.py), imported from its file."""
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "tools" / "docs_hooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _repository_files() -> list[Path]:
    """The repository's files: tracked and new (not ignored), or, outside git, every file but
    the generated and hidden ones."""
    try:
        done = subprocess.run(
            ["git", "-C", str(ROOT), "ls-files", "--cached", "--others", "--exclude-standard"],
            capture_output=True, text=True, timeout=60, check=True,
        )  # fmt: skip
        names = done.stdout.splitlines()
    except (OSError, subprocess.CalledProcessError):
        skip = {".git", "site", "results", "build", "dist", ".venv", "__pycache__"}
        names = [
            p.relative_to(ROOT).as_posix()
            for p in ROOT.rglob("*")
            if p.is_file() and not skip.intersection(p.relative_to(ROOT).parts)
        ]
    return [ROOT / n for n in sorted(set(names)) if (ROOT / n).is_file()]


def _text(path: Path) -> str | None:
    """A file's text, or None for a binary file."""
    data = path.read_bytes()
    if b"\0" in data[:8192]:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def _anchors(page: Path) -> set[str]:
    """The heading anchors MkDocs gives a page (Python-Markdown's toc, as in mkdocs.yml)."""
    md = markdown.Markdown(extensions=list(EXTENSIONS))
    md.convert(page.read_text(encoding="utf-8"))
    out: set[str] = set()
    stack = list(md.toc_tokens)
    while stack:
        token = stack.pop()
        out.add(token["id"])
        stack.extend(token["children"])
    return out


def _nav_pages(nav) -> list[str]:
    """Every page of a MkDocs nav (nested lists of ``{title: page}``)."""
    out = []
    for entry in nav:
        items = entry.values() if isinstance(entry, dict) else [entry]
        for item in items:
            if isinstance(item, list):
                out += _nav_pages(item)
            elif isinstance(item, str) and not re.match(r"^[a-z]+://", item):
                out.append(item)
    return out


def _config() -> dict:
    class Loader(yaml.SafeLoader):
        pass

    # mkdocs.yml may use MkDocs' !ENV and !relative tags; none of them matters here
    Loader.add_multi_constructor("!", lambda loader, suffix, node: None)
    return yaml.load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"), Loader=Loader)


def test_the_site_builds_strictly(tmp_path):
    """``mkdocs build --strict``: every warning (a broken link or anchor, a page not in the nav, a
    docstring mkdocstrings cannot read) fails. Fails, not skips, when MkDocs is missing: the
    ``test`` extra brings it."""
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert result.returncode == 0, (
        "mkdocs build --strict failed (pip install -e '.[docs]' if MkDocs is missing):\n"
        + result.stderr[-4000:]
    )
    site = tmp_path / "site"
    for page in ("index.html", "results/paper.html", "api.html", "changelog.html"):
        assert (site / page).is_file(), f"the site has no {page}"
    assert (site / "viz" / "fig3_tracking.png").is_file()  # the gallery, served by the hook
    import exopin

    api = (site / "api.html").read_text(encoding="utf-8")
    undocumented = [
        name
        for name in exopin.__all__
        if name != "__version__"
        and f'id="exopin.{name}"' not in api
        and f'id="exopin.errors.{name}"' not in api
    ]
    assert undocumented == [], "public names the API reference does not document"
    assert ":func:`" not in api and ":class:`" not in api  # roles shown as code


def test_no_file_cites_a_document_the_repository_does_not_contain():
    found = []
    for path in _repository_files():
        name = path.relative_to(ROOT).as_posix()
        if name.startswith(NOT_CITING) or path == Path(__file__).resolve():
            continue
        text = _text(path)
        if text is None:
            continue
        for number, line in enumerate(text.splitlines(), 1):
            found += [f"{name}:{number}: {bad}" for bad in FORBIDDEN if bad in line]
    assert found == [], "citations of documents not in the repository:\n" + "\n".join(found)


def test_every_cited_docs_page_and_anchor_exists():
    """Every ``docs/<page>.md[#anchor]`` written in a file of the repository names a page of
    docs/ and, with an anchor, one of its headings."""
    anchors: dict[Path, set[str]] = {}
    bad, cited = [], 0
    for path in _repository_files():
        name = path.relative_to(ROOT).as_posix()
        if name.startswith(NOT_CITING) or path == Path(__file__).resolve():  # its examples
            continue
        text = _text(path)
        if text is None:
            continue
        for number, line in enumerate(text.splitlines(), 1):
            for match in CITATION.finditer(line):
                page, anchor = DOCS / match.group(1), match.group(2)
                cited += 1
                if not page.is_file():
                    bad.append(f"{name}:{number}: {match.group()} (no such page)")
                    continue
                if anchor is None:
                    continue
                if page not in anchors:
                    anchors[page] = _anchors(page)
                if anchor not in anchors[page]:
                    bad.append(
                        f"{name}:{number}: {match.group()} (no such heading; the page has "
                        f"{', '.join(sorted(anchors[page]))})"
                    )
    assert cited > 0, "no file cites the docs: is the pattern right?"
    assert bad == [], "citations of the docs that do not resolve:\n" + "\n".join(bad)


def test_the_citation_check_finds_a_missing_page_and_a_missing_anchor(tmp_path):
    """The pattern and the anchors are those of MkDocs: a real heading resolves, others do not."""
    page = tmp_path / "p.md"
    page.write_text("# Title\n\n## Theorem 2: the corrected conditions\n\n## A (b), c\n")
    assert _anchors(page) == {"title", "theorem-2-the-corrected-conditions", "a-b-c"}
    found = [m.groups() for m in CITATION.finditer("see docs/method/x.md#a-b and `docs/index.md`.")]
    assert found == [("method/x.md", "a-b"), ("index.md", None)]
    assert CITATION.search("mydocs/x.md") is None  # part of another path


def test_the_readme_has_at_most_200_lines():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 200, f"README.md has {len(lines)} lines; move detail into docs/"


def test_every_page_of_docs_is_in_the_nav_and_every_nav_entry_exists():
    config = _config()
    assert config["docs_dir"] == "docs" and config["strict"] is True
    nav = _nav_pages(config["nav"])
    external = set(_hooks().EXTERNAL_PAGES)  # pages the hook adds from outside docs/
    pages = {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md")}
    assert sorted(pages - set(nav)) == [], "pages of docs/ not in the nav of mkdocs.yml"
    missing = [entry for entry in nav if entry not in pages and entry not in external]
    assert missing == [], "nav entries with no page"
    assert len(nav) == len(set(nav)), "a page is in the nav twice"


def test_the_hook_maps_repository_links_onto_the_site():
    hooks = _hooks()
    docs = DOCS.resolve()
    assert hooks.site_target("../../viz/fig3_tracking.png", "results/paper.md", docs) == (
        "../viz/fig3_tracking.png"
    )
    assert hooks.site_target("robustness.md#x", "results/paper.md", docs) == "robustness.md#x"
    assert hooks.site_target("docs/guides/visualise.md#ssh", "changelog.md", docs) == (
        "guides/visualise.md#ssh"  # CHANGELOG.md links from the repository root
    )
    for kept in ("https://example.org/a.md", "#anchor", "../../src/exopin/api.py"):
        assert hooks.site_target(kept, "results/paper.md", docs) == kept
    assert hooks.site_target("../../viz/paper_natural.md", "results/paper.md", docs) == (
        "../../viz/paper_natural.md"  # a fragment, not served: strict mode reports the link
    )


def test_the_hook_nests_a_generated_blocks_headings_under_its_section():
    hooks = _hooks()
    page = (
        "# Page\n\n## Section\n\n<!-- generated: ../../viz/x.md -->\n\n# Title\n\n## Sub\n\n"
        "<!-- end generated -->\n\n```\n# not a heading\n```\n"
    )
    out = hooks.nest_block_headings(page)
    assert "\n### Title\n" in out and "\n#### Sub\n" in out
    assert out.startswith("# Page\n\n## Section\n") and "\n# not a heading\n" in out


def test_docstrings_show_their_roles_and_bare_doctests_as_code():
    hooks = _hooks()
    text = (
        "See :func:`~exopin.api.simulate` and :class:`exopin.Scenario`, :mod:`text <a.b>`.\n\n"
        ">>> 1 + 1\n2\n\nArgs:\n    x: :data:`X`.\n\nExamples:\n    >>> x\n"
    )
    assert hooks.markdown_docstring(text) == (
        "See `simulate` and `exopin.Scenario`, `text`.\n\n```pycon\n>>> 1 + 1\n2\n```\n\n"
        "Args:\n    x: `X`.\n\nExamples:\n    >>> x\n"  # a section's doctest is left alone
    )
