#!/usr/bin/env python
"""Design a certified variable impedance (Theorem 2 of the paper) and save it as .npz.

The profiles M_d(φ), C_d(φ), K_d(φ) closest to the targets that the corrected conditions
(32')–(33')–(μ) certify (or the paper's (32)–(33) with --conditions paper), checked on a grid
10× finer than the design grid and by the exact Floquet test. Only a certified design is written.

Targets, bounds and settings come from the [impedance] table of a TOML file (--config):

    [impedance]
    period = 1.1              # gait period T [s]
    conditions = "corrected"  # or "paper"
    alpha = "auto"            # or a fixed α [1/s]
    grid = 200                # design grid
    knots = 20                # spline coefficients per profile
    dense_factor = 10         # certification grid factor (>= 10)
    design_factor = 2.0       # margin multiple asked on the design grid
    solver = "CLARABEL"
    structure = "auto"        # "auto", "diagonal" or "full"
    tolerance = 0.5           # relative band around the targets (or {M_d=.., C_d=.., K_d=..})
    weights = 1.0             # (or a table per profile)
    [impedance.margins]       # eps_32 [N·m·s/rad], eps_33 [N·m/(rad·s)], mu_min [N·m/rad]
    eps_32 = 0.5
    eps_33 = 5.0
    mu_min = 5.0
    [impedance.bounds]        # [lower, upper] eigenvalues at every phase
    K_d = [5.0, 3000.0]
    [impedance.joints.knee_flexion]   # per joint: a number or {phase = [...], value = [...]}
    K_d = { phase = [0.0, 0.45, 0.6, 0.75], value = [350.0, 350.0, 80.0, 80.0] }
    [impedance.matrices]      # or full n×n matrices (constant, or {phase, value})
    C_d = [[30.0, 2.0, 0.0], [2.0, 25.0, 0.0], [0.0, 0.0, 40.0]]

Phase φ = 0 at heel strike; stance ≈ 0–60 %, swing ≈ 60–100 %. Joints without an entry use the
default schedule of their name (stiff in stance, compliant in swing; see exopin.impedance.targets).
Command-line options override the file.

--gallery DIR also writes the README's table of the design into DIR/impedance_<conditions>.md
(targets and design of K_d per joint, the certificate's margins; no timings), and with --benchmark
the table of the design times into DIR/impedance_benchmark.md, each recorded with its provenance
in DIR/provenance.json:

    python scripts/design_impedance.py --gallery viz
    python scripts/design_impedance.py --conditions paper --out results/paper.npz --gallery viz
    python scripts/design_impedance.py --benchmark --gallery viz
"""

from exopin.cli.cmd_design import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
