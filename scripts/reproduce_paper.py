#!/usr/bin/env python
"""Reproduce the paper's experiment: all seven controllers on both trajectories, figures, Table 2.

The command ``exopin reproduce`` from a source checkout (the same options and outputs).
Help and examples: ``python scripts/reproduce_paper.py --help``, module
:mod:`exopin.cli.cmd_reproduce`.
"""

from exopin.cli.cmd_reproduce import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
