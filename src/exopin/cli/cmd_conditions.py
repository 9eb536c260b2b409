"""Search for impedance profiles the paper's conditions accept and the corrected ones reject.

Random profiles are classified by the paper's Theorem-2 conditions and by the corrected ones, and
each is tested by the exact Floquet criterion (exopin.impedance.condition_experiment).

A progress bar on stderr counts the profiles classified (about 110 s for the README's 2000).
--gallery DIR also writes the README's table into DIR/impedance_experiment.md (atomically, its
provenance recorded in DIR/provenance.json).

Examples:
    exopin conditions --seed 0 --samples 2000 --gallery viz
    exopin conditions --samples 50 --joints 2

From a source checkout, ``python scripts/impedance_experiment.py ...`` takes the same options.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from exopin.cli import common
from exopin.cli.common import Parser

VERB = "conditions"


def parser() -> argparse.ArgumentParser:
    """The options of ``exopin conditions``."""
    p = Parser(VERB, __doc__)
    p.add_argument(
        "--seed", type=common.non_negative_int, default=0, help="the seed of every random draw"
    )
    p.add_argument("--samples", type=common.positive_int, default=2000, help="random profiles")
    p.add_argument("--joints", type=common.positive_int, default=1, help="joints per profile")
    p.add_argument(
        "--period",
        type=common.float_in(0.2, 20.0, unit="s", note="a gait cycle; adults walk at about 1.1 s"),
        default=1.1,
        metavar="S",
        help="gait period T [s]",
    )
    p.add_argument(
        "--climb-starts",
        type=common.non_negative_int,
        default=5,
        help="paper-accepted profiles the hill climb starts from",
    )
    p.add_argument(
        "--climb-steps",
        type=common.non_negative_int,
        default=200,
        help="hill-climb steps from each start",
    )
    p.add_argument(
        "--gallery",
        metavar="DIR",
        type=common.not_empty,
        help="also write the README's table (impedance_experiment.md) into this folder "
        "(default: none)",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``exopin conditions``: the options and the outputs are checked before the experiment."""
    args = parser().parse_args(argv)
    from exopin.impedance.condition_experiment import (
        GALLERY_NAME,
        experiment_markdown,
        format_experiment,
        run_experiment,
    )

    if args.gallery is not None:  # checked before the experiment, not after it
        from exopin.cli.common import check_output_dir, check_output_file
        from exopin.reports.readme import MANIFEST

        check_output_dir(args.gallery, create=False, option="--gallery")
        for name in (GALLERY_NAME, MANIFEST):
            check_output_file(Path(args.gallery) / name, "--gallery")
    from tqdm import tqdm

    total = args.samples + args.climb_starts * args.climb_steps
    with tqdm(total=total, desc="profiles", unit="profile", file=sys.stderr) as bar:
        result = run_experiment(
            seed=args.seed, samples=args.samples, n=args.joints, period=args.period,
            climb_starts=args.climb_starts, climb_steps=args.climb_steps, progress=bar.update,
        )  # fmt: skip
        bar.total = bar.n  # fewer hill-climb starts when few profiles are accepted
        bar.refresh()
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
