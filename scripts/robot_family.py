#!/usr/bin/env python
"""Run every controller on every robot of exopin's robot family and write their table.

The command ``exopin family`` from a source checkout (the same options and outputs).
Help and examples: ``python scripts/robot_family.py --help``, module
:mod:`exopin.cli.cmd_family`.
"""

from exopin.cli.cmd_family import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
