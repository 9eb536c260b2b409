#!/usr/bin/env python
"""Measure what exopin costs on this machine; print a table, and write it for the docs.

The command ``exopin benchmark`` from a source checkout (the same options and outputs).
Help and examples: ``python scripts/benchmark.py --help``, module
:mod:`exopin.cli.cmd_benchmark`.
"""

from exopin.cli.cmd_benchmark import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
