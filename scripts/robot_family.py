#!/usr/bin/env python
"""Run every controller on every robot of exopin's robot family and write their table.

Each member of tests/data/family/family.toml runs as `scripts/simulate.py --urdf X --controller all
--duration 6` would, and the table (member × controller: worst steady RMS error, worst saturated
share, worst TV(τ)/s over RMS(τ), safety stop) and the acceptance verdict of exopin.studies.family
are written to OUT/family.md and OUT/family.json.

Example:
    python scripts/robot_family.py --out viz
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from exopin.cli.common import run

MANIFEST = Path(__file__).resolve().parents[1] / "tests" / "data" / "family" / "family.toml"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--family", default=str(MANIFEST), help="the family manifest (default: %(default)s)"
    )
    p.add_argument("--duration", type=float, default=6.0, help="simulated time [s] (default: 6)")
    p.add_argument(
        "--out", default="results/family", help="output directory (default: %(default)s)"
    )
    p.add_argument("--workers", type=int, help="processes (default: one per core)")
    args = p.parse_args(argv)
    from exopin.cli.common import check_output_dir, check_output_file

    check_output_dir(args.out, create=False)  # before the family is loaded and run
    for name in ("family.md", "family.json", "provenance.json"):
        check_output_file(Path(args.out) / name)

    from exopin.cli.common import check_output_dir, write_text_atomic
    from exopin.scenario import CONTROLLER_NAMES
    from exopin.simulation.comparison import run_comparison
    from exopin.studies.family import acceptance_failures, family_rows, load_family

    members = load_family(args.family)
    out = check_output_dir(args.out)
    start = time.perf_counter()
    rows, verdicts = [], {}
    for member in members:
        config = member.load_config({"scenario.duration": args.duration})
        results = run_comparison(config, CONTROLLER_NAMES, workers=args.workers).to_json()
        failures = acceptance_failures(results)
        verdicts[member.name] = {"about": member.about, "failures": failures}
        rows += family_rows(member, results)
        print(
            f"{member.name}: {'passes' if not failures else '; '.join(failures)}", file=sys.stderr
        )
    lines = [
        "# The robot family",
        "",
        f"Written by `python scripts/robot_family.py` ({args.duration:g} s runs, seed 1, shipped "
        "gains). Worst over the joints of each run.",
        "",
        "| member | about |",
        "|---|---|",
        *(f"| {m.name} | {m.about} |" for m in members),
        "",
        "| member | controller | steady RMS error [deg] | saturated [% of ticks] | "
        "TV(τ)/s ÷ RMS(τ) [1/s] | safety stop |",
        "|---|---|---:|---:|---:|---|",
        *rows,
        "",
        "Acceptance (exopin.studies.family): " + _verdict(verdicts),
    ]  # fmt: skip
    write_text_atomic(out / "family.md", "\n".join(lines) + "\n")
    from exopin.reports.readme import provenance, record_provenance

    origin = provenance(sys.argv)  # the commit and source hash of these runs
    family = {"provenance": origin, **verdicts}
    write_text_atomic(out / "family.json", json.dumps(family, indent=2) + "\n")
    record_provenance(out, ["family.md", "family.json"], origin)
    print(f"wrote {out}/family.md in {time.perf_counter() - start:.0f} s")
    return 0


def _verdict(verdicts: dict) -> str:
    failed = {k: v["failures"] for k, v in verdicts.items() if v["failures"]}
    if not failed:
        return "every member passes."
    return "; ".join(f"{k}: {', '.join(f)}" for k, f in failed.items())


if __name__ == "__main__":
    run(main)
