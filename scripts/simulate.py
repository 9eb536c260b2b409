#!/usr/bin/env python
"""Run exopin's controllers in closed loop on the perturbed plant with a patient in the cuffs.

Examples:
    python scripts/simulate.py                              # every controller, shipped defaults
    python scripts/simulate.py --controller imp-asmc,asmc --trajectory second --seed 3
    python scripts/simulate.py --config my_scenario.toml --out results/mine
    python scripts/simulate.py --controller imp-asmc,asmc --viz     # watch them in the browser
    python scripts/simulate.py --controller imp-asmc --record gait.html --viz-speed 0.5
"""

from exopin.cli.cmd_simulate import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
