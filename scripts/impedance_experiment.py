#!/usr/bin/env python
"""Search for impedance profiles that the paper's Theorem-2 conditions accept and the corrected
ones reject, and test each by the exact Floquet criterion (see
exopin.impedance.condition_experiment).

--gallery DIR also writes the README's table into DIR/impedance_experiment.md (atomically, its
provenance recorded in DIR/provenance.json):

    python scripts/impedance_experiment.py --seed 0 --samples 2000 --gallery viz
"""

from exopin.cli.cmd_conditions import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
