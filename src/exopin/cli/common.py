"""What every command-line script shares: one-line errors, atomic output files, ``--config``.

A script's ``main(argv)`` raises :class:`~exopin.errors.ExopinError` for anything a user did wrong;
:func:`run` prints that message on one line (``error: ...``) to stderr and exits with status 2, with
no traceback. Outputs are written through :func:`atomic_path`, so that a failure never leaves a
half-written file behind.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from exopin.errors import ExopinError

#: Exit status of a script stopped by a user error.
EXIT_USER_ERROR = 2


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
        "--config", action="append", metavar="FILE.toml", help=f"{help} (repeat: merged in order)"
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


def run(
    main: Callable[[Sequence[str] | None], int | None], argv: Sequence[str] | None = None
) -> None:
    """Run a script's ``main`` and turn exopin errors into one line and a non-zero exit.

    SIGTERM (and SIGHUP) raise :class:`Terminated`, a KeyboardInterrupt, in the main thread, so
    that every ``with`` block unwinds as for Ctrl-C: the process pools stop and terminate their
    workers (:func:`exopin.simulation.comparison.worker_pool`, :mod:`exopin.studies.executor`), no
    worker is left behind holding the caller's stdout, and the exit status is 128 + the signal.
    exopin's own warnings are printed as one ``warning: ...`` line each.

    Args:
        main: the script's entry point; returns an exit status or None (0).
        argv: arguments (default: ``sys.argv[1:]``).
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
        message = " ".join(str(exc).split())
        print(f"error: {message}", file=sys.stderr)
        sys.exit(EXIT_USER_ERROR)
    except Terminated as exc:
        print(f"error: terminated by {signal.Signals(exc.signum).name}", file=sys.stderr)
        sys.exit(128 + exc.signum)
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        sys.exit(130)
    finally:
        warnings.showwarning = shown
        for signum, handler in previous.items():
            with contextlib.suppress(ValueError, OSError, TypeError):
                signal.signal(signum, handler)
    sys.exit(status or 0)


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP arrived (raised by :func:`run`'s handler in the main thread).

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
