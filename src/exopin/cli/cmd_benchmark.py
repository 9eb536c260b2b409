"""Measure what exopin costs on this machine; print a table, and write it for the docs.

In one run, against a bare reference loop (Pinocchio ABA + RK4 at 1 ms under PD plus gravity,
written as plainly as possible) timed in the same process (exopin.studies.performance):

1. the cost of one control step of each controller, the observer and the patient model (µs);
2. wall seconds per simulated second of each full closed loop (a single run), and their ratio to
   the bare loop;
3. the batched closed loop: wall seconds per world and simulated second of batches of
   B = 1, 8, 16, 32, 64, 256 IMP-ASMC runs on different sampled plants and patients, and the
   memory a run of a batch holds; the cost of one ABA of B different plants (a loop of
   pinocchio.aba, one call per stack of models as the batched plant makes it, and
   pinocchio.abaInParallel, which can only take one model for all); where a tick goes at B = 1,
   64 and 256, every stage of the loop timed in place (the plant's ABA calls and RK4 arithmetic,
   the impedance loop, the law, the observer, the patient, the supervisor, the loop's own
   work), and the cost of one small numpy call;
4. the throughput of the robustness study (simulated seconds per wall second) on 1 and 2
   workers, and the wall time of a 512-simulation tuning of one controller;
5. the impedance design time and the wall time of the paper reproduction (the median of three
   runs, each listed).

``--json FILE`` writes every figure; ``--gallery viz`` writes viz/performance.md (the README's
performance table, with the issue's targets; recorded in viz/provenance.json). ``--quick`` skips
the study, the tuning, the design and the reproduction (a minute instead of several).

Examples:
    exopin benchmark --json results/benchmark.json --gallery viz
    exopin benchmark --quick

From a source checkout, ``python scripts/benchmark.py ...`` takes the same options.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from exopin.cli import common
from exopin.cli.common import Parser, write_text_atomic

VERB = "benchmark"


def parser() -> argparse.ArgumentParser:
    """The options of ``exopin benchmark``."""
    p = Parser(VERB, __doc__)
    p.add_argument(
        "--json",
        metavar="FILE.json",
        type=common.not_empty,
        help="write the figures to this JSON file (default: print only)",
    )
    p.add_argument(
        "--gallery",
        metavar="DIR",
        type=common.not_empty,
        help="write performance.md into this folder, e.g. viz (default: none)",
    )
    p.add_argument(
        "--duration",
        type=common.positive_seconds,
        default=5.0,
        metavar="S",
        help="simulated seconds per loop timing",
    )
    p.add_argument(
        "--batch-duration",
        type=common.positive_seconds,
        default=2.0,
        metavar="S",
        help="simulated seconds of each batch timing",
    )
    p.add_argument(
        "--study-samples",
        type=common.positive_int,
        default=100,
        help="samples of the timed robustness study (100: the 1,400 runs of 10 s the target is "
        "set for)",
    )
    p.add_argument("--quick", action="store_true", help="skip the study, tuning, design, paper")
    p.add_argument("--skip-paper", action="store_true", help="skip the paper-reproduction timing")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``exopin benchmark``: every value and output is checked before the measurements."""
    args = parser().parse_args(argv)
    from exopin.cli.common import check_output_dir, check_output_file

    if args.json:
        check_output_file(args.json, "--json")
    if args.gallery:
        check_output_dir(args.gallery, create=False, option="--gallery")
        check_output_file(Path(args.gallery) / "performance.md", "--gallery")
    from exopin.studies.performance import (
        TARGETS,
        default_config,
        performance_markdown,
        run_benchmark,
    )

    result = run_benchmark(
        default_config(),
        duration=args.duration,
        batch_duration=args.batch_duration,
        study_samples=args.study_samples,
        quick=args.quick,
        paper=not args.skip_paper,
    )
    if args.json:
        write_text_atomic(args.json, json.dumps(result, indent=2) + "\n")
    if args.gallery:
        from exopin.reports.readme import provenance, record_provenance

        given = list(argv) if argv is not None else sys.argv[1:]
        head = "python scripts/benchmark.py" if Path(sys.argv[0]).name == "benchmark.py" else (
            "exopin benchmark"
        )  # fmt: skip
        command = f"{head} {' '.join(given)}".strip()
        target = Path(args.gallery) / "performance.md"
        write_text_atomic(target, performance_markdown(result, TARGETS, command))
        record_provenance(args.gallery, ["performance.md"], provenance(sys.argv))
    return 0
