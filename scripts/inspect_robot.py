#!/usr/bin/env python
"""Inspect an exoskeleton before simulating it: what each joint is and what the gait asks of it.

The command ``exopin inspect`` from a source checkout (the same options and outputs).
Help and examples: ``python scripts/inspect_robot.py --help``, module
:mod:`exopin.cli.cmd_inspect`.
"""

from exopin.cli.cmd_inspect import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
