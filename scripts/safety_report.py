#!/usr/bin/env python
"""Safe with a patient inside: measure what a clinical-engineering review asks, and print it.

The command ``exopin safety`` from a source checkout (the same options and outputs).
Help and examples: ``python scripts/safety_report.py --help``, module
:mod:`exopin.cli.cmd_safety`.
"""

from exopin.cli.cmd_safety import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
