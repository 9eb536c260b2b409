#!/usr/bin/env python
"""Reproduce the paper's experiment: all seven controllers on both trajectories, figures, Table 2.

Writes DIR/natural/ and DIR/second/ (metrics.json, logs, figures: Fig 3-6 on the natural gait,
Fig 7 on the second), DIR/report.md, and the compact outputs the README includes: DIR/table2.md
(the average errors of IMP-ASMC, IMP-SMC, IMP-CTC and ASTSM), DIR/paper_natural.md and
DIR/paper_second.md (the README's table of each gait), DIR/paper_verdicts.md (the verdicts of
both gaits and the numbers they rest on) and DIR/paper_metrics.json (every metric, rounded); with
--gallery viz also into viz/, where they are committed (CI regenerates them and compares). Prints
the verdict on each of the paper's claims.

Examples:
    python scripts/reproduce_paper.py --out results/paper --seed 1
    python scripts/reproduce_paper.py --out results/paper --gallery viz   # then sync_readme.py
"""

from exopin.cli.cmd_reproduce import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
