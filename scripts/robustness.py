#!/usr/bin/env python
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
    python scripts/robustness.py --samples 100 --out results/robustness
    python scripts/robustness.py --controller imp-asmc,asmc --samples 20 --duration 4 --workers 2
    python scripts/robustness.py --samples 100 --scheduler tcp://127.0.0.1:8786   # Dask cluster
    python scripts/robustness.py --samples 10 --scheduler local --workers 2     # local Dask
"""

from __future__ import annotations

import argparse
import sys
import time

from exopin.cli.common import add_config_option, run
from exopin.simulation.resources import DEFAULT_BATCH


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--controller",
        default="all",
        help="NAME[,NAME...] or all: imp-asmc, imp-smc, imp-ctc, asmc, smc, ctc, astsm",
    )
    p.add_argument("--samples", type=int, default=100, help="sampled scenarios N (default 100)")
    p.add_argument("--duration", type=float, help="simulated time of each run [s] (default 10)")
    p.add_argument(
        "--uncertainty", type=float, help="true-plant parameter uncertainty, a fraction (0.2)"
    )
    p.add_argument("--seed", type=int, default=0, help="the study seed (default 0)")
    p.add_argument(
        "--trajectory",
        default="natural,second",
        help="NAME[,NAME...]: natural, second or a file (default natural,second)",
    )
    p.add_argument("--impedance", help="a designed impedance .npz (default: the certified default)")
    add_config_option(p)
    p.add_argument("--workers", type=int, help="local processes (default: one per core)")
    p.add_argument(
        "--batch",
        type=int,
        default=DEFAULT_BATCH,
        help="runs one closed loop advances together; the backend ships batches (default "
        f"{DEFAULT_BATCH}; the results do not depend on it)",
    )
    p.add_argument(
        "--scheduler",
        help="a Dask scheduler address (tcp://host:8786), or 'local' for a local Dask cluster "
        "of --workers processes",
    )
    p.add_argument("--out", default="results/robustness", help="output directory")
    p.add_argument("--no-plots", action="store_true", help="skip the box plots")
    p.add_argument(
        "--fresh",
        action="store_true",
        help="start again in --out even if its journal was made with other inputs (the old "
        "journal is moved aside to runs.old.jsonl, study.json to study.old.json)",
    )
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    from exopin.cli.common import check_output_dir

    check_output_dir(args.out, create=False)  # an unwritable output fails now, not after the runs
    from exopin.simulation.resources import check_batch

    check_batch(args.batch)
    from tqdm import tqdm

    from exopin.cli.common import load_config_or_print
    from exopin.scenario import parse_controllers
    from exopin.studies import Study, open_backend, run_study, write_outputs
    from exopin.studies.outputs import markdown, summarise_study

    names = parse_controllers(args.controller)
    trajectories = tuple(t.strip() for t in args.trajectory.split(",") if t.strip())
    config = load_config_or_print(
        args, {"scenario.duration": args.duration, "scenario.uncertainty": args.uncertainty}
    )
    if config is None:  # --print-config: printed, no work
        return 0
    study = Study(
        config,
        names,
        samples=args.samples,
        seed=args.seed,
        trajectories=trajectories,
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


if __name__ == "__main__":
    run(main)
