"""Reproduce the paper's experiment: all seven controllers on both trajectories, figures, Table 2.

Writes DIR/natural/ and DIR/second/ (metrics.json, logs, figures: Fig 3-6 on the natural gait,
Fig 7 on the second), DIR/report.md, and the compact outputs the README includes: DIR/table2.md
(the average errors of IMP-ASMC, IMP-SMC, IMP-CTC and ASTSM), DIR/paper_natural.md and
DIR/paper_second.md (the README's table of each gait), DIR/paper_verdicts.md (the verdicts of
both gaits and the numbers they rest on) and DIR/paper_metrics.json (every metric, rounded); with
--gallery viz also into viz/, where they are committed (CI regenerates them and compares). Prints
the verdict on each of the paper's claims.

Examples:
    exopin reproduce --out results/paper --seed 1
    exopin reproduce --out results/paper --gallery viz   # then python scripts/sync_readme.py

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


def main(argv: Sequence[str] | None = None) -> int:
    """``exopin reproduce``: the options, the outputs and the configuration are checked first."""
    args = parser().parse_args(argv)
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
    if args.gallery and not args.no_plots:  # Fig 4 is not compared by CI: its source is recorded
        from exopin.reports.readme import provenance, record_provenance

        record_provenance(args.gallery, ["fig4_observer.png"], provenance(sys.argv))
    for trajectory in TRAJECTORIES:  # every safety stop, and what it does to the metrics
        results = json.loads((Path(args.out) / trajectory / "metrics.json").read_text())
        for line in stop_lines(results, label=trajectory):
            print(line, file=sys.stderr)
    print(report)
    print(f"wrote {args.out} in {time.perf_counter() - start:.1f} s")
    return 0
