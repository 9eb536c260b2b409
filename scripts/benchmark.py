#!/usr/bin/env python
"""Measure what exopin costs on this machine; print a table, and write it for the docs.

In one run, against a bare reference loop (Pinocchio ABA + RK4 at 1 ms under PD plus gravity,
written as plainly as possible) timed in the same process:

1. the cost of one control step of each controller, the observer and the patient model (µs);
2. wall seconds per simulated second of each full closed loop (a single run), and their ratio to
   the bare loop;
3. the batched closed loop: wall seconds per world and simulated second of batches of
   B = 1, 8, 64, 256 IMP-ASMC runs on different sampled plants and patients, and the memory a
   run of a batch holds; the cost of one ABA of B different plants (a loop of pinocchio.aba, and
   pinocchio.abaInParallel, which can only take one model for all);
4. the throughput of the robustness study (simulated seconds per wall second) on 1 and 2
   workers, and the wall time of a 512-simulation tuning of one controller;
5. the impedance design time and the wall time of the paper reproduction.

``--json FILE`` writes every figure; ``--gallery viz`` writes viz/performance.md (the README's
performance table, with the issue's targets; recorded in viz/provenance.json). ``--quick`` skips
the study, the tuning, the design and the reproduction (a minute instead of several).

Example:
    python scripts/benchmark.py --json results/benchmark.json --gallery viz
"""

from exopin.cli.cmd_benchmark import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
