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

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from exopin.cli.common import add_config_option, run


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_config_option(p)
    p.add_argument("--seed", type=int, help="the seed (default: the config's, 1)")
    p.add_argument("--duration", type=float, help="simulated time per run [s] (default 10)")
    p.add_argument(
        "--out", default="results/paper", help="output directory (default results/paper)"
    )
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument(
        "--gallery",
        help="also write the compact outputs (the README's tables and verdicts, "
        "paper_metrics.json) into this folder, e.g. viz",
    )
    p.add_argument("--workers", type=int, help="processes (default: one per core)")
    p.add_argument(
        "--batch",
        type=int,
        default=7,
        help="controllers one closed loop advances together (default 7: one batch per "
        "trajectory; the results do not depend on it)",
    )
    args = p.parse_args(argv)
    from exopin.simulation.resources import check_batch

    check_batch(args.batch)
    from exopin.cli.common import check_output_dir, check_output_file

    # Every output is checked before the runs: DIR, DIR/natural, DIR/second and DIR/report.md.
    out = check_output_dir(args.out, create=False)
    for trajectory in ("natural", "second"):
        check_output_dir(out / trajectory, create=False)
    check_output_file(out / "report.md")
    from exopin.studies.paper import GALLERY_FILES

    folders = [(out, "--out")] + ([(args.gallery, "--gallery")] if args.gallery else [])
    for folder, option in folders:
        check_output_dir(folder, create=False, option=option)
        for name in GALLERY_FILES:
            check_output_file(Path(folder) / name, option)

    from tqdm import tqdm

    from exopin.cli.common import load_config_or_print
    from exopin.io.config import PAPER_LAW_CONFIG
    from exopin.simulation.comparison import stop_lines
    from exopin.studies.paper import TRAJECTORIES, reproduce

    config = load_config_or_print(  # the paper's law (no ASMC anti-windup) unless a --config
        args,  # says otherwise
        {"scenario.seed": args.seed, "scenario.duration": args.duration},
        first=[PAPER_LAW_CONFIG],
    )
    if config is None:  # --print-config: printed, no work
        return 0
    from exopin.simulation.resources import check_comparison

    check_comparison(config, 14, args.workers, what="the reproduction")  # before any run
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


if __name__ == "__main__":
    run(main)
