#!/usr/bin/env python
"""Tune every inner controller's gains the same way: one optimiser, one budget, one objective.

Each controller (asmc, smc, ctc, astsm; tuned on its impedance variant) gets the same Optuna TPE
sampler seed, the same number of trials and the same training samples; the best gains are then
evaluated on held-out samples. Writes the tuned gains as a configuration the simulator reads
(--out, TOML) and every trial to a JSON report beside it. See exopin.studies.tuning for the search
spaces and the objective's weights.

Examples:
    python scripts/tune.py --out src/exopin/configs/tuned_gains.toml
    python scripts/tune.py --controller ctc --trials 10 --train-samples 2 --out /tmp/ctc.toml
    python scripts/simulate.py --config src/exopin/configs/tuned_gains.toml
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

from exopin.cli.common import add_config_option, run
from exopin.simulation.resources import DEFAULT_BATCH

INNER = ("asmc", "smc", "ctc", "astsm")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--controller", default="all", help="NAME[,NAME...] of asmc, smc, ctc, astsm")
    p.add_argument("--trials", type=int, default=32, help="trials per controller (default 32)")
    p.add_argument("--train-samples", type=int, default=8, help="training samples (default 8)")
    p.add_argument("--test-samples", type=int, default=8, help="held-out samples (default 8)")
    p.add_argument(
        "--train-duration", type=float, default=3.3, help="training run length [s] (3.3)"
    )
    p.add_argument(
        "--test-duration", type=float, help="held-out run length [s] (default: the config's)"
    )
    p.add_argument("--trajectory", default="natural,second", help="NAME[,NAME...] (both)")
    p.add_argument("--seed", type=int, default=0, help="samples and sampler seed (default 0)")
    p.add_argument("--uncertainty", type=float, help="true-plant uncertainty, a fraction (0.2)")
    add_config_option(p)
    p.add_argument("--workers", type=int, help="local processes (default: one per core)")
    p.add_argument(
        "--batch",
        type=int,
        default=DEFAULT_BATCH,
        help="runs one closed loop advances together; a trial's runs of one trajectory go in "
        f"batches of this size (default {DEFAULT_BATCH}; the results do not depend on it)",
    )
    p.add_argument("--scheduler", help="a Dask scheduler address, or 'local'")
    p.add_argument("--out", default="results/tuned_gains.toml", help="the tuned configuration")
    p.add_argument("--report", help="every trial, as JSON (default: --out with .json)")
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    from exopin.cli.common import check_output_file

    # The outputs are checked before the trials, not after them.
    check_output_file(args.out, "--out")
    check_output_file(args.report or Path(args.out).with_suffix(".json"), "--report")
    from tqdm import tqdm

    from exopin.cli.common import load_config_or_print, write_text_atomic
    from exopin.io.config import require
    from exopin.scenario import parse_controllers
    from exopin.studies import Objective, open_backend
    from exopin.studies.montecarlo import check_distinct_trajectories
    from exopin.studies.outputs import nan_to_none
    from exopin.studies.tuning import TuningSettings, tune_controller, tuned_config_text

    # parse_controllers refuses a name given twice (it would be tuned twice).
    names = INNER if args.controller.strip() == "all" else parse_controllers(args.controller)
    for name in names:
        require(name in INNER, f"unknown inner controller {name!r}; choose from {', '.join(INNER)}")
    trajectories = tuple(t.strip() for t in args.trajectory.split(",") if t.strip())
    check_distinct_trajectories(trajectories)  # a duplicate would weigh its runs twice
    config = load_config_or_print(args, {"scenario.uncertainty": args.uncertainty})
    if config is None:  # --print-config: printed, no work
        return 0
    settings = TuningSettings(
        trials=args.trials,
        train_samples=args.train_samples,
        test_samples=args.test_samples,
        train_duration=args.train_duration,
        test_duration=args.test_duration,
        trajectories=trajectories,
        seed=args.seed,
        batch=args.batch,
    )
    objective = Objective()
    out = Path(args.out)
    start = time.perf_counter()
    tunings, walls = [], {}
    with (
        open_backend(args.workers, args.scheduler) as backend,
        tqdm(total=len(names) * settings.trials, unit="trial", file=sys.stderr) as bar,
    ):
        for name in names:
            t0 = time.perf_counter()
            tuning = tune_controller(
                name,
                config,
                settings,
                objective,
                backend,
                progress=lambda n, i, best: (
                    bar.set_postfix_str(f"{n} best J {best:.4g}"),
                    bar.update(),
                ),  # fmt: skip
            )
            walls[name] = time.perf_counter() - t0
            tunings.append(tuning)
    command = "python scripts/tune.py " + shlex.join(argv if argv is not None else sys.argv[1:])
    write_text_atomic(out, tuned_config_text(tunings, settings, objective, command.strip()))
    report = {
        "settings": settings.__dict__,
        "objective": objective.__dict__,
        "controllers": [{**t.__dict__, "wall_s": walls[t.name]} for t in tunings],
        "wall_s": time.perf_counter() - start,
    }
    text = json.dumps(nan_to_none(report), indent=1, allow_nan=False)
    report_path = Path(args.report) if args.report else out.with_suffix(".json")
    write_text_atomic(report_path, text + "\n")
    for t in tunings:
        print(
            f"{t.name:6s} on {t.variant:8s} ×{t.multipliers}: J train {t.train_rule:.4g} -> "
            f"{t.train_tuned:.4g}, held-out {t.test_rule:.4g} -> {t.test_tuned:.4g} "
            f"({t.simulations} simulations)"
        )
    print(f"wrote {out} and {report_path} in {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    run(main)
