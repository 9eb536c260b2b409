"""Results generated, never typed: the generated blocks of the README and the docs, and provenance.

**Generated blocks.** A block of a Markdown document (``README.md``, a page of ``docs/``) between
the lines

.. code-block:: markdown

    <!-- generated: ../../viz/paper_natural.md -->
    ...
    <!-- end generated -->

holds the content of the named file (a path relative to the Markdown file's folder), written by a
script; :func:`sync` replaces every block's content with its file's, :func:`check` fails when they
differ. The markers may be indented (a table inside a list item): the content then gets the
opening marker's indentation, and a blank line separates it from each marker. Any file may be
included. :data:`DOCUMENTS` lists the documents and the gallery files each must include;
:func:`documents` adds every other page of ``docs/`` that has a block, and :func:`sync_all` and
:func:`check_all` (what ``python scripts/sync_readme.py`` and its ``--check`` run, :func:`main`)
go over all of them.

**Provenance.** A committed result of a long study (the robustness study, the safety report, the
robot family, the gallery) records the commit and the hash of exopin's source it was produced with
(:func:`provenance`, the hash of :func:`exopin.studies.montecarlo.source_digest`): the JSON outputs
in a ``"provenance"`` entry, the gallery's files in its manifest ``provenance.json``
(:func:`record_provenance`). :func:`stale` lists the committed results whose source differs from the
current one: a warning, not a failure (a study takes minutes; the message says how to regenerate).
The deterministic paper reproduction needs no hash: CI regenerates it and compares
(:func:`compare_outputs`).

**Tables of the longer studies**: :func:`robustness_table` and :func:`robustness_verdicts` (from
``summary.json``) and :data:`SAFETY_TABLES` (from the safety report's JSON: :func:`effort_table`,
:func:`resist_table`, :func:`start_table`, :func:`realism_table`, :func:`energy_table`), written
into the gallery by ``scripts/make_gallery.py --tables-only``. The impedance design's tables are
written by ``scripts/design_impedance.py --gallery`` and ``scripts/impedance_experiment.py
--gallery``, the paper reproduction's by ``scripts/reproduce_paper.py --gallery``.
"""

from __future__ import annotations

import difflib
import fnmatch
import json
import math
import os
import re
import shlex
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from exopin.errors import ExopinError

#: The opening marker of a generated block; ``path`` is relative to the Markdown file's folder.
BEGIN = re.compile(r"^(?P<indent>[ \t]*)<!-- generated: (?P<path>[^\s>]+) -->[ \t]*$")
#: The closing marker of a generated block.
END = "<!-- end generated -->"
#: The documents with generated blocks, as paths from the repository root, each with the gallery
#: files (also from the root) it must include; another page of ``docs/`` that has a block is
#: synchronised and checked too (:func:`documents`). The README keeps no result table: it links to
#: the results pages.
DOCUMENTS: dict[str, tuple[str, ...]] = {
    "README.md": (),
    "docs/results/paper.md": (
        "viz/paper_natural.md",
        "viz/paper_second.md",
        "viz/table2.md",
        "viz/paper_verdicts.md",
        "viz/kernel_spread.md",
    ),
    "docs/results/robustness.md": (
        "viz/robustness_natural.md",
        "viz/robustness_second.md",
        "viz/robustness_verdicts.md",
    ),
    "docs/results/impedance.md": (
        "viz/impedance_corrected.md",
        "viz/impedance_paper.md",
        "viz/impedance_benchmark.md",
        "viz/impedance_experiment.md",
        "viz/impedance_compliance.md",
    ),
    "docs/results/safety.md": (
        "viz/safety_resist.md",
        "viz/safety_start.md",
        "viz/safety_realism.md",
        "viz/safety_energy.md",
        "viz/safety_effort.md",
    ),
    "docs/results/pareto.md": (
        "viz/pareto_verdicts.md",
        "viz/pareto_hypervolume.md",
        "viz/pareto_drive.md",
        "viz/pareto_budget.md",
    ),
    "docs/results/performance.md": ("viz/performance.md",),
    "docs/results/family.md": ("viz/family.md",),
}
#: The gallery's manifest of where each of its files came from (:func:`record_provenance`).
MANIFEST = "provenance.json"
#: How to regenerate a gallery file, by file-name pattern (the first match applies).
REGENERATE = (
    ("paper_*", "python scripts/reproduce_paper.py --out results/paper --gallery viz"),
    ("table2.md", "python scripts/reproduce_paper.py --out results/paper --gallery viz"),
    (
        "kernel_spread.md",
        "python scripts/reproduce_paper.py --kernel-spread Sandybridge,Nehalem,Prescott "
        "--gallery viz",
    ),
    ("family.*", "python scripts/robot_family.py --out viz"),
    (
        "robustness_*.md",
        "python scripts/robustness.py --samples 100 --workers 2 --out results/robustness && "
        "python scripts/make_gallery.py --tables-only",
    ),
    (
        "safety_*.md",
        "python scripts/safety_report.py --json results/safety.json && "
        "python scripts/make_gallery.py --tables-only",
    ),
    (
        "pareto_*",
        "python scripts/tune.py --pareto --workers 2 --gallery viz --configs-dir configs/pareto",
    ),
    ("impedance_corrected.md", "python scripts/design_impedance.py --gallery viz"),
    (
        "impedance_paper.md",
        "python scripts/design_impedance.py --conditions paper --out results/impedance_paper.npz "
        "--gallery viz",
    ),
    ("impedance_benchmark.md", "python scripts/design_impedance.py --benchmark --gallery viz"),
    ("performance.md", "python scripts/benchmark.py --json results/benchmark.json --gallery viz"),
    (
        "impedance_experiment.md",
        "python scripts/impedance_experiment.py --seed 0 --samples 2000 --gallery viz",
    ),
    ("*", "python scripts/make_gallery.py"),
)
#: Repository root (the folder of ``pyproject.toml`` in a source checkout).
ROOT = Path(__file__).resolve().parents[3]


class ReadmeError(ExopinError, ValueError):
    """A generated block that is malformed, names a missing file, or differs from its file."""


@dataclass(frozen=True)
class Block:
    """One generated block of a Markdown file.

    Attributes:
        path: the included file, as written in the marker.
        indent: the opening marker's indentation, given to every non-empty content line.
        begin: the 0-based line index of the opening marker.
        end: the 0-based line index of the closing marker.
    """

    path: str
    indent: str
    begin: int
    end: int


def parse_blocks(text: str, name: str = "README.md") -> list[Block]:
    """The generated blocks of a Markdown text, in order.

    Args:
        text: the Markdown text.
        name: the file's name, for the messages.

    Raises:
        ReadmeError: an opening marker without its closing one (or inside another block), or a
            closing marker without an opening one.
    """
    blocks = []
    open_: tuple[str, str, int] | None = None
    for i, line in enumerate(text.splitlines()):
        match = BEGIN.match(line)
        if match:
            if open_ is not None:
                raise ReadmeError(
                    f"{name}:{i + 1}: a generated block opens inside the block of {open_[0]} "
                    f"(line {open_[2] + 1}); close that one first with {END!r}"
                )
            open_ = (match["path"], match["indent"], i)
        elif line.strip() == END:
            if open_ is None:
                raise ReadmeError(
                    f"{name}:{i + 1}: {END!r} without an opening '<!-- generated: FILE -->'"
                )
            blocks.append(Block(open_[0], open_[1], open_[2], i))
            open_ = None
        elif line.lstrip().startswith(("<!-- generated", "<!-- end generated")):
            raise ReadmeError(
                f"{name}:{i + 1}: malformed marker {line.strip()!r}; write "
                f"'<!-- generated: FILE -->' or {END!r} alone on the line"
            )
    if open_ is not None:
        raise ReadmeError(
            f"{name}:{open_[2] + 1}: the generated block of {open_[0]} has no closing {END!r}"
        )
    return blocks


def _content(block: Block, root: Path, name: str) -> list[str]:
    """The lines a block must hold: its file's lines, indented like the opening marker."""
    path = (root / block.path).resolve()
    if not path.is_file():
        raise ReadmeError(
            f"{name}:{block.begin + 1}: the generated block names {block.path}, which does not "
            f"exist; run the script that writes it ({regenerate_hint(Path(block.path).name)})"
        )
    lines = path.read_text(encoding="utf-8").strip("\n").splitlines()
    # a blank line on each side: the markers are HTML blocks, the table a block of its own
    return ["", *(f"{block.indent}{line}" if line.strip() else "" for line in lines), ""]


def render(text: str, root: str | Path, name: str = "README.md") -> str:
    """``text`` with every generated block's content replaced by its file's.

    Args:
        text: the Markdown text.
        root: the folder the blocks' paths are relative to.
        name: the file's name, for the messages.

    Raises:
        ReadmeError: a malformed block (:func:`parse_blocks`) or a missing file.
    """
    lines = text.splitlines()
    out: list[str] = []
    position = 0
    for block in parse_blocks(text, name):
        out += lines[position : block.begin + 1]
        out += _content(block, Path(root), name)
        position = block.end
    out += lines[position:]
    return "\n".join(out) + ("\n" if text.endswith("\n") else "")


def drifted(text: str, root: str | Path, name: str = "README.md") -> list[str]:
    """The files whose block in ``text`` differs from the file, each once, in order.

    Raises:
        ReadmeError: a malformed block or a missing file.
    """
    lines = text.splitlines()
    out = []
    for block in parse_blocks(text, name):
        if lines[block.begin + 1 : block.end] != _content(block, Path(root), name):
            if block.path not in out:
                out.append(block.path)
    return out


def sync(readme: str | Path, required: Sequence[str] = ()) -> list[str]:
    """Rewrite the generated blocks of ``readme`` from their files; return those that changed.

    Args:
        readme: the Markdown file (paths in its markers are relative to its folder).
        required: files that must have a block, as its markers write them (relative to its
            folder; :func:`required_blocks`).

    Raises:
        ReadmeError: a malformed block, a missing file, or a required block that is missing.
    """
    from exopin.cli.common import write_text_atomic

    path = Path(readme)
    text = _read(path)
    _require(text, path, required)
    changed = drifted(text, path.parent, path.name)
    if changed:
        write_text_atomic(path, render(text, path.parent, path.name))
    return changed


def check(readme: str | Path, required: Sequence[str] = ()) -> None:
    """Fail when a generated block of ``readme`` differs from its file.

    Args:
        readme: the Markdown file.
        required: files that must have a block, as its markers write them (relative to its
            folder; :func:`required_blocks`).

    Raises:
        ReadmeError: a block differs (naming each), is malformed, names a missing file, or a
            required block is missing.
    """
    path = Path(readme)
    text = _read(path)
    _require(text, path, required)
    changed = drifted(text, path.parent, path.name)
    if changed:
        raise ReadmeError(
            f"{path.name}'s generated block{'s' if len(changed) > 1 else ''} "
            f"{', '.join(changed)} differ{'' if len(changed) > 1 else 's'} from the "
            f"file{'s' if len(changed) > 1 else ''}; run python scripts/sync_readme.py"
        )


def documents(root: str | Path = ROOT) -> list[Path]:
    """The Markdown documents whose generated blocks are kept in sync, in order.

    Every document of :data:`DOCUMENTS`, then every other page of ``docs/`` (recursively) that has
    an opening marker.

    Args:
        root: the repository root.

    Raises:
        ReadmeError: a document of :data:`DOCUMENTS` does not exist.
    """
    root = Path(root)
    out = []
    for name in DOCUMENTS:
        path = root / name
        if not path.is_file():
            raise ReadmeError(
                f"{name} does not exist; it must hold the generated blocks of "
                f"{', '.join(DOCUMENTS[name]) or 'nothing'} (exopin.reports.readme.DOCUMENTS)"
            )
        out.append(path)
    listed = set(out)
    for path in sorted((root / "docs").rglob("*.md")):
        if path in listed:
            continue
        text = path.read_text(encoding="utf-8")
        if any(BEGIN.match(line) for line in text.splitlines()):
            out.append(path)
    return out


def required_blocks(document: str | Path, root: str | Path = ROOT) -> tuple[str, ...]:
    """The blocks ``document`` must have (:data:`DOCUMENTS`), as its markers write them.

    Args:
        document: the Markdown file.
        root: the repository root.

    Returns:
        The gallery files relative to the document's folder (``../../viz/table2.md`` for a page
        of ``docs/results/``); nothing for a document :data:`DOCUMENTS` does not list.
    """
    root, path = Path(root).resolve(), Path(document).resolve()
    try:
        name = path.relative_to(root).as_posix()
    except ValueError:
        return ()
    return tuple(
        Path(os.path.relpath(root / file, path.parent)).as_posix()
        for file in DOCUMENTS.get(name, ())
    )


def _shown(path: Path, root: Path) -> str:
    try:
        return path.resolve().relative_to(root.resolve()).as_posix()
    except ValueError:
        return str(path)


def sync_all(root: str | Path = ROOT) -> dict[str, list[str]]:
    """Rewrite the generated blocks of every document (:func:`documents`) from their files.

    Args:
        root: the repository root.

    Returns:
        ``{document (from the root): the blocks that changed}``, for every document.

    Raises:
        ReadmeError: as :func:`sync`, for the first document that fails.
    """
    root = Path(root)
    return {_shown(path, root): sync(path, required_blocks(path, root)) for path in documents(root)}


def check_all(root: str | Path = ROOT) -> list[str]:
    """Fail when a generated block of any document (:func:`documents`) differs from its file.

    Args:
        root: the repository root.

    Returns:
        The documents checked (from the root).

    Raises:
        ReadmeError: one message naming every document and block that differs (or the first
            malformed block, missing file or missing required block).
    """
    root = Path(root)
    drifts, checked = [], []
    for path in documents(root):
        text = _read(path)
        _require(text, path, required_blocks(path, root))
        changed = drifted(text, path.parent, path.name)
        shown = _shown(path, root)
        checked.append(shown)
        if changed:
            drifts.append(f"{shown} ({', '.join(changed)})")
    if drifts:
        raise ReadmeError(
            f"generated blocks differ from their files in {'; '.join(drifts)}; run python "
            "scripts/sync_readme.py"
        )
    return checked


def _read(path: Path) -> str:
    if not path.is_file():
        raise ReadmeError(f"{path} does not exist; give the Markdown file to synchronise")
    return path.read_text(encoding="utf-8")


def _require(text: str, path: Path, required: Sequence[str]) -> None:
    present = {block.path for block in parse_blocks(text, path.name)}
    missing = [name for name in required if name not in present]
    if missing:
        raise ReadmeError(
            f"{path.name} has no generated block for {', '.join(missing)}; put the table "
            f"between '<!-- generated: {missing[0]} -->' and {END!r}"
        )


def _pair(fresh: str | Path, committed: str | Path, name: str) -> tuple[Path, Path]:
    """The committed and the fresh file ``name`` (ReadmeError if either is missing)."""
    old, new = Path(committed) / name, Path(fresh) / name
    for path in (new, old):
        if not path.is_file():
            raise ReadmeError(f"{path} does not exist; {regenerate_hint(name)} writes it")
    return old, new


def compare_outputs(
    fresh: str | Path, committed: str | Path, names: Sequence[str], context: int = 40
) -> list[str]:
    """Compare freshly generated files with the committed ones; return a diff per difference.

    Args:
        fresh: the folder a script just wrote them into.
        committed: the folder of the committed files (the gallery).
        names: the file names to compare.
        context: at most this many lines of each unified diff.

    Raises:
        ReadmeError: a file is missing from either folder.
    """
    diffs = []
    for name in names:
        old, new = _pair(fresh, committed, name)
        a = old.read_text(encoding="utf-8").splitlines(keepends=True)
        b = new.read_text(encoding="utf-8").splitlines(keepends=True)
        if a != b:
            diff = list(difflib.unified_diff(a, b, str(old), str(new)))
            diffs.append("".join(diff[:context]) + ("...\n" if len(diff) > context else ""))
    return diffs


#: How far, relatively, a committed number of the paper reproduction may move on a machine whose
#: numerical environment (:mod:`exopin.reports.environment`) differs from the one that made it,
#: beyond its printed precision. Measured by ``exopin reproduce --kernel-spread``: 3.1 % across the
#: OpenBLAS kernels of one machine (Sandybridge, Nehalem and Prescott against Haswell, 2026-12-25),
#: and 5.6 % between the files made on two machines (2026-12-15 and 2026-12-25; the largest cells
#: are ASTSM's with a fixed impedance and the peak torques); twice the largest.
REPRODUCTION_RTOL = 0.12
#: A number as the gallery prints it: 0.0285, -3, 6888, 3.12e+03, 1,400.
NUMBER = re.compile(r"-?\d+(?:,\d{3})*(?:\.\d+)?(?:[eE][+-]?\d+)?")


def _unit(token: str) -> float:
    """One unit of the last printed digit of a number as printed (0.01 for "0.25")."""
    mantissa, _, exponent = token.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (int(exponent or 0) - decimals)


def number_differences(
    fresh: str | Path, committed: str | Path, names: Sequence[str]
) -> tuple[list[str], list[tuple[float, str]]]:
    """Compare freshly generated files with the committed ones, number by number.

    Each line of a fresh file must have the committed line's text around its numbers; each
    number may differ. A number's difference counts beyond one unit of its last printed digit
    (rounding to the printed precision can move the last digit of the smallest change).

    Returns:
        ``(text, numbers)``: one message per line whose text differs (or per file of another
        length), and for every number that differs, its relative difference beyond the printed
        precision, |a − b| minus the unit, over max(|a|, |b|), with where it is.

    Raises:
        ReadmeError: a file is missing from either folder.
    """
    text, numbers = [], []
    for name in names:
        old, new = _pair(fresh, committed, name)
        a = old.read_text(encoding="utf-8").splitlines()
        b = new.read_text(encoding="utf-8").splitlines()
        if len(a) != len(b):
            text.append(f"{name}: {len(b)} lines, the committed file has {len(a)}")
            continue
        for i, (line_a, line_b) in enumerate(zip(a, b, strict=True), start=1):
            if NUMBER.split(line_a) != NUMBER.split(line_b):
                text.append(f"{name}:{i}: the text differs:\n  - {line_a}\n  + {line_b}")
                continue
            for x, y in zip(NUMBER.findall(line_a), NUMBER.findall(line_b), strict=True):
                if x == y:
                    continue
                u, v = float(x.replace(",", "")), float(y.replace(",", ""))
                scale = max(abs(u), abs(v))
                # the unit itself, with a margin for its own rounding (0.26 − 0.25 > 0.01)
                excess = max(abs(u - v) - max(_unit(x), _unit(y)) * (1.0 + 1e-9), 0.0)
                numbers.append((excess / scale if scale else 0.0, f"{name}:{i}: {x} -> {y}"))
    return text, numbers


# -- provenance ------------------------------------------------------------------------------


def _git(*args: str) -> str | None:
    """The stripped output of ``git -C ROOT ARGS``, or None (no git, not a checkout, an error)."""
    if not (ROOT / "pyproject.toml").is_file() or not (ROOT / ".git").exists():
        return None
    try:
        done = subprocess.run(
            ["git", "-C", str(ROOT), *args], capture_output=True, text=True, timeout=30
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def provenance(command: Sequence[str] | None = None) -> dict[str, Any]:
    """Where a result comes from: the commit and the hash of exopin's source it is produced with.

    Args:
        command: the command line (``sys.argv``), recorded as ``python ARGV...`` (a script) or
            ``exopin VERB ...`` (the installed command).

    Returns:
        ``{"commit": git rev-parse HEAD or None, "uncommitted_changes": whether src/exopin
        differs from that commit (None without git), "source": the SHA-256 of
        :func:`exopin.studies.montecarlo.source_digest`, "exopin": the version, "environment":
        :func:`exopin.reports.environment.numerical_environment` (what can move a result's last
        bits), "command": ...}``.
    """
    import exopin
    from exopin.reports.environment import numerical_environment
    from exopin.studies.montecarlo import source_digest

    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--", "src/exopin") if commit else None
    out: dict[str, Any] = {
        "commit": commit,
        "uncommitted_changes": None if status is None else bool(status),
        "source": source_digest(),
        "exopin": exopin.__version__,
        "environment": numerical_environment(),
    }
    if command is not None:
        argv = list(command)
        if argv and Path(argv[0]).name in ("exopin", "__main__.py"):  # the installed command
            out["command"] = shlex.join(["exopin", *argv[1:]])
            return out
        if argv:
            script = Path(argv[0])
            try:
                argv[0] = script.resolve().relative_to(ROOT).as_posix()
            except ValueError:
                pass
        out["command"] = shlex.join(["python", *argv])
    return out


def regenerate_hint(name: str) -> str:
    """The command that regenerates gallery file ``name`` (:data:`REGENERATE`)."""
    return next(cmd for pattern, cmd in REGENERATE if fnmatch.fnmatch(name, pattern))


def read_manifest(folder: str | Path) -> dict[str, Any]:
    """The gallery's manifest (``{"files": {}}`` if it has none).

    Raises:
        ReadmeError: the manifest is not valid JSON.
    """
    path = Path(folder) / MANIFEST
    if not path.is_file():
        return {"files": {}}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ReadmeError(f"{path} is not valid JSON ({exc.msg}, line {exc.lineno})") from exc
    data.setdefault("files", {})
    return data


def record_provenance(
    folder: str | Path,
    names: Sequence[str],
    origin: Mapping[str, Any] | None,
    derived_from: str | None = None,
) -> Path:
    """Record in the gallery's manifest where files ``names`` of ``folder`` came from.

    Args:
        folder: the gallery folder.
        names: the files just written there.
        origin: the :func:`provenance` they were produced with; None if unknown (a table made
            from a result that records none).
        derived_from: the result they were made from (e.g. ``results/robustness/summary.json``),
            or None if the writer produced them itself.

    Returns:
        The manifest's path.
    """
    from exopin.cli.common import write_text_atomic

    files = read_manifest(folder)["files"]
    for name in names:
        files[name] = {
            "provenance": None if origin is None else dict(origin),
            "derived_from": derived_from,
            "regenerate": regenerate_hint(name),
        }
    data = {
        "about": "where each file of this folder came from "
        "(exopin.reports.readme.record_provenance); "
        "python scripts/sync_readme.py --stale lists those made with another source",
        "files": dict(sorted(files.items())),
    }
    path = Path(folder) / MANIFEST
    write_text_atomic(path, json.dumps(data, indent=1, sort_keys=False) + "\n")
    return path


def stale(folder: str | Path, exact: Sequence[str] = (), current: str | None = None) -> list[str]:
    """One warning per file of the gallery not produced with the current source.

    A file is current if its manifest entry (or, for a JSON file, its own ``"provenance"``)
    records the current :func:`~exopin.studies.montecarlo.source_digest`. Files in ``exact`` are
    checked otherwise (regenerated and compared by CI) and skipped.

    Args:
        folder: the gallery folder.
        exact: the files checked by regeneration.
        current: the current source hash (default: computed).

    Returns:
        The warnings, each naming the file, what it was produced with, and how to regenerate it.
    """
    if current is None:
        from exopin.studies.montecarlo import source_digest

        current = source_digest()
    gallery = Path(folder)
    files = read_manifest(gallery)["files"]
    out = []
    for path in sorted(p for p in gallery.iterdir() if p.is_file()):
        name = path.name
        if name == MANIFEST or name in exact or name.startswith("."):
            continue
        entry = files.get(name)
        origin = None if entry is None else entry.get("provenance")
        if entry is None and path.suffix == ".json":
            try:
                origin = json.loads(path.read_text(encoding="utf-8")).get("provenance")
            except (json.JSONDecodeError, AttributeError):
                origin = None
            entry = {} if origin is not None else None
        shown = f"{gallery.name}/{name}"
        hint = (entry or {}).get("regenerate") or regenerate_hint(name)
        if entry is None:
            why = "records no provenance (it predates the recording of source hashes)"
        elif origin is None:
            why = (
                f"was made from {entry.get('derived_from') or 'a result'}, which records no "
                "source hash"
            )
        elif origin.get("source") != current:
            commit = origin.get("commit") or "unknown"
            dirty = " with uncommitted changes" if origin.get("uncommitted_changes") else ""
            why = (
                f"was produced with another exopin source (sha256 {str(origin.get('source'))[:12]}"
                f", commit {commit[:12]}{dirty}; the current source is {current[:12]})"
            )
        else:
            continue
        out.append(f"stale: {shown} {why}; regenerate with: {hint}")
    return out


# -- the command (scripts/sync_readme.py) ----------------------------------------------------

#: The command's description (``python scripts/sync_readme.py --help``).
USAGE = """Write the generated blocks of the README and the docs from the files scripts write; check
them; flag stale results.

A block between '<!-- generated: FILE -->' and '<!-- end generated -->' holds FILE (a path
relative to the Markdown file's folder, e.g. ../../viz/paper_natural.md in docs/results/); the
documents are README.md and every page of docs/ that has a block (exopin.reports.readme.DOCUMENTS
lists those that must have which).

    python scripts/sync_readme.py                 # rewrite every block of every document
    python scripts/sync_readme.py --check         # fail (exit 2) if a block differs; warn on stale
    python scripts/sync_readme.py --stale         # only list the committed results made with
                                                  # another source than the current one
    python scripts/sync_readme.py --compare DIR   # fail if the reproduction in DIR (written by
                                                  # reproduce_paper.py --out DIR) differs from viz/
    python scripts/sync_readme.py --document docs/results/paper.md   # one document only

A stale result is a warning, not a failure (a study takes minutes): the warning names the command
that regenerates it.
"""


def _parser() -> Any:
    import argparse

    p = argparse.ArgumentParser(
        prog="sync_readme.py",
        description=USAGE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--document",
        "--readme",
        action="append",
        metavar="FILE",
        help="a Markdown document to synchronise or check; repeatable (default: README.md and "
        "every page of docs/ that has a generated block)",
    )
    p.add_argument(
        "--gallery",
        default=str(ROOT / "viz"),
        help="the committed results (default: the repository's viz/)",
    )
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--check", action="store_true", help="fail if a block differs; write nothing (default: off)"
    )
    mode.add_argument(
        "--stale", action="store_true", help="only list stale committed results (default: off)"
    )
    mode.add_argument(
        "--compare",
        metavar="DIR",
        help="fail if the paper reproduction's compact outputs in DIR differ from the gallery's "
        "(default: no comparison)",
    )
    return p


def _compare(fresh: str, gallery: str) -> int:
    import sys

    from exopin.studies.paper import GALLERY_FILES

    diffs = compare_outputs(fresh, gallery, GALLERY_FILES)
    if diffs:
        print("".join(diffs), file=sys.stderr, end="")
        raise ReadmeError(
            f"{len(diffs)} of the committed reproduction files in {gallery} differ from what "
            f"scripts/reproduce_paper.py writes now (diff above); regenerate with: "
            f"{regenerate_hint('paper_')} && python scripts/sync_readme.py"
        )
    print(f"the reproduction in {fresh} equals {gallery}: {', '.join(GALLERY_FILES)}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python scripts/sync_readme.py``: synchronise or check the documents' generated blocks.

    Args:
        argv: the command line without the program (default: ``sys.argv[1:]``).

    Returns:
        0; a failure raises :class:`ReadmeError` (one ``error:`` line and exit status 2 under
        :func:`exopin.cli.common.run`).
    """
    import sys

    from exopin.studies.paper import GALLERY_FILES

    args = _parser().parse_args(argv)
    if args.compare:
        return _compare(args.compare, args.gallery)
    if args.check or args.stale:
        for line in stale(args.gallery, exact=GALLERY_FILES):
            print(f"warning: {line}", file=sys.stderr)
        if args.stale:
            return 0
    done: dict[str, list[str]] = {}
    if args.document is None and args.check:
        names = check_all()
    elif args.document is None:
        done = sync_all()
        names = list(done)
    else:
        names = []
        for document in map(Path, args.document):
            required = required_blocks(document)
            if args.check:
                check(document, required)
            else:
                done[str(document)] = sync(document, required)
            names.append(str(document))
    if args.check:
        print(f"every generated block equals its file: {', '.join(names)}")
        return 0
    for name, changed in done.items():
        if changed:
            print(f"{name}: rewrote {', '.join(changed)}")
    if not any(done.values()):
        print(f"every generated block already equals its file: {', '.join(names)}")
    return 0


# -- the tables of the longer studies --------------------------------------------------------


def _number(value: float | None, digits: int) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return f"{value:.{digits}f}"


def _percent(fraction: float) -> str:
    return f"{100 * fraction:.0f}"


def robustness_table(summary: Mapping[str, Any], trajectory: str) -> str:
    """The README's robustness table of one gait, from a study's ``summary.json``.

    Per controller: the steady RMS error against θ_track per joint as mean (p95; worst), the RMS
    interaction torque as mean (p95), the fraction stopped by the safety supervisor with its
    exact 95 % interval and the stop kinds, and the mean of the tuning's objective J.

    Raises:
        ReadmeError: the summary has no statistics for ``trajectory``.
    """
    statistics = summary.get("statistics", {})
    if trajectory not in statistics:
        raise ReadmeError(
            f"the study's summary has no {trajectory!r} gait (it has {', '.join(statistics)})"
        )
    lines = [
        "| controller | RMS error vs θ_track [deg] | RMS τ_e [N·m]: mean (p95) | "
        "stopped by safety [95 % CI] | J |",
        "|---|---|---|---|---:|",
    ]
    for name, entry in statistics[trajectory].items():
        error = entry["metrics"]["rms_error_steady_deg"]
        tau_e = entry["metrics"]["interaction_rms_nm"]
        cells_error = " / ".join(
            f"{_number(m, 2)} ({_number(p, 2)}; {_number(w, 2)})"
            for m, p, w in zip(error["mean"], error["p95"], error["worst"], strict=True)
        )
        cells_tau = " / ".join(
            f"{_number(m, 1)} ({_number(p, 1)})"
            for m, p in zip(tau_e["mean"], tau_e["p95"], strict=True)
        )
        stopped = entry["stopped"]
        kinds = entry.get("stop_kinds") or {}
        cell_stop = (
            f"{_percent(stopped['fraction'])} % [{_percent(stopped['ci_low'])}, "
            f"{_percent(stopped['ci_high'])}]"
        )
        if kinds:
            cell_stop += " (" + ", ".join(f"{k} {n}" for k, n in kinds.items()) + ")"
        cost = entry.get("objective", {}).get("cost")
        lines.append(
            f"| {name.upper()} | {cells_error} | {cells_tau} | {cell_stop} | {_number(cost, 2)} |"
        )
    return "\n".join(lines) + "\n"


def realism_table(safety: Mapping[str, Any]) -> str:
    """The README's actuator-realism table, from the safety report's JSON (section 4).

    Steady RMS error per joint [deg] with realism off and on; a run the supervisor stopped shows
    its first stop instead. The controllers that ran to the end come first, then the stopped
    ones, each in the report's order.

    Raises:
        ReadmeError: the report has no actuator-realism section.
    """
    runs = safety.get("realism", {}).get("runs")
    if not runs:
        raise ReadmeError(
            "the safety report has no actuator-realism section (run scripts/safety_report.py "
            "with section 4)"
        )

    def cell(result: Mapping[str, Any]) -> str:
        stops = [e for e in result.get("events", ()) if e.get("stop")]
        if stops:
            e = stops[0]
            return (
                f"safety stop at {e['time']:.2f} s ({e['kind']}, "
                f"{str(e['joint']).replace('_', ' ')})"
            )
        return ", ".join(_number(v, 3) for v in result["metrics"]["rms_error_steady_deg"])

    def stopped(result: Mapping[str, Any]) -> bool:
        return any(e.get("stop") for e in result.get("events", ()))

    order = sorted(runs, key=lambda name: stopped(runs[name]["on"]) or stopped(runs[name]["off"]))
    lines = ["| controller | realism off | realism on |", "|---|---|---|"]
    lines += [
        f"| {name.upper()} | {cell(runs[name]['off'])} | {cell(runs[name]['on'])} |"
        for name in order
    ]
    return "\n".join(lines) + "\n"


def _joints(safety: Mapping[str, Any]) -> str:
    """How a per-joint cell reads: the joint names the report records, else their order."""
    names = safety.get("joint_names")
    if names:
        return "per joint (" + ", ".join(str(n).replace("_", " ") for n in names) + ")"
    return "per joint, in the robot's joint order"


def _cells(values: Sequence[float] | None, digits: int, thousands: bool = False) -> str:
    if values is None:
        return "n/a"
    spec = f",.{digits}f" if thousands else f".{digits}f"
    return ", ".join(
        "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)
        for v in values
    )


def _require_section(safety: Mapping[str, Any], key: str, number: int, what: str) -> Any:
    if not safety.get(key):
        raise ReadmeError(
            f"the safety report has no {what} section (run scripts/safety_report.py with "
            f"section {number})"
        )
    return safety[key]


def effort_table(safety: Mapping[str, Any]) -> str:
    """The safety report's section 1 (the default scenario): stops and the patient's effort.

    Per controller: the safety stops of the run, the patient's mechanical work per gait cycle, and
    the fractions of the gait during which the robot assists and resists the patient.

    Raises:
        ReadmeError: the report has no section 1.
    """
    runs = _require_section(safety, "default", 1, "default-scenario")
    lines = [
        f"Default scenario, {_joints(safety)}:",
        "",
        "| controller | safety stops | patient's work per cycle [J] | robot assists "
        "[fraction of the gait] | robot resists [fraction of the gait] |",
        "|---|---:|---|---|---|",
    ]
    for name, run in runs.items():
        s, e = run["safety"], run["effort"]
        stops = str(s["safety_stops"])
        if s["safety_stops"]:
            stops += f" ({s['first_stop_kind']} at {s['first_stop_s']:.2f} s)"
        lines.append(
            f"| {name.upper()} | {stops} | {_cells(e['patient_work_per_cycle_j'], 2)} | "
            f"{_cells(e['robot_assist_fraction'], 2)} | {_cells(e['robot_resist_fraction'], 2)} |"
        )
    return "\n".join(lines) + "\n"


def resist_table(safety: Mapping[str, Any]) -> str:
    """The safety report's section 2: a patient who resists hard mid-swing, and the stop it trips.

    Raises:
        ReadmeError: the report has no section 2.
    """
    resist = _require_section(safety, "resist", 2, "resisting-patient")
    lines = [
        f"A scripted patient adds {resist['torque_nm']:+.0f} N·m at the knee from t = "
        f"{resist['onset_s']:.3f} s (mid-swing of the third cycle); the interaction stop is "
        f"configured to trip after {1000 * resist['configured_s']:.0f} ms above its threshold.",
        "",
        "| controller | first stop | at t [s] | after the onset [ms] | peak \\|τ_e\\| at the knee "
        "[N·m] |",
        "|---|---|---:|---:|---:|",
    ]
    for name, run in resist["runs"].items():
        stops = [e for e in run.get("events", ()) if e.get("stop")]
        if stops:
            e = stops[0]
            stop = f"{e['kind']}, {str(e['joint']).replace('_', ' ')}"
            at, after = f"{e['time']:.3f}", f"{1000 * run['delay_s']:.0f}"
        else:
            stop, at, after = "none", "—", "—"
        lines.append(f"| {name.upper()} | {stop} | {at} | {after} | {run['peak_nm']:.1f} |")
    return "\n".join(lines) + "\n"


def start_table(safety: Mapping[str, Any]) -> str:
    """The safety report's section 3: the first second with and without the smooth start.

    Per controller and joint: the peak torque rate over the first second and the torque at
    t = 0, with the abrupt start → with the smooth start.

    Raises:
        ReadmeError: the report has no section 3.
    """
    start = _require_section(safety, "smooth_start", 3, "smooth-start")
    blends = sorted({float(k) for run in start.values() for k in run})
    if len(blends) != 2 or blends[0] != 0.0:
        raise ReadmeError(
            f"the safety report's smooth-start section has blends {blends}; expected 0 and one "
            "smooth start"
        )
    abrupt, smooth = (next(k for k in start[next(iter(start))] if float(k) == b) for b in blends)
    lines = [
        f"The first second, abrupt start → {blends[1]:g} s smooth start, {_joints(safety)}:",
        "",
        "| controller | peak torque rate in the first second [N·m/s] | \\|τ(0)\\| [N·m] |",
        "|---|---|---|",
    ]
    for name, run in start.items():
        a, s = run[abrupt], run[smooth]
        rates = " / ".join(
            f"{x:,.0f} → {y:,.0f}"
            for x, y in zip(
                a["torque_rate_peak_first_second"], s["torque_rate_peak_first_second"], strict=True
            )
        )
        torque = f"{_cells(a['initial_torque_nm'], 1)} → {_cells(s['initial_torque_nm'], 1)}"
        lines.append(f"| {name.upper()} | {rates} | {torque} |")
    return "\n".join(lines) + "\n"


def energy_table(safety: Mapping[str, Any]) -> str:
    """The safety report's section 5: the energy IMP-ASMC's varying impedance produces, and tanks.

    Raises:
        ReadmeError: the report has no section 5.
    """
    energy = _require_section(safety, "energy", 5, "energy")
    e = energy["no_tank"]
    phases = e["by_phase_j"]
    width = 100 / len(phases)
    lines = [
        f"IMP-ASMC, {energy['cycles']} gait cycles, no tank: the varying impedance produces "
        f"{e['produced_j']:.2f} J (net {e['net_j']:.2f} J) against {e['input_j']:.1f} J of "
        f"patient input and {e['dissipated_j']:.1f} J dissipated; {_joints(safety)} "
        f"{_cells(e['by_joint_j'], 2)} J; per {width:g} % of the cycle (from heel strike) "
        f"{_cells(phases, 2)} J.",
        "",
        "| energy tank | produced [J] | ticks held | lowest level [J] | RMS τ_e [N·m] | "
        "peak \\|τ_e\\| [N·m] |",
        "|---|---:|---:|---:|---|---|",
        f"| none | {e['produced_j']:.2f} | 0 | — | {_cells(e['interaction_rms_nm'], 2)} | "
        f"{_cells(e['interaction_peak_nm'], 2)} |",
    ]
    for label, tank in energy.get("tanks", {}).items():
        lowest = tank["min_tank_j"]
        level = "—" if not math.isfinite(tank["maximum_j"]) else f"{lowest:.2f}"
        lines.append(
            f"| {label} | {tank['produced_j']:.2f} | {tank['held_ticks']:,d} | {level} | "
            f"{_cells(tank['interaction_rms_nm'], 2)} | {_cells(tank['interaction_peak_nm'], 2)} |"
        )
    return "\n".join(lines) + "\n"


#: The safety report's README tables: file name → the function that writes it.
SAFETY_TABLES = {
    "safety_effort.md": effort_table,
    "safety_resist.md": resist_table,
    "safety_start.md": start_table,
    "safety_realism.md": realism_table,
    "safety_energy.md": energy_table,
}


def robustness_verdicts(summary: Mapping[str, Any]) -> str:
    """The robustness study's verdicts and divergence (exopin.studies.outputs.verdict_table).

    The verdicts are judged again by the current rule (:func:`exopin.studies.outputs.verdicts`)
    from the summary's statistics, so that a summary written before a claim was judged by
    intervals still gets its words from them; a claim the summary has no statistics for is left
    out. Then one line on the runs: how many, on which backend, how long, and how many diverged.
    """
    from exopin.studies.outputs import verdict_table, verdicts

    judged = {**summary, "verdicts": [v.to_json() for v in verdicts(summary)]}
    table = verdict_table(judged)
    runs = diverged = 0
    high = 0.0
    for controllers in summary["statistics"].values():
        for entry in controllers.values():
            d = entry["diverged"]
            runs += int(d["n"])
            diverged += round(float(d["fraction"]) * int(d["n"]))
            high = max(high, float(d["ci_high"]))
    timing = summary.get("timing") or {}
    line = f"{runs} runs"
    if timing.get("wall_s"):
        line += (
            f" on {timing.get('workers')} worker(s) ({timing.get('backend')}) in "
            f"{timing['wall_s']:.0f} s"
        )
    line += f"; diverged: {diverged}"
    if diverged == 0:
        line += f" (95 % CI of each controller and gait: [0, {high:.3g}])"
    relative = []
    for trajectory, pairs in summary.get("paired", {}).items():
        for pair in ("imp-asmc vs asmc", "imp-smc vs smc"):
            entries = pairs.get(pair, {}).get("interaction_rms_nm")
            if entries:
                a, b = (x.upper() for x in pair.split(" vs "))
                cells = ", ".join(_number(100 * _num(e["relative"]), 0) for e in entries)
                relative.append(f"{a} vs {b} on the {trajectory} gait {cells} %")
    out = table + "\n" + line + ".\n"
    if relative:
        out += (
            "\nRMS τ_e, the paired mean difference relative to the pure controller's mean, per "
            "joint: " + "; ".join(relative) + ".\n"
        )
    return out


def _num(x: Any) -> float:
    return math.nan if x is None else float(x)
