"""The ``exopin`` command: ``exopin <command> [options]`` runs one of exopin's commands.

Each command is a module ``exopin.cli.cmd_<command>`` (``parser()`` and ``main(argv)``); from a
source checkout, the scripts in ``scripts/`` are the same commands (``python scripts/simulate.py``
is ``exopin simulate``). :func:`main` is the console script (``exopin = exopin.cli.main:main``)
and ``python -m exopin``.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

from exopin.cli.common import EXIT_USER_ERROR, UsageError, execute

#: Every command: its module and what it does, in one line (``exopin --help``).
COMMANDS: dict[str, tuple[str, str]] = {
    "simulate": ("cmd_simulate", "run controllers in closed loop; metrics, figures, --viz"),
    "design": ("cmd_design", "design a certified variable impedance (Theorem 2) as .npz"),
    "reproduce": ("cmd_reproduce", "reproduce the paper: 7 controllers, 2 gaits, Table 2"),
    "robustness": ("cmd_robustness", "Monte Carlo study over sampled plants and patients"),
    "tune": ("cmd_tune", "tune every inner controller's gains the same way (Optuna)"),
    "inspect": ("cmd_inspect", "inspect an exoskeleton's joints; propose its configuration"),
    "safety": ("cmd_safety", "the safety report: stops, a resisting patient, energy tanks"),
    "benchmark": ("cmd_benchmark", "measure what exopin costs on this machine"),
    "gallery": ("cmd_gallery", "regenerate viz/: figures, animation, the studies' tables"),
    "family": ("cmd_family", "run every controller on every robot of the robot family"),
    "conditions": ("cmd_conditions", "the paper's vs the corrected Theorem-2 conditions"),
}
#: The script of a source checkout that runs each command.
SCRIPTS = {
    "simulate": "simulate.py",
    "design": "design_impedance.py",
    "reproduce": "reproduce_paper.py",
    "robustness": "robustness.py",
    "tune": "tune.py",
    "inspect": "inspect_robot.py",
    "safety": "safety_report.py",
    "benchmark": "benchmark.py",
    "gallery": "make_gallery.py",
    "family": "robot_family.py",
    "conditions": "impedance_experiment.py",
}


def usage() -> str:
    """The text of ``exopin --help``: the commands, one line each."""
    width = max(map(len, COMMANDS))
    lines = [
        "usage: exopin <command> [options]    (exopin <command> --help: its options)",
        "",
        "exopin: design and test controllers of gait-rehabilitation exoskeletons in simulation.",
        "",
        "commands:",
        *(f"  {verb:<{width}}  {about}" for verb, (_, about) in COMMANDS.items()),
        "",
        "options:",
        f"  {'-h, --help':<{width}}  show this help and exit",
        f"  {'--version':<{width}}  print exopin's version and exit",
        "",
        "From a source checkout, python scripts/<script>.py runs the same commands",
        "(python scripts/simulate.py is exopin simulate).",
    ]
    return "\n".join(lines)


def command_module(verb: str):
    """The module of command ``verb`` (``exopin.cli.cmd_<verb>``).

    Raises:
        UsageError: no such command.
    """
    if verb not in COMMANDS:
        raise UsageError(
            f"unknown command {verb!r}; choose from {', '.join(COMMANDS)}; see exopin --help"
        )
    return importlib.import_module(f"exopin.cli.{COMMANDS[verb][0]}")


def dispatch(argv: Sequence[str] | None = None) -> int:
    """Run ``exopin ARGV``: the command's ``main`` with the rest of the arguments."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args:  # a usage error: the help goes to stderr, stdout stays empty
        print(usage(), file=sys.stderr)
        return EXIT_USER_ERROR
    first = args[0]
    if first in ("-h", "--help"):
        print(usage())
        return 0
    if first == "--version":
        import exopin

        print(f"exopin {exopin.__version__}")
        return 0
    if first.startswith("-"):
        raise UsageError(f"unknown option {first!r} before the command; see exopin --help")
    return command_module(first).main(args[1:])


def main(argv: Sequence[str] | None = None) -> int:
    """The ``exopin`` command: run a command; a user's error is one ``error:`` line and status 2.

    Args:
        argv: the arguments after ``exopin`` (default: ``sys.argv[1:]``).

    Returns:
        The exit status (0, 2 for a user's error, 130 after Ctrl-C).
    """
    return execute(dispatch, argv)
