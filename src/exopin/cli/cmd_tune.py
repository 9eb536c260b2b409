"""Tune every inner controller's gains the same way: one optimiser, one budget, one objective.

Each controller (asmc, smc, ctc, astsm; tuned on its impedance variant) gets the same Optuna TPE
sampler seed, the same number of trials and the same training samples; the best gains are then
evaluated on held-out samples. Writes the tuned gains as a configuration the simulator reads
(--out, TOML) and every trial to a JSON report beside it. See exopin.studies.tuning for the search
spaces and the objective's weights.

Nothing is written inside the installed exopin package unless --force-shipped is given: that is
how the project's developers regenerate the shipped src/exopin/configs/tuned_gains.toml.

Examples:
    exopin tune                                   # results/tuned_gains.toml and .json
    exopin tune --controller ctc --trials 10 --train-samples 2 --out /tmp/ctc.toml
    exopin simulate --config results/tuned_gains.toml
    exopin tune --force-shipped --out src/exopin/configs/tuned_gains.toml   # the shipped gains

From a source checkout, ``python scripts/tune.py ...`` takes the same options.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from exopin.cli import common
from exopin.cli.common import Parser, add_batch_option, add_config_option, add_workers_option
from exopin.simulation.resources import DEFAULT_BATCH

VERB = "tune"
#: The inner controllers that are tuned.
INNER = ("asmc", "smc", "ctc", "astsm")
#: The folder of the installed package (nothing is written there without --force-shipped).
PACKAGE_DIR = Path(__file__).resolve().parents[1]


def parser() -> argparse.ArgumentParser:
    """The options of ``exopin tune``."""
    p = Parser(VERB, __doc__)
    p.add_argument(
        "--controller",
        default="all",
        type=common.names(INNER, "inner controller", all_word="all", fold_case=True),
        metavar="NAME[,NAME...]",
        help="all, or some of asmc, smc, ctc, astsm",
    )
    p.add_argument("--trials", type=common.positive_int, default=32, help="trials per controller")
    p.add_argument("--train-samples", type=common.positive_int, default=8, help="training samples")
    p.add_argument("--test-samples", type=common.positive_int, default=8, help="held-out samples")
    p.add_argument(
        "--train-duration",
        type=common.positive_seconds,
        default=3.3,
        metavar="S",
        help="training run length [s]",
    )
    p.add_argument(
        "--test-duration",
        type=common.positive_seconds,
        metavar="S",
        help="held-out run length [s] (default: the config's scenario.duration, 10)",
    )
    p.add_argument(
        "--trajectory",
        default="natural,second",
        type=common.names(what="trajectory", distinct=False),
        metavar="NAME[,NAME...]",
        help="natural, second or a file, comma-separated",
    )
    p.add_argument(
        "--seed", type=common.non_negative_int, default=0, help="samples and sampler seed"
    )
    p.add_argument(
        "--uncertainty",
        type=float,
        help="true-plant uncertainty, a fraction (default: the config's, 0.2)",
    )
    add_config_option(p)
    add_workers_option(p, "local processes")
    add_batch_option(
        p, DEFAULT_BATCH, "runs one closed loop advances together; a trial's runs of one "
        "trajectory go in batches of this size (the results do not depend on it)"
    )  # fmt: skip
    p.add_argument(
        "--scheduler",
        type=common.scheduler,
        help="a Dask scheduler address, or 'local' (default: none, processes of this machine)",
    )
    p.add_argument(
        "--out",
        default="results/tuned_gains.toml",
        type=common.not_empty,
        help="the tuned configuration (TOML)",
    )
    p.add_argument(
        "--report",
        type=common.not_empty,
        help="every trial, as JSON (default: --out with .json)",
    )
    p.add_argument(
        "--force-shipped",
        action="store_true",
        help="allow --out or --report inside the installed exopin package (how the shipped "
        "configs/tuned_gains.toml is regenerated)",
    )
    return p


def check_not_shipped(path: str | Path, option: str, force: bool) -> None:
    """Refuse an output inside the installed package unless ``force`` (``--force-shipped``).

    Raises:
        OutputError: ``path`` is inside :data:`PACKAGE_DIR` and ``force`` is False.
    """
    from exopin.errors import OutputError

    target = Path(path).resolve()
    if not force and target.is_relative_to(PACKAGE_DIR):
        raise OutputError(
            f"{option} {str(path)!r} is inside the installed exopin package ({PACKAGE_DIR}): "
            "tuning would overwrite a shipped file; write elsewhere (default "
            "results/tuned_gains.toml), or add --force-shipped to regenerate the shipped gains"
        )


def main(argv: Sequence[str] | None = None) -> int:
    """``exopin tune``: the options, the outputs and the configuration are checked first."""
    args = parser().parse_args(argv)
    from exopin.cli.common import check_output_file

    out = Path(args.out)
    report_path = Path(args.report) if args.report else out.with_suffix(".json")
    # The outputs are checked before the trials, not after them.
    check_not_shipped(out, "--out", args.force_shipped)
    check_not_shipped(report_path, "--report", args.force_shipped)
    check_output_file(out, "--out")
    check_output_file(report_path, "--report")
    from exopin.cli.common import load_config_or_print
    from exopin.studies.montecarlo import check_distinct_trajectories

    check_distinct_trajectories(args.trajectory)  # a duplicate would weigh its runs twice
    config = load_config_or_print(args, {"scenario.uncertainty": args.uncertainty})
    if config is None:  # --print-config: printed, no work
        return 0
    from exopin.studies.extra import import_studies_module

    # Without the studies extra, say so now: not after the progress bar has been drawn.
    import_studies_module("optuna", "tuning the inner controllers (exopin tune)")
    from exopin.studies.tuning import TuningSettings

    settings = TuningSettings(
        trials=args.trials,
        train_samples=args.train_samples,
        test_samples=args.test_samples,
        train_duration=args.train_duration,
        test_duration=args.test_duration,
        trajectories=args.trajectory,
        seed=args.seed,
        batch=args.batch,
    )
    start = time.perf_counter()
    tunings, walls, objective = _tune(args.controller, config, settings, args)
    from exopin.cli.common import write_text_atomic
    from exopin.studies.outputs import nan_to_none
    from exopin.studies.tuning import tuned_config_text

    given = list(argv) if argv is not None else sys.argv[1:]
    command = _command(given)
    write_text_atomic(out, tuned_config_text(tunings, settings, objective, command))
    report = {
        "settings": settings.__dict__,
        "objective": objective.__dict__,
        "controllers": [{**t.__dict__, "wall_s": walls[t.name]} for t in tunings],
        "wall_s": time.perf_counter() - start,
    }
    text = json.dumps(nan_to_none(report), indent=1, allow_nan=False)
    write_text_atomic(report_path, text + "\n")
    for t in tunings:
        print(
            f"{t.name:6s} on {t.variant:8s} ×{t.multipliers}: J train {t.train_rule:.4g} -> "
            f"{t.train_tuned:.4g}, held-out {t.test_rule:.4g} -> {t.test_tuned:.4g} "
            f"({t.simulations} simulations)"
        )
    print(f"wrote {out} and {report_path} in {time.perf_counter() - start:.0f} s")
    return 0


def _command(given: Sequence[str]) -> str:
    """The command line recorded in the tuned file: the script's, or ``exopin tune``'s."""
    script = Path(sys.argv[0]).name == "tune.py"
    head = "python scripts/tune.py" if script else "exopin tune"
    return f"{head} {shlex.join(given)}".strip()


def _tune(names, config, settings, args):
    """Every controller's tuning under one progress bar; (tunings, wall s by name, objective)."""
    from tqdm import tqdm

    from exopin.studies import Objective, open_backend
    from exopin.studies.tuning import tune_controller

    objective = Objective()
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
    return tunings, walls, objective
