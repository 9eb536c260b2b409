#!/usr/bin/env python
"""Monte Carlo robustness study: controllers over sampled plants, disturbances, noise and patients.

Every sample perturbs the true plant within ±X (--uncertainty) and draws the disturbance, the
sensor noise and the patient (amplitude, lag, cuff stiffness) from seeded distributions
(exopin.studies.sampling); every controller runs on the same samples, on each trajectory. Results go
to --out: runs.jsonl (journal: an interrupted study resumes where it stopped), samples.csv (per
sample, run and joint), summary.json (statistics, paired comparisons with intervals, verdicts),
table.md and box plots.

The journal records the inputs of its runs (the URDF's and trajectory files' contents, the merged
configuration, the impedance, the seed, the code version): rerunning into the same --out resumes
only if they are the same (more samples, controllers or trajectories extend the study), and
otherwise refuses, naming what changed; --fresh starts again, keeping the old journal as
runs.old.jsonl. A trajectory or controller given twice is refused.

Examples:
    python scripts/robustness.py --samples 100 --out results/robustness
    python scripts/robustness.py --controller imp-asmc,asmc --samples 20 --duration 4 --workers 2
    python scripts/robustness.py --samples 100 --scheduler tcp://127.0.0.1:8786   # Dask cluster
    python scripts/robustness.py --samples 10 --scheduler local --workers 2     # local Dask
"""

from exopin.cli.cmd_robustness import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
