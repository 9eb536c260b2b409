#!/usr/bin/env python
"""Tune every inner controller's gains the same way: one optimiser, one budget, one objective.

Each controller (asmc, smc, ctc, astsm; tuned on its impedance variant) gets the same Optuna TPE
sampler seed, the same number of trials and the same training samples; the best gains are then
evaluated on held-out samples. Writes the tuned gains as a configuration the simulator reads
(--out, TOML) and every trial to a JSON report beside it. See exopin.studies.tuning for the search
spaces and the objective's weights.

Examples:
    python scripts/tune.py                       # results/tuned_gains.toml
    python scripts/tune.py --force-shipped --out src/exopin/configs/tuned_gains.toml
    python scripts/tune.py --controller ctc --trials 10 --train-samples 2 --out /tmp/ctc.toml
    python scripts/simulate.py --config results/tuned_gains.toml
"""

from exopin.cli.cmd_tune import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
