#!/usr/bin/env python
"""Run exopin's controllers in closed loop on the perturbed plant with a patient in the cuffs.

The command ``exopin simulate`` from a source checkout (the same options and outputs).
Help and examples: ``python scripts/simulate.py --help``, module
:mod:`exopin.cli.cmd_simulate`.
"""

from exopin.cli.cmd_simulate import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
