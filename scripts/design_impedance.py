#!/usr/bin/env python
"""Design a certified variable impedance (Theorem 2 of the paper) and save it as .npz.

The command ``exopin design`` from a source checkout (the same options and outputs).
Help and examples: ``python scripts/design_impedance.py --help``, module
:mod:`exopin.cli.cmd_design`.
"""

from exopin.cli.cmd_design import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
