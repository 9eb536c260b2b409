"""Search for impedance profiles that the paper's Theorem-2 conditions accept and the corrected
ones reject, and test each by the exact Floquet criterion (see
exopin.impedance.condition_experiment).

--gallery DIR also writes the README's table into DIR/impedance_experiment.md (atomically, its
provenance recorded in DIR/provenance.json):

    python scripts/impedance_experiment.py --seed 0 --samples 2000 --gallery viz
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from exopin.cli.common import run
from exopin.impedance.condition_experiment import format_experiment, run_experiment


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--samples", type=int, default=2000, help="random profiles")
    p.add_argument("--joints", type=int, default=1, help="joints per profile")
    p.add_argument("--period", type=float, default=1.1, help="gait period T [s]")
    p.add_argument("--climb-starts", type=int, default=5)
    p.add_argument("--climb-steps", type=int, default=200)
    p.add_argument(
        "--gallery", help="also write the README's table (impedance_experiment.md) into this folder"
    )
    args = p.parse_args(argv)
    if args.gallery is not None:  # checked before the experiment, not after it
        from exopin.cli.common import check_output_dir, check_output_file
        from exopin.reports.readme import MANIFEST

        check_output_dir(args.gallery, create=False, option="--gallery")
        for name in (GALLERY_NAME, MANIFEST):
            check_output_file(Path(args.gallery) / name, "--gallery")
    result = run_experiment(
        seed=args.seed, samples=args.samples, n=args.joints, period=args.period,
        climb_starts=args.climb_starts, climb_steps=args.climb_steps,
    )  # fmt: skip
    print(format_experiment(result))
    if args.gallery is not None:
        from exopin.cli.common import write_text_atomic
        from exopin.reports.readme import provenance, record_provenance

        origin = provenance(sys.argv)
        path = Path(args.gallery) / GALLERY_NAME
        write_text_atomic(path, experiment_markdown(result))
        record_provenance(args.gallery, [GALLERY_NAME], origin)
        print(f"wrote {path}")
    return 0


#: The README's table of the experiment, in the --gallery folder.
GALLERY_NAME = "impedance_experiment.md"
#: The rows of the table: the result's key and its label.
CATEGORIES = (
    ("both", "both sets"),
    ("paper_only", "the paper's only"),
    ("corrected_only", "the corrected only"),
    ("neither", "neither"),
)


def experiment_markdown(result: dict) -> str:
    """The README's table: the profiles each condition set accepts, and their Floquet radii."""
    lines = [
        f"Written by `scripts/impedance_experiment.py --gallery` ({result['samples']} random "
        f"{result['n']}-joint profiles, "
        f"seed {result['seed']}, T = {result['period']:g} s; accepted = some α in [0.01, 100] "
        "1/s satisfies the set strictly): do not edit.",
        "",
        "| accepted by | profiles | largest Floquet radius | unstable |",
        "|---|---:|---:|---:|",
    ]
    for key, label in CATEGORIES:
        r = result[key]
        lines.append(f"| {label} | {r['count']} | {r['max_radius']:.3g} | {r['unstable']} |")
    count = {key: result[key]["count"] for key, _ in CATEGORIES}
    neither = result["neither"]
    c = result["climb"]
    lines += [
        "",
        f"The paper's set accepts {count['both'] + count['paper_only']} profiles, the corrected "
        f"set {count['both'] + count['corrected_only']}; "
        f"{neither['count'] - neither['unstable']} stable profiles are rejected by both. A hill "
        f"climb ({c['starts']} starts × {c['steps']} steps) that pushed the Floquet radius up "
        f"while keeping the paper's conditions satisfied reached {c['max_radius']:.2g} (the "
        "corrected set " + ("accepts" if c["corrected_accepts_it"] else "rejects") + " that "
        "profile).",
    ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    run(main)
