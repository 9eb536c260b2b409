"""Design a certified variable impedance (Theorem 2 of the paper, METHOD §5) and save it as .npz.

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
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from exopin.cli import add_config_option, load_config_or_print, run
from exopin.errors import ConfigError, UncertifiedImpedance
from exopin.impedance.benchmark import benchmark_design, format_benchmark
from exopin.impedance.config import parse_impedance_table
from exopin.impedance.search import design_impedance
from exopin.scenario import build_robot


def _alpha(text: str) -> str | float:
    if text == "auto":
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--alpha must be 'auto' or a number, got {text!r}"
        ) from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"--alpha must be positive, got {text!r}")
    return value


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--urdf", default=None, help="robot URDF (joint names and n); default leg")
    add_config_option(p, "a TOML file: its [robot] and [impedance] tables are used")
    p.add_argument("--conditions", choices=("corrected", "paper"), default=None)
    p.add_argument("--alpha", type=_alpha, default=None, help="'auto' or a fixed α [1/s]")
    p.add_argument("--grid", type=int, default=None, help="design grid points (default 200)")
    p.add_argument("--period", type=float, default=None, help="gait period T [s] (default 1.1)")
    p.add_argument("--solver", default=None, help="cvxpy SDP solver (default CLARABEL)")
    p.add_argument("--structure", choices=("auto", "diagonal", "full"), default=None)
    p.add_argument("--out", default="results/impedance.npz", help="output .npz")
    p.add_argument(
        "--plot",
        nargs="?",
        const="",
        default=None,
        help="draw profiles vs targets (to PATH, default: --out with .png)",
    )
    p.add_argument("--benchmark", action="store_true", help="time grids 50/100/200/400 and exit")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    from exopin.cli import check_output_file

    if not args.benchmark:  # the outputs are checked before the design, not after it
        check_output_file(args.out, "--out")
        if args.plot is not None:
            check_output_file(args.plot or Path(args.out).with_suffix(".png"), "--plot")
    if args.benchmark:
        print(format_benchmark(benchmark_design(structures=("diagonal", "full"))))
        return 0
    # The robot as the simulator builds it: the config's [robot] table (active joints, locked and
    # passive ones), with --urdf overriding its file.
    full = load_config_or_print(args)
    if full is None:  # --print-config: printed, no work
        return 0
    robot = build_robot(full, urdf=args.urdf)
    from exopin.roles import default_rules, print_assignments

    print_assignments(full, robot)
    rules = default_rules(robot)  # each joint's default schedule by its role
    config = parse_impedance_table(full.get("impedance") or {}, robot.joint_names, rules)
    overrides = {
        k: v
        for k, v in (
            ("conditions", args.conditions),
            ("alpha", args.alpha),
            ("grid", args.grid),
            ("period", args.period),
            ("solver", args.solver),
            ("structure", args.structure),
        )
        if v is not None
    }
    s = replace(config.settings, **overrides)
    if s.grid < 8:
        raise ConfigError(f"--grid must be at least 8, got {s.grid}")
    design = design_impedance(
        config.targets, s.period, alpha=s.alpha, conditions=s.conditions, grid=s.grid,
        n_basis=s.knots, margins=s.margins, design_factor=s.design_factor,
        dense_factor=s.dense_factor, solver=s.solver, structure=s.structure,
    )  # fmt: skip
    print(design.report())
    if not design.certified:
        raise UncertifiedImpedance(
            "the design is not certified, nothing written: "
            + "; ".join(design.certificate.failures())
            + (
                ". Designs made with the paper's conditions must also pass the corrected ones"
                if s.conditions == "paper"
                else ""
            )
        )
    out = design.save(args.out)
    print(f"wrote {out}")
    if args.plot is not None:
        from exopin.impedance.plot import save_design_figure

        path = Path(args.plot) if args.plot else out.with_suffix(".png")
        print(f"wrote {save_design_figure(design, path)}")
    return 0


if __name__ == "__main__":
    run(main)
