"""Monte Carlo robustness study: controllers over sampled plants, disturbances, noise and patients.

Every sample perturbs the true plant within ±X (--uncertainty) and draws the disturbance, the
sensor noise and the patient (amplitude, lag, cuff stiffness) from seeded distributions
(exopin.studies.sampling); every controller runs on the same samples, on each trajectory. Results go
to --out: runs.jsonl (journal: an interrupted study resumes where it stopped), samples.csv (per
sample, run and joint), summary.json (statistics, paired comparisons with intervals, verdicts),
table.md and box plots.

The journal records the inputs of its runs (the URDF's and trajectory files' contents, the merged
configuration, the impedance, the seed, the code version): rerunning into the same --out resumes
only if they are the same (more samples, controllers or trajectories extend the study), and
otherwise refuses, naming what changed; --fresh starts again, keeping the old journal as
runs.old.jsonl. A trajectory or controller given twice is refused.

Examples:
    exopin robustness --samples 100 --out results/robustness
    exopin robustness --controller imp-asmc,asmc --samples 20 --duration 4 --workers 2
    exopin robustness --samples 100 --scheduler tcp://127.0.0.1:8786   # a Dask cluster
    exopin robustness --samples 10 --scheduler local --workers 2     # a local Dask cluster

From a source checkout, ``python scripts/robustness.py ...`` takes the same options.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

from exopin.cli import common
from exopin.cli.common import Parser, add_batch_option, add_config_option, add_workers_option
from exopin.simulation.resources import DEFAULT_BATCH

VERB = "robustness"


def parser() -> argparse.ArgumentParser:
    """The options of ``exopin robustness``."""
    p = Parser(VERB, __doc__)
    p.add_argument(
        "--controller",
        default="all",
        type=common.controllers,
        metavar="NAME[,NAME...]",
        help="all, or some of imp-asmc, imp-smc, imp-ctc, asmc, smc, ctc, astsm",
    )
    p.add_argument("--samples", type=common.positive_int, default=100, help="sampled scenarios N")
    p.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulated time of each run [s] (default: the config's, 10)",
    )
    p.add_argument(
        "--uncertainty",
        type=float,
        help="true-plant parameter uncertainty, a fraction (default: the config's, 0.2)",
    )
    p.add_argument("--seed", type=common.non_negative_int, default=0, help="the study seed")
    p.add_argument(
        "--trajectory",
        default="natural,second",
        type=common.names(what="trajectory", distinct=False),
        metavar="NAME[,NAME...]",
        help="natural, second or a file, comma-separated",
    )
    p.add_argument(
        "--impedance",
        type=common.existing_file,
        metavar="FILE.npz",
        help="a designed impedance (exopin design) (default: the certified default design)",
    )
    add_config_option(p)
    add_workers_option(p, "local processes")
    add_batch_option(
        p, DEFAULT_BATCH, "runs one closed loop advances together; the backend ships batches "
        "(the results do not depend on it)"
    )  # fmt: skip
    p.add_argument(
        "--scheduler",
        type=common.scheduler,
        help="a Dask scheduler address (tcp://host:8786), or 'local' for a local Dask cluster "
        "of --workers processes (default: none, processes of this machine)",
    )
    p.add_argument(
        "--out", default="results/robustness", type=common.not_empty, help="output directory"
    )
    p.add_argument("--no-plots", action="store_true", help="skip the box plots")
    p.add_argument(
        "--fresh",
        action="store_true",
        help="start again in --out even if its journal was made with other inputs (the old "
        "journal is moved aside to runs.old.jsonl, study.json to study.old.json)",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``exopin robustness``: the options, the output and the study are checked first."""
    args = parser().parse_args(argv)
    from exopin.cli.common import check_output_dir

    check_output_dir(args.out, create=False)  # an unwritable output fails now, not after the runs
    from tqdm import tqdm

    from exopin.cli.common import load_config_or_print
    from exopin.studies import Study, open_backend, run_study, write_outputs
    from exopin.studies.outputs import markdown, summarise_study

    config = load_config_or_print(
        args, {"scenario.duration": args.duration, "scenario.uncertainty": args.uncertainty}
    )
    if config is None:  # --print-config: printed, no work
        return 0
    study = Study(
        config,
        args.controller,
        samples=args.samples,
        seed=args.seed,
        trajectories=args.trajectory,
        impedance_file=args.impedance,
    )
    bar = None

    def progress(done: int, running: int, waiting: int) -> None:
        nonlocal bar
        if bar is None:
            total = done + running + waiting  # initial: runs from the journal, not in the rate
            bar = tqdm(total=total, initial=done, desc="runs", unit="run", file=sys.stderr)
        bar.set_postfix_str(f"running {running}, waiting {waiting}", refresh=False)
        bar.update(done - bar.n)

    start = time.perf_counter()
    with open_backend(args.workers, args.scheduler) as backend:
        try:
            result = run_study(
                study, args.out, backend, progress, fresh=args.fresh, batch=args.batch
            )
        finally:
            if bar is not None:
                bar.close()
    summary = summarise_study(result)
    from exopin.reports.readme import provenance

    summary["provenance"] = provenance(sys.argv)  # the commit and source hash of these runs
    write_outputs(result, args.out, plots=not args.no_plots, summary=summary)
    print("\n".join(line for line in markdown(summary).splitlines() if line.startswith("- [")))
    if result.previous_journal:
        print(f"started again (--fresh): the previous journal is {result.previous_journal}")
    t = result.timing
    rate = f"{t['throughput']:.2f}" if t["throughput"] else "n/a"
    print(
        f"{t['runs']} runs now ({t['total_runs'] - t['runs']} from the journal) on "
        f"{t['workers']} worker(s) ({t['backend']}): {t['simulated_s']:.0f} simulated s in "
        f"{t['wall_s']:.1f} s = {rate} simulated s per wall s; wrote {args.out}/summary.json "
        f"in {time.perf_counter() - start:.1f} s"
    )
    return 0
