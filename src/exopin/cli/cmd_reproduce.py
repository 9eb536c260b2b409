"""Reproduce the paper's experiment: all seven controllers on both trajectories, figures, Table 2.

Writes DIR/natural/ and DIR/second/ (metrics.json, logs, figures: Fig 3-6 on the natural gait,
Fig 7 on the second), DIR/report.md, and the compact outputs the README includes: DIR/table2.md
(the average errors of IMP-ASMC, IMP-SMC, IMP-CTC and ASTSM), DIR/paper_natural.md and
DIR/paper_second.md (the README's table of each gait), DIR/paper_verdicts.md (the verdicts of
both gaits and the numbers they rest on) and DIR/paper_metrics.json (every metric, rounded); with
--gallery viz also into viz/, where they are committed (CI regenerates them and compares). Prints
the verdict on each of the paper's claims.

``--kernel-spread KERNELS --gallery viz`` measures instead how far those numbers move with the
BLAS kernels of this machine (exopin.studies.reproducibility) and writes viz/kernel_spread.md.

Examples:
    exopin reproduce --out results/paper --seed 1
    exopin reproduce --out results/paper --gallery viz   # then python scripts/sync_readme.py
    exopin reproduce --kernel-spread Sandybridge,Nehalem,Prescott --gallery viz

From a source checkout, ``python scripts/reproduce_paper.py ...`` takes the same options.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from exopin.cli import common
from exopin.cli.common import Parser, add_batch_option, add_config_option, add_workers_option

VERB = "reproduce"


def parser() -> argparse.ArgumentParser:
    """The options of ``exopin reproduce``."""
    p = Parser(VERB, __doc__)
    add_config_option(p)
    p.add_argument("--seed", type=int, help="the seed (default: the config's, 1)")
    p.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulated time per run [s] (default: the config's, 10)",
    )
    p.add_argument("--out", default="results/paper", type=common.not_empty, help="output directory")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument(
        "--gallery",
        type=common.not_empty,
        metavar="DIR",
        help="also write the compact outputs (the README's tables and verdicts, "
        "paper_metrics.json) into this folder, e.g. viz (default: none)",
    )
    add_workers_option(p)
    add_batch_option(
        p, 7, "controllers one closed loop advances together (7: one batch per trajectory; the "
        "results do not depend on it)"
    )  # fmt: skip
    p.add_argument(
        "--kernel-spread",
        metavar="KERNELS",
        type=common.not_empty,
        help="a job of its own: reproduce again under each OpenBLAS kernel of this "
        "comma-separated list (OPENBLAS_CORETYPE, e.g. Sandybridge,Nehalem,Prescott: kernels "
        "this processor can run), each with the impedance design solved again, compare each "
        "number with the --gallery folder's files (which it needs) and write "
        "GALLERY/kernel_spread.md (default: none, the reproduction itself)",
    )
    return p


def _check_outputs(args: argparse.Namespace) -> None:
    """Every output is checked before the runs: DIR, DIR/natural, DIR/second, DIR/report.md."""
    from exopin.cli.common import check_output_dir, check_output_file
    from exopin.studies.paper import GALLERY_FILES

    out = check_output_dir(args.out, create=False)
    for trajectory in ("natural", "second"):
        check_output_dir(out / trajectory, create=False)
    check_output_file(out / "report.md")
    folders = [(out, "--out")] + ([(args.gallery, "--gallery")] if args.gallery else [])
    for folder, option in folders:
        check_output_dir(folder, create=False, option=option)
        for name in GALLERY_FILES:
            check_output_file(Path(folder) / name, option)


def _kernel_spread(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``exopin reproduce --kernel-spread``: each kernel's reproduction against the gallery's."""
    from exopin.cli.common import check_output_file, write_text_atomic
    from exopin.reports.environment import numerical_environment
    from exopin.reports.readme import REPRODUCTION_RTOL, provenance, record_provenance
    from exopin.studies.paper import GALLERY_FILES
    from exopin.studies.reproducibility import SPREAD_FILE, kernel_spread, spread_markdown

    if not args.gallery:
        raise common.UsageError(
            "--kernel-spread compares with the committed files: give --gallery (e.g. viz)"
        )
    kernels = [k.strip() for k in args.kernel_spread.split(",") if k.strip()]
    if not kernels:
        raise common.UsageError(
            f"--kernel-spread {args.kernel_spread!r} names no OpenBLAS kernel: give them "
            "comma-separated, e.g. Sandybridge,Nehalem,Prescott"
        )
    gallery = Path(args.gallery)
    missing = [name for name in GALLERY_FILES if not (gallery / name).is_file()]
    if missing:
        raise common.UsageError(
            f"{gallery} has no {missing[0]}: write it first (exopin reproduce --gallery {gallery})"
        )
    check_output_file(gallery / SPREAD_FILE, "--gallery")
    options = [*(f"--config={c}" for c in args.config or ())]
    options += [f"--seed={args.seed}"] if args.seed is not None else []
    options += [f"--duration={args.duration}"] if args.duration is not None else []
    rows = []
    for kernel in kernels:
        row = kernel_spread(kernel, gallery, options)
        rows.append(row)
        print(f"{kernel} ({row['blas']}): {row['numbers_differing']} numbers differ, at most "
              f"{row['largest_relative_difference']:.2%} beyond the printed precision; "
              f"{len(row['text_differences'])} lines of text differ")  # fmt: skip
        for line in row["worst"] + row["text_differences"][:5]:
            print(f"  {line}")
    worst = max((row["largest_relative_difference"] for row in rows), default=0.0)
    print(f"largest: {worst:.2%}; a check on another machine allows {REPRODUCTION_RTOL:.0%}")
    origin = provenance(argv)
    text = spread_markdown(rows, numerical_environment()["blas"], origin["command"])
    write_text_atomic(gallery / SPREAD_FILE, text)
    record_provenance(gallery, [SPREAD_FILE], origin)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``exopin reproduce``: the options, the outputs and the configuration are checked first."""
    args = parser().parse_args(argv)
    if args.kernel_spread:
        return _kernel_spread(args, sys.argv if argv is None else ["exopin", *argv])
    _check_outputs(args)
    from tqdm import tqdm

    from exopin.cli.common import load_config_or_print
    from exopin.io.config import PAPER_LAW_CONFIG
    from exopin.simulation.comparison import stop_lines
    from exopin.studies.paper import TRAJECTORIES, check_duration, reproduce

    config = load_config_or_print(  # the paper's law (no ASMC anti-windup) unless a --config
        args,  # says otherwise
        {"scenario.seed": args.seed, "scenario.duration": args.duration},
        first=[PAPER_LAW_CONFIG],
    )
    if config is None:  # --print-config: printed, no work
        return 0
    from exopin.simulation.resources import check_comparison

    check_comparison(config, 14, args.workers, what="the reproduction")  # before any run
    check_duration(config)  # before the progress bar
    start = time.perf_counter()
    with tqdm(total=14, desc="runs", unit="run", file=sys.stderr) as bar:
        report = reproduce(
            config,
            args.out,
            plots=not args.no_plots,
            workers=args.workers,
            gallery=args.gallery,
            batch=args.batch,
            progress=lambda name: (bar.set_postfix_str(name), bar.update()),
        )
    if args.gallery:
        from exopin.reports.readme import provenance, record_provenance
        from exopin.studies.paper import GALLERY_FILES

        # The compact files are compared by CI, bit for bit where the numerical environment is
        # the one recorded here (tests/test_readme.py); Fig 4 is not compared: its source is
        # recorded.
        names = list(GALLERY_FILES) + ([] if args.no_plots else ["fig4_observer.png"])
        record_provenance(args.gallery, names, provenance(sys.argv))
    for trajectory in TRAJECTORIES:  # every safety stop, and what it does to the metrics
        results = json.loads((Path(args.out) / trajectory / "metrics.json").read_text())
        for line in stop_lines(results, label=trajectory):
            print(line, file=sys.stderr)
    print(report)
    print(f"wrote {args.out} in {time.perf_counter() - start:.1f} s")
    return 0
