"""What every command shares: one-line errors, validated options, atomic outputs, ``--config``.

A command's ``main(argv)`` (``exopin.cli.cmd_<verb>``) raises :class:`~exopin.errors.ExopinError`
for anything a user did wrong; :func:`run` (and :func:`execute`) prints that message on one line
(``error: ...``) to stderr and exits with status 2, with no traceback. Its parser is a
:class:`Parser`: a bad option or value is such an error too (one line, no usage), and every
option's help shows its default. The ``type=`` validators below (:func:`int_at_least`,
:func:`float_in`, :func:`names`, ...) refuse a bad value while the command line is parsed, before
any work. Outputs are written through :func:`atomic_path`, so that a failure never leaves a
half-written file behind.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import math
import os
import re
import signal
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

from exopin.errors import ExopinError

#: Exit status of a command stopped by a user error.
EXIT_USER_ERROR = 2
#: Exit status of a command stopped by Ctrl-C.
EXIT_INTERRUPTED = 130


class UsageError(ExopinError, ValueError):
    """A command line that cannot be parsed: an unknown option, a missing or malformed value."""


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the description's layout, and shows every option's default.

    An option that takes a value and has a default gets `` (default: X)`` after its help unless
    the help already says "default"; an option whose default is None must say in its help what
    happens without it (``default: the shipped 3-DOF leg``): ``tests/test_cli.py`` checks that
    every such help contains "default".
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (
            "default" in text
            or not action.option_strings
            or action.nargs == 0
            or action.default is None
            or action.default is argparse.SUPPRESS
        ):
            return text
        return text + " (default: %(default)s)"


class Parser(argparse.ArgumentParser):
    """The parser of one command: ``prog`` is ``exopin <verb>``; a bad option is one error line.

    argparse's own errors (an unknown option, a value that a ``type=`` validator refuses, a
    missing value) raise :class:`UsageError` instead of printing the usage: :func:`run` prints
    them as ``error: <message>; see exopin <verb> --help`` and exits with status 2.

    Args:
        verb: the command's name (``simulate``).
        doc: the description shown by ``--help`` (the command module's docstring).
        **kwargs: passed to :class:`argparse.ArgumentParser`.
    """

    def __init__(self, verb: str, doc: str | None, **kwargs: Any):
        kwargs.setdefault("formatter_class", HelpFormatter)
        kwargs.setdefault("description", doc)
        super().__init__(prog=f"exopin {verb}", **kwargs)

    def error(self, message: str) -> NoReturn:
        """Raise :class:`UsageError` (argparse would print the usage and exit)."""
        raise UsageError(f"{_tidy(message)}; see {self.prog} --help")


def _tidy(message: str) -> str:
    """``argument --workers: must be ...`` as ``--workers must be ...``."""
    found = re.match(r"argument ([^:]+): (.*)", message, re.DOTALL)
    if not found:
        return message
    names, rest = found.groups()
    name = names.split("/")[-1]
    if re.match(r"(must|gives|is|has|names) ", rest):
        return f"{name} {rest}"
    if rest.startswith(name):
        return rest
    return f"{name}: {rest}"


# --- validators (argparse type=) ------------------------------------------------------------


def _refuse(what: str, text: str, note: str = "") -> NoReturn:
    raise argparse.ArgumentTypeError(f"must be {what}, got {text}" + (f" ({note})" if note else ""))


def int_at_least(low: int, note: str = "") -> Callable[[str], int]:
    """A validator of a whole number >= ``low`` (``note`` says what the number is)."""

    def check(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            _refuse(f"a whole number at least {low}", repr(text), note)
        if value < low:
            _refuse(f"at least {low}", text, note)
        return value

    check.__name__ = f"int_at_least_{low}"
    return check


#: A whole number >= 1, and >= 0.
positive_int = int_at_least(1)
non_negative_int = int_at_least(0)


def float_in(
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
    note: str = "",
) -> Callable[[str], float]:
    """A validator of a finite number in ``[low, high]`` (either end open, or absent)."""
    if low is not None and high is not None:
        what = f"in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
    elif low == 0.0 and low_open:
        what = "positive"
    elif low is not None:
        what = f"{'>' if low_open else '>='} {low:g}"
    elif high is not None:
        what = f"{'<' if high_open else '<='} {high:g}"
    else:
        what = "a finite number"
    if unit:
        what += f" [{unit}]"

    def check(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            noun = (
                what if what.startswith("a ") else
                f"a positive number{what.removeprefix('positive')}" if what.startswith("positive")
                else f"a number {what}"
            )  # fmt: skip
            _refuse(noun, repr(text), note)
        ok = math.isfinite(value)
        ok = ok and not (low is not None and (value < low or (low_open and value == low)))
        ok = ok and not (high is not None and (value > high or (high_open and value == high)))
        if not ok:
            _refuse(what, text, note)
        return value

    check.__name__ = "number"
    return check


#: A finite number > 0, >= 0, and a fraction in [0, 1).
positive_float = float_in(0.0, low_open=True)
non_negative_float = float_in(0.0)
fraction = float_in(0.0, 1.0, high_open=True)
#: Seconds: > 0, and >= 0.
positive_seconds = float_in(0.0, low_open=True, unit="s")
non_negative_seconds = float_in(0.0, unit="s")

#: ``--workers``: processes (a whole number >= 1).
workers = int_at_least(1, "a whole number of processes; default: one per core")
#: ``--batch``: runs one closed loop advances together (a whole number >= 1).
batch = int_at_least(1, "a whole number of runs advanced together; the results do not depend on it")


def names(
    choices: Sequence[str] | None = None,
    what: str = "name",
    all_word: str | None = None,
    fold_case: bool = False,
    distinct: bool = True,
) -> Callable[[str], tuple[str, ...]]:
    """A validator of ``A[,B...]``: at least one name, none twice, each one of ``choices``.

    Args:
        choices: the names allowed (None: any).
        what: what a name is, for the message (``controller``).
        all_word: a word that stands for every choice (``all``), returned as ``choices``.
        fold_case: compare (and return) the names in lower case.
        distinct: refuse a name given twice (False: the caller checks, e.g. that two files are
            not the same).
    """

    def check(text: str) -> tuple[str, ...]:
        items = [s.strip() for s in text.split(",") if s.strip()]
        if fold_case:
            items = [s.lower() for s in items]
        if all_word is not None and choices is not None and items == [all_word]:
            return tuple(choices)
        if not items:
            _refuse(f"one or more {what} names, comma-separated", repr(text))
        allowed = (*(choices or ()), *((all_word,) if all_word else ()))
        for item in items:
            if choices is not None and item not in choices:
                raise argparse.ArgumentTypeError(
                    f"unknown {what} {item!r}; choose from {', '.join(allowed)}"
                )
        twice = list(dict.fromkeys(item for item in items if items.count(item) > 1))
        if twice and distinct:
            raise argparse.ArgumentTypeError(
                f"gives {', '.join(twice)} twice; give each {what} once"
            )
        return tuple(items)

    check.__name__ = f"{what}_list"
    return check


def controllers(text: str) -> tuple[str, ...]:
    """A validator of ``--controller``: ``all`` or names of exopin's controllers, none twice."""
    from exopin.scenario.controllers import parse_controllers

    try:
        return parse_controllers(text)
    except ExopinError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def existing_file(text: str) -> str:
    """A validator of a file that must exist (an input)."""
    if not text or not Path(text).is_file():
        where = "is a folder" if text and Path(text).is_dir() else "does not exist"
        raise argparse.ArgumentTypeError(f"{text!r} {where}; give an existing file")
    return text


def existing_dir(text: str) -> str:
    """A validator of a folder that must exist (an input)."""
    if not text or not Path(text).is_dir():
        where = "is a file" if text and Path(text).is_file() else "does not exist"
        raise argparse.ArgumentTypeError(f"{text!r} {where}; give an existing folder")
    return text


def not_empty(text: str) -> str:
    """A validator of a path or name that must not be empty."""
    if not text.strip():
        _refuse("a non-empty path or name", repr(text))
    return text


def scheduler(text: str) -> str:
    """A validator of ``--scheduler``: ``local`` or a Dask address ``[tcp://]host:port``."""
    if text == "local" or re.fullmatch(r"([a-z][a-z0-9+.-]*://)?[^\s:/]+:\d{1,5}/?", text):
        return text
    _refuse("'local' or a Dask scheduler address such as tcp://127.0.0.1:8786", repr(text))


def add_workers_option(parser: argparse.ArgumentParser, what: str = "processes") -> None:
    """Add ``--workers N`` (default None: one per core)."""
    parser.add_argument(
        "--workers", type=workers, metavar="N", help=f"{what} (default: one per core)"
    )


def add_batch_option(parser: argparse.ArgumentParser, default: int, help: str) -> None:
    """Add ``--batch B`` (runs one closed loop advances together)."""
    parser.add_argument("--batch", type=batch, default=default, metavar="B", help=help)


def add_config_option(
    parser: argparse.ArgumentParser,
    help: str = "a TOML file merged over the shipped defaults",
) -> None:
    """Add ``--config FILE.toml``, repeatable: the files are merged in order (a later one wins).

    The value is the list of files (None without the option), as
    :func:`exopin.io.config.load_config` takes it. Also adds ``--print-config``: a script that
    loads its configuration with :func:`load_config_or_print` then prints the merged configuration
    and stops.
    """
    parser.add_argument(
        "--config",
        action="append",
        type=not_empty,
        metavar="FILE.toml",
        help=f"{help} (repeat: merged in order; default: none, the shipped configuration)",
    )
    parser.add_argument(
        "--print-config",
        action="store_true",
        help="print the merged configuration as TOML, each value with where it came from "
        "(shipped, a --config file, the command line), and exit without doing any work",
    )


def load_config_or_print(
    args: argparse.Namespace,
    overrides: Mapping[str, Any] | None = None,
    first: Sequence[str | os.PathLike[str]] = (),
) -> dict[str, Any] | None:
    """The configuration of ``--config`` and a script's options; None with ``--print-config``.

    With ``--print-config`` the merged configuration is printed to stdout as TOML, every value
    followed by where it came from (:func:`exopin.io.config.format_config`), and None is returned:
    the script then returns 0 before any work.

    Args:
        args: the parsed arguments (``args.config``, ``args.print_config``).
        overrides: the values the script's options set, by dotted key (None values skipped).
        first: files merged before ``--config`` (``reproduce_paper.py``'s paper law).

    Returns:
        The validated configuration, or None after printing it.
    """
    from exopin.io.config import format_config, load_config_with_sources

    paths = [*first, *(getattr(args, "config", None) or [])]
    config, provenance = load_config_with_sources(paths, overrides)
    if getattr(args, "print_config", False):
        print(format_config(config, provenance), end="")
        return None
    return config


def execute(
    main: Callable[[Sequence[str] | None], int | None], argv: Sequence[str] | None = None
) -> int:
    """Run a command's ``main``; turn a user's error into one line; return the exit status.

    - :class:`~exopin.errors.ExopinError` (a bad value, a bad configuration, an output that
      cannot be written): ``error: <message>`` on one line, status 2.
    - :class:`OSError` about a path (permission denied, a read-only file system, a file where a
      folder is expected, no space left): one line naming the path, status 2.
    - Ctrl-C: ``error: interrupted``, status 130. SIGTERM (and SIGHUP) raise :class:`Terminated`,
      a KeyboardInterrupt, in the main thread, so that every ``with`` block unwinds as for
      Ctrl-C: the process pools stop and terminate their workers
      (:func:`exopin.simulation.comparison.worker_pool`, :mod:`exopin.studies.executor`), no
      worker is left behind holding the caller's stdout, and the status is 128 + the signal.
    - ``SystemExit`` (``--help``): its status. Any other exception is a bug: its traceback is
      kept.

    exopin's own warnings are printed as one ``warning: ...`` line each.

    Args:
        main: the command's entry point; returns an exit status or None (0).
        argv: arguments (default: ``sys.argv[1:]``).

    Returns:
        The exit status.
    """
    previous = {}
    for signum in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if signum is not None:
            with contextlib.suppress(ValueError, OSError):  # ValueError: not the main thread
                previous[signum] = signal.signal(signum, _terminate)
    shown = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        status = main(argv)
    except ExopinError as exc:
        _error_line(str(exc))
        return EXIT_USER_ERROR
    except Terminated as exc:
        _error_line(f"terminated by {signal.Signals(exc.signum).name}")
        return 128 + exc.signum
    except KeyboardInterrupt:
        _error_line("interrupted")
        return EXIT_INTERRUPTED
    except OSError as exc:
        if not is_path_error(exc):
            raise
        _error_line(describe_path_error(exc))
        return EXIT_USER_ERROR
    except SystemExit as exc:
        if exc.code is None or isinstance(exc.code, int):
            return int(exc.code or 0)
        raise
    finally:
        warnings.showwarning = shown
        for signum, handler in previous.items():
            with contextlib.suppress(ValueError, OSError, TypeError):
                signal.signal(signum, handler)
    return int(status or 0)


def run(
    main: Callable[[Sequence[str] | None], int | None], argv: Sequence[str] | None = None
) -> NoReturn:
    """:func:`execute` ``main``, then exit with its status (what every script calls)."""
    sys.exit(execute(main, argv))


def _error_line(message: str) -> None:
    print(f"error: {' '.join(str(message).split())}", file=sys.stderr)


#: The errors of an OSError that are about its path, not a bug.
PATH_ERRNOS = frozenset(
    getattr(errno, name)
    for name in (
        "EACCES", "EPERM", "EROFS", "ENOSPC", "EDQUOT", "ENOTDIR", "EISDIR", "EEXIST",
        "ENOENT", "ENAMETOOLONG", "ETXTBSY", "EBUSY", "ELOOP", "EXDEV", "EMLINK",
    )
    if hasattr(errno, name)
)  # fmt: skip


def is_path_error(exc: OSError) -> bool:
    """Whether ``exc`` is about a path the user gave (so one line, not a traceback)."""
    return exc.errno in PATH_ERRNOS or (exc.filename is not None and exc.errno is not None)


def describe_path_error(exc: OSError) -> str:
    """One line for an OSError about a path: what happened, to which path, what to do."""
    what = exc.strerror or type(exc).__name__
    where = "" if exc.filename is None else f": {os.fsdecode(exc.filename)!r}"
    if exc.filename2 is not None:
        where += f" -> {os.fsdecode(exc.filename2)!r}"
    return (
        f"{what}{where}; check that the path exists, is of the right kind (a file or a folder) "
        "and can be written, or choose another"
    )


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP arrived (raised by :func:`execute`'s handler in the main thread).

    Attributes:
        signum: the signal's number.
    """

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = int(signum)


def _terminate(signum, frame) -> None:
    signal.signal(signum, signal.SIG_IGN)  # a second signal must not interrupt the shutdown
    raise Terminated(signum)


_PACKAGE_DIR = str(Path(__file__).resolve().parents[1])


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Print exopin's warnings as one ``warning: ...`` line; others as Python does."""
    if str(Path(filename).resolve()).startswith(_PACKAGE_DIR) or "scripts" in Path(filename).parts:
        text = " ".join(str(message).split())
        print(f"warning: {text}", file=sys.stderr if file is None else file)
        return
    _PYTHON_SHOWWARNING(message, category, filename, lineno, file, line)


_PYTHON_SHOWWARNING = warnings.showwarning


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it onto ``path`` only if the block succeeds.

    The temporary file keeps ``path``'s suffix (numpy's ``savez`` and matplotlib's ``savefig``
    choose their format from it). On an exception the temporary file is removed and ``path`` is
    left as it was.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(
        prefix=f".{target.stem}.", suffix=target.suffix, dir=target.parent
    )
    os.close(fd)
    tmp = Path(tmp_name)
    umask = os.umask(0)  # mkstemp makes the file private (0600); outputs get the usual mode
    os.umask(umask)
    tmp.chmod(0o666 & ~umask)
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def check_output_dir(
    path: str | os.PathLike[str], create: bool = True, option: str = "--out"
) -> Path:
    """Check that output folder ``path`` can be written, before any work; create it if asked.

    The check writes (and removes) a probe file: permission bits say nothing to root, and a
    read-only mount or an immutable folder refuses root too. Without ``create``, a folder that
    does not exist yet is not made: its nearest existing ancestor must be a folder that can be
    written, so a refused run leaves nothing behind.

    Args:
        path: the output folder.
        create: make ``path`` (and its parents) now.
        option: the option that named it, for the message.

    Raises:
        OutputError: ``path`` is a file, or sits under one, or cannot be written.
    """
    from exopin.errors import OutputError

    target = Path(path)
    if str(path) == "":
        raise OutputError(f"{option} is empty; give a folder")
    if target.exists() and not target.is_dir():
        raise OutputError(f"output directory {str(target)!r} is a file; give a folder ({option})")
    try:
        if create:
            target.mkdir(parents=True, exist_ok=True)
            probe = target
        else:
            probe = _existing_ancestor(target, option, "directory")
        _probe_write(probe)
    except OSError as exc:
        if isinstance(exc, OutputError):
            raise
        raise OutputError(
            f"output directory {str(target)!r} cannot be written ({exc.strerror or exc}); "
            f"choose another {option}"
        ) from exc
    return target


def check_output_file(path: str | os.PathLike[str], option: str = "--out") -> Path:
    """Check that output file ``path`` can be written atomically, before any work; write nothing.

    :func:`atomic_path` writes a temporary file beside ``path`` and renames it onto ``path``, so
    what must be writable is ``path``'s folder (or, if that does not exist yet, its nearest
    existing ancestor, in which the folders will be made); a probe file is written there and
    removed. An existing ``path`` must be a regular file that can be opened for writing (not a
    folder, a device such as ``/dev/null``, a pipe, or an immutable file).

    Args:
        path: the output file.
        option: the option that named it, for the message.

    Returns:
        ``path`` as a Path.

    Raises:
        OutputError: ``path`` is a folder or not a regular file, sits under a file, or cannot be
            written.
    """
    from exopin.errors import OutputError

    target = Path(path)
    if str(path) == "" or target.name in ("", ".", ".."):
        raise OutputError(f"{option} {str(path)!r} is not a file name; give a file")
    if target.is_dir():
        raise OutputError(f"output file {str(target)!r} ({option}) is a folder; give a file name")
    if (target.exists() or target.is_symlink()) and not target.is_file():
        raise OutputError(
            f"output file {str(target)!r} ({option}) exists and is not a regular file; "
            "give another name"
        )
    try:
        _probe_write(_existing_ancestor(target.parent, option, "file", target))
        if target.is_file():
            with open(target, "ab"):  # opens for writing, changes nothing
                pass
    except OSError as exc:
        if isinstance(exc, OutputError):
            raise
        raise OutputError(
            f"output file {str(target)!r} cannot be written ({exc.strerror or exc}); "
            f"choose another {option}"
        ) from exc
    return target


def _existing_ancestor(path: Path, option: str, kind: str, shown: Path | None = None) -> Path:
    """The nearest existing ancestor of ``path`` (itself included); it must be a folder.

    ``shown`` is the output named in the message (default ``path``).

    Raises:
        OutputError: that ancestor is a file (the output would sit under a file).
    """
    from exopin.errors import OutputError

    here = Path(os.path.abspath(path))
    while not here.exists() and here != here.parent:
        here = here.parent
    if not here.is_dir():
        raise OutputError(
            f"output {kind} {str(shown or path)!r} ({option}) cannot be made: {str(here)!r} is "
            "a file, not a folder"
        )
    return here


def _probe_write(folder: Path) -> None:
    """Create and remove a file in ``folder``; OSError if that is refused."""
    with tempfile.NamedTemporaryFile(dir=folder, prefix=".write-check."):
        pass
