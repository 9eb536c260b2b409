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

--gallery DIR also writes the README's table of the design into DIR/impedance_<conditions>.md
(targets and design of K_d per joint, the certificate's margins; no timings), and with --benchmark
the table of the design times into DIR/impedance_benchmark.md, each recorded with its provenance
in DIR/provenance.json:

    python scripts/design_impedance.py --gallery viz
    python scripts/design_impedance.py --conditions paper --out results/paper.npz --gallery viz
    python scripts/design_impedance.py --benchmark --gallery viz
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from exopin.cli.common import add_config_option, load_config_or_print, run
from exopin.errors import ConfigError, UncertifiedImpedance
from exopin.impedance.search import design_impedance
from exopin.impedance.settings import parse_impedance_table
from exopin.impedance.timing import benchmark_design, format_benchmark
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
    p.add_argument(
        "--gallery",
        help="also write the README's Markdown table (impedance_<conditions>.md, or with "
        "--benchmark impedance_benchmark.md) into this folder, e.g. viz",
    )
    return p


#: The design-time targets of the 200-point 3×3 design [s]: at a fixed α, and with the α search.
TIME_TARGETS = {"grid": 200, "fixed_total_s": 0.5, "auto_total_s": 2.0}


def _gallery_name(args: argparse.Namespace, conditions: str = "corrected") -> str:
    return "impedance_benchmark.md" if args.benchmark else f"impedance_{conditions}.md"


def _write_gallery(folder: str, name: str, text: str) -> Path:
    """Write ``text`` atomically into the gallery and record where it came from."""
    import sys

    from exopin.cli.common import write_text_atomic
    from exopin.reports.readme import provenance, record_provenance

    path = Path(folder) / name
    write_text_atomic(path, text)
    record_provenance(folder, [name], provenance(sys.argv))
    return path


def design_markdown(design) -> str:
    """The README's table of a certified design: K_d per joint, the certificate's margins."""
    import numpy as np

    from exopin.impedance.certificate import dense_phase
    from exopin.impedance.conditions import CONDITIONS

    c = design.certificate
    phase = dense_phase(design.grid, design.dense_factor)
    designed = design.profile.evaluate_phase(phase, design.period).Kd
    lines = [
        "Written by `scripts/design_impedance.py --gallery` (conditions "
        f"{design.conditions}, structure {design.structure}, grid {design.grid}, T = "
        f"{design.period:g} s): do not edit.",
        "",
        "| joint | K_d target, min–max [N·m/rad] | K_d designed, min–max [N·m/rad] |",
        "|---|---|---|",
    ]
    target = design.targets.sample(phase)["K_d"] if design.targets is not None else None
    for j, joint in enumerate(design.joint_names):
        d = designed[:, j, j]
        cell = "—" if target is None else f"{target[:, j, j].min():.4g}–{target[:, j, j].max():.4g}"
        lines.append(f"| {joint.replace('_', ' ')} | {cell} | {np.min(d):.4g}–{np.max(d):.4g} |")
    r = c.required
    lines += [
        "",
        f"| condition (α = {c.alpha:.4g} 1/s, {c.n_dense}-point grid) | margin | required | "
        "binds at [% of the cycle] |",
        "|---|---:|---:|---:|",
    ]
    units = ("N·m·s/rad", "N·m/(rad·s)", "N·m/rad")
    for cond, margin, need, at, unit in zip(
        CONDITIONS["corrected"],
        (c.margin_32, c.margin_33, c.margin_mu),
        (r.eps_32, r.eps_33, r.mu_min),
        (c.phase_32, c.phase_33, c.phase_mu),
        units,
        strict=True,
    ):
        lines.append(
            f"| {cond.label} {cond.formula} | {margin:.4g} {unit} | {need:g} | {100 * at:.0f} |"
        )
    for cond, margin, need, at, unit in zip(
        CONDITIONS["paper"],
        (c.paper_margin_32, c.paper_margin_33),
        (r.eps_32, r.eps_33),
        (c.paper_phase_32, c.paper_phase_33),
        units[:2],
        strict=True,
    ):
        lines.append(
            f"| paper {cond.label} {cond.formula} | {margin:.4g} {unit} | {need:g} | "
            f"{100 * at:.0f} |"
        )
    lines += [
        "",
        f"Floquet spectral radius {c.floquet_radius:.2g} ("
        + ("stable" if c.floquet_ok else "UNSTABLE")
        + "); smallest eigenvalues over the cycle: "
        + ", ".join(f"{k} {v:.4g}" for k, v in c.min_eig.items())
        + "; "
        + ("certified" if c.certified else "NOT certified")
        + " (corrected conditions with their margins and Floquet radius < 1); the paper's "
        + ("conditions hold with the same margins." if c.paper_ok else "conditions fail."),
    ]
    return "\n".join(lines) + "\n"


def benchmark_markdown(rows: list[dict]) -> str:
    """The README's table of the design times, and whether the 200-point targets are met."""
    import os

    lines = [
        "Written by `scripts/design_impedance.py --benchmark --gallery` (the 3×3 default targets; "
        f"seconds, wall clock on "
        f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the end; "
        '"auto α" includes the certificate): do not edit.',
        "",
        "| structure | grid | build | compile | solve | certify | fixed α total | auto α total "
        "(solves) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['structure']} | {r['grid']} | {r['build_s']:.3f} | {r['compile_s']:.3f} | "
            f"{r['solve_s']:.3f} | {r['certify_s']:.3f} | {r['fixed_total_s']:.3f} | "
            f"{r.get('auto_total_s', float('nan')):.3f} ({r.get('auto_solves', 0)}) |"
        )
    grid = TIME_TARGETS["grid"]
    verdicts = []
    for r in rows:
        if r["grid"] != grid or "auto_total_s" not in r:
            continue
        words = [
            f"{label} {r[key]:.2f} s: " + ("met" if r[key] < TIME_TARGETS[key] else "missed")
            for label, key in (("fixed α", "fixed_total_s"), ("auto α", "auto_total_s"))
        ]
        verdicts.append(f"{r['structure']} targets " + ", ".join(words))
    if verdicts:
        lines += [
            "",
            f"The {grid}-point targets (< {TIME_TARGETS['fixed_total_s']:g} s at a fixed α, "
            f"< {TIME_TARGETS['auto_total_s']:g} s with the α search): "
            + "; ".join(verdicts)
            + ".",
        ]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    from exopin.cli.common import check_output_file

    if not args.benchmark:  # the outputs are checked before the design, not after it
        check_output_file(args.out, "--out")
        if args.plot is not None:
            check_output_file(args.plot or Path(args.out).with_suffix(".png"), "--plot")
    if args.gallery is not None:
        from exopin.cli.common import check_output_dir
        from exopin.reports.readme import MANIFEST

        check_output_dir(args.gallery, create=False, option="--gallery")
        # the conditions may come from the configuration: either name may be written
        names = [_gallery_name(args, c) for c in ("corrected", "paper")]
        for name in (*dict.fromkeys(names), MANIFEST):
            check_output_file(Path(args.gallery) / name, "--gallery")
    if args.benchmark:
        rows = benchmark_design(structures=("diagonal", "full"))
        print(format_benchmark(rows))
        if args.gallery is not None:
            path = _write_gallery(args.gallery, _gallery_name(args), benchmark_markdown(rows))
            print(f"wrote {path}")
        return 0
    # The robot as the simulator builds it: the config's [robot] table (active joints, locked and
    # passive ones), with --urdf overriding its file.
    full = load_config_or_print(args)
    if full is None:  # --print-config: printed, no work
        return 0
    robot = build_robot(full, urdf=args.urdf)
    from exopin.model.roles import default_rules, print_assignments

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
    if args.gallery is not None:
        name = _gallery_name(args, design.conditions)
        print(f"wrote {_write_gallery(args.gallery, name, design_markdown(design))}")
    if args.plot is not None:
        from exopin.impedance.plot import save_design_figure

        path = Path(args.plot) if args.plot else out.with_suffix(".png")
        print(f"wrote {save_design_figure(design, path)}")
    return 0


if __name__ == "__main__":
    run(main)
