#!/usr/bin/env python
"""Monte Carlo robustness study: controllers over sampled plants, disturbances, noise and patients.

The command ``exopin robustness`` from a source checkout (the same options and outputs).
Help and examples: ``python scripts/robustness.py --help``, module
:mod:`exopin.cli.cmd_robustness`.
"""

from exopin.cli.cmd_robustness import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
