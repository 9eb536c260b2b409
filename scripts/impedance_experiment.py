#!/usr/bin/env python
"""Impedance profiles that the paper's Theorem-2 conditions accept and the corrected ones reject.

The command ``exopin conditions`` from a source checkout (the same options and outputs).
Help and examples: ``python scripts/impedance_experiment.py --help``, module
:mod:`exopin.cli.cmd_conditions`.
"""

from exopin.cli.cmd_conditions import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
