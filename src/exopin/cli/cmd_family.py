"""Run every controller on every robot of exopin's robot family and write their table.

Each member of tests/data/family/family.toml runs as `exopin simulate --urdf X --controller all
--duration 6` would, and the table (member × controller: worst steady RMS error, worst saturated
share, worst TV(τ)/s over RMS(τ), safety stop) and the acceptance verdict of exopin.studies.family
are written to OUT/family.md and OUT/family.json.

Examples:
    exopin family --out viz
    exopin family --family my_family.toml --duration 3 --out results/family

From a source checkout, ``python scripts/robot_family.py ...`` takes the same options (the
default --family is the checkout's tests/data/family/family.toml).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from exopin.cli import common
from exopin.cli.common import Parser, add_workers_option

VERB = "family"
#: The family of a source checkout (an installed package has no tests/).
MANIFEST = Path(__file__).resolve().parents[3] / "tests" / "data" / "family" / "family.toml"


def parser() -> argparse.ArgumentParser:
    """The options of ``exopin family``."""
    p = Parser(VERB, __doc__)
    p.add_argument(
        "--family",
        default=str(MANIFEST),
        type=common.existing_file,
        metavar="FILE.toml",
        help="the family manifest (default: tests/data/family/family.toml of the source checkout)",
    )
    p.add_argument(
        "--duration",
        type=common.positive_seconds,
        default=6.0,
        metavar="S",
        help="simulated time of each run [s]",
    )
    p.add_argument(
        "--out", default="results/family", type=common.not_empty, help="output directory"
    )
    add_workers_option(p)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``exopin family``: the options, the outputs and the manifest are checked first."""
    args = parser().parse_args(argv)
    from exopin.cli.common import check_output_dir, check_output_file

    check_output_dir(args.out, create=False)  # before the family is loaded and run
    for name in ("family.md", "family.json", "provenance.json"):
        check_output_file(Path(args.out) / name)
    from tqdm import tqdm

    from exopin.cli.common import write_text_atomic
    from exopin.reports.readme import provenance, record_provenance
    from exopin.scenario import CONTROLLER_NAMES
    from exopin.simulation.comparison import run_comparison
    from exopin.studies.family import (
        acceptance_failures,
        family_markdown,
        family_rows,
        load_family,
    )

    members = load_family(args.family)
    configs = [member.load_config({"scenario.duration": args.duration}) for member in members]
    out = check_output_dir(args.out)
    start = time.perf_counter()
    rows, verdicts = [], {}
    total = len(members) * len(CONTROLLER_NAMES)
    with tqdm(total=total, desc="runs", unit="run", file=sys.stderr) as bar:
        for member, config in zip(members, configs, strict=True):
            results = run_comparison(
                config,
                CONTROLLER_NAMES,
                workers=args.workers,
                progress=lambda name, m=member.name: (
                    bar.set_postfix_str(f"{m} {name}"),
                    bar.update(),
                ),
            ).to_json()
            failures = acceptance_failures(results)
            verdicts[member.name] = {"about": member.about, "failures": failures}
            rows += family_rows(member, results)
            verdict = "passes" if not failures else "; ".join(failures)
            tqdm.write(f"{member.name}: {verdict}", file=sys.stderr)
    write_text_atomic(out / "family.md", family_markdown(members, rows, verdicts, args.duration))
    origin = provenance(sys.argv)  # the commit and source hash of these runs
    family = {"provenance": origin, **verdicts}
    write_text_atomic(out / "family.json", json.dumps(family, indent=2) + "\n")
    record_provenance(out, ["family.md", "family.json"], origin)
    print(f"wrote {out}/family.md in {time.perf_counter() - start:.0f} s")
    return 0
