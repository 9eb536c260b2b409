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
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from exopin.errors import ExopinError

#: Exit status of a script stopped by a user error.
EXIT_USER_ERROR = 2


def add_config_option(
    parser: argparse.ArgumentParser,
    help: str = "a TOML file merged over the shipped defaults",
) -> None:
    """Add ``--config FILE.toml``, repeatable: the files are merged in order (a later one wins).

    The value is the list of files (None without the option), as :func:`exopin.config.load_config`
    takes it.
    """
    parser.add_argument(
        "--config", action="append", metavar="FILE.toml", help=f"{help} (repeat: merged in order)"
    )


def run(
    main: Callable[[Sequence[str] | None], int | None], argv: Sequence[str] | None = None
) -> None:
    """Run a script's ``main`` and turn exopin errors into one line and a non-zero exit.

    Args:
        main: the script's entry point; returns an exit status or None (0).
        argv: arguments (default: ``sys.argv[1:]``).
    """
    try:
        status = main(argv)
    except ExopinError as exc:
        message = " ".join(str(exc).split())
        print(f"error: {message}", file=sys.stderr)
        sys.exit(EXIT_USER_ERROR)
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        sys.exit(130)
    sys.exit(status or 0)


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


def check_output_dir(path: str | os.PathLike[str]) -> Path:
    """Create output folder ``path`` if needed and check it can be written, before any work.

    Raises:
        OutputError: ``path`` is a file, or sits under one, or cannot be written.
    """
    from exopin.errors import OutputError

    target = Path(path)
    if target.exists() and not target.is_dir():
        raise OutputError(f"output directory {str(target)!r} is a file; give a folder")
    try:
        target.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=target, prefix=".write-check."):
            pass
    except OSError as exc:
        raise OutputError(
            f"output directory {str(target)!r} cannot be written ({exc.strerror or exc}); "
            "choose another --out"
        ) from exc
    return target
