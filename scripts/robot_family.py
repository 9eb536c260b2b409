#!/usr/bin/env python
"""Run every controller on every robot of exopin's robot family and write their table.

Each member of tests/data/family/family.toml runs as `scripts/simulate.py --urdf X --controller all
--duration 6` would, and the table (member × controller: worst steady RMS error, worst saturated
share, worst TV(τ)/s over RMS(τ), safety stop) and the acceptance verdict of exopin.studies.family
are written to OUT/family.md and OUT/family.json.

Example:
    python scripts/robot_family.py --out viz
"""

from exopin.cli.cmd_family import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
