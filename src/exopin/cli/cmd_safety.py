"""Safe with a patient inside: measure what a clinical-engineering review asks, and print it.

For the default scenario (or ``--config FILE``), the sections of exopin.reports.safety_report:

1. safety stops of every controller, and the patient-effort metrics (work per cycle, the
   fraction of the gait the robot assists / resists);
2. a scripted patient who resists hard at the knee mid-swing: when the supervisor stops, against
   the configured time;
3. the first-second peak torque rate with and without the smooth start;
4. the comparison table with actuator realism (delay, torque lag, friction) off and on;
5. the energy the variable impedance of IMP-ASMC produces over ten gait cycles, without a tank,
   with an unlimited tank (the same piecewise-constant integration, never refused) and with
   energy tanks, and the interaction torques with and without the guard.

A progress bar on stderr counts the closed loops (about 90 s for all five sections).

Examples:
    exopin safety --json results/safety.json
    exopin safety --sections 12 --controllers imp-asmc,asmc --duration 4

From a source checkout, ``python scripts/safety_report.py ...`` takes the same options.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence

from exopin.cli import common
from exopin.cli.common import Parser, add_config_option, write_text_atomic

VERB = "safety"


def _sections(text: str) -> str:
    """A validator of ``--sections``: some of the digits 1-5, each at most once."""
    from exopin.errors import ConfigError
    from exopin.reports.safety_report import check_sections

    try:
        return check_sections(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--sections ")) from None


def parser() -> argparse.ArgumentParser:
    """The options of ``exopin safety``."""
    p = Parser(VERB, __doc__)
    add_config_option(p)
    p.add_argument(
        "--duration",
        type=common.positive_seconds,
        default=10.0,
        metavar="S",
        help="seconds of each run of sections 1 and 4",
    )
    p.add_argument(
        "--cycles", type=common.positive_int, default=10, help="gait cycles of section 5"
    )
    p.add_argument(
        "--controllers",
        default="all",
        type=common.controllers,
        metavar="NAME[,NAME...]",
        help="the controllers of sections 1-4: all, or some of imp-asmc, imp-smc, imp-ctc, "
        "asmc, smc, ctc, astsm",
    )
    p.add_argument(
        "--sections", default="12345", type=_sections, help="which sections to run, e.g. 125"
    )
    p.add_argument(
        "--json",
        metavar="FILE.json",
        type=common.not_empty,
        help="write every figure to this JSON file (default: print only)",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``exopin safety``: the options, the output and the configuration are checked first."""
    args = parser().parse_args(argv)
    if args.json:  # checked before the sections run, not after them
        from exopin.cli.common import check_output_file

        check_output_file(args.json, "--json")
    from tqdm import tqdm

    from exopin.cli.common import load_config_or_print
    from exopin.reports.readme import provenance
    from exopin.reports.safety_report import Bench, count_runs, safety_report

    start = time.perf_counter()
    config = load_config_or_print(args)
    if config is None:  # --print-config: printed, no work
        return 0
    bench = Bench(config)  # the robot, reference and impedance: refused before the bar if bad
    names = args.controllers
    with tqdm(
        total=count_runs(names, args.sections), desc="runs", unit="run", file=sys.stderr
    ) as bar:
        out = safety_report(
            config,
            names,
            args.sections,
            args.duration,
            args.cycles,
            emit=lambda line: tqdm.write(line, file=sys.stdout),
            on_run=lambda name: (bar.set_postfix_str(name), bar.update()),
            bench=bench,
        )
    out["wall_time_s"] = time.perf_counter() - start
    out["provenance"] = provenance(sys.argv)  # the commit and source hash of these figures
    print(f"\n(wall time {out['wall_time_s']:.0f} s)")
    if args.json:
        write_text_atomic(args.json, json.dumps(out, indent=2, default=float) + "\n")
    return 0
