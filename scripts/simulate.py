#!/usr/bin/env python
"""Run exopin's controllers in closed loop on the perturbed plant with a patient in the cuffs.

Examples:
    python scripts/simulate.py                              # every controller, shipped defaults
    python scripts/simulate.py --controller imp-asmc,asmc --trajectory second --seed 3
    python scripts/simulate.py --config my_scenario.toml --out results/mine
    python scripts/simulate.py --controller imp-asmc,asmc --viz     # watch them in the browser
    python scripts/simulate.py --controller imp-asmc --record gait.html --viz-speed 0.5
"""

from __future__ import annotations

import argparse
import sys
import time

from exopin.cli.common import add_config_option, run


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--controller",
        default="all",
        help="NAME[,NAME...] or all: imp-asmc, imp-smc, imp-ctc, asmc, smc, ctc, astsm",
    )
    p.add_argument("--urdf", help="the exoskeleton URDF (default: urdf/exo_leg_3dof.urdf)")
    p.add_argument("--trajectory", help="natural | second | a .csv/.mot/.sto file")
    p.add_argument("--duration", type=float, help="simulated time [s] (default 10)")
    p.add_argument(
        "--uncertainty", type=float, help="parameter uncertainty, a fraction (default 0.2)"
    )
    p.add_argument("--seed", type=int, help="the seed of every random draw (default 1)")
    p.add_argument(
        "--patient", choices=("active", "passive"), help="patient model (default active)"
    )
    p.add_argument("--impedance", help="a designed impedance .npz (default: the certified default)")
    add_config_option(p)
    p.add_argument("--out", default="results", help="output directory (default results/)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--workers", type=int, help="processes (default: one per core)")
    p.add_argument(
        "--batch",
        type=int,
        default=7,
        help="controllers one closed loop advances together (default 7: all in one; the "
        "results do not depend on it)",
    )
    p.add_argument(
        "--viz",
        action="store_true",
        help="show the runs in Meshcat: start its server, print the URL to open, wait for Enter",
    )
    p.add_argument(
        "--viz-speed",
        type=float,
        default=1.0,
        help="playback speed of --viz and --record: 1 real time, 0.25 four times slower",
    )
    p.add_argument(
        "--record",
        metavar="FILE.html",
        help="write the animation as one self-contained HTML file (opens offline)",
    )
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    from exopin.cli.common import check_output_dir, check_output_file

    check_output_dir(args.out, create=False)  # an unwritable output fails now, not after the runs
    from exopin.simulation.resources import check_batch

    check_batch(args.batch)
    if args.record:
        check_output_file(args.record, "--record")
    from tqdm import tqdm

    from exopin.cli.common import load_config_or_print
    from exopin.scenario import parse_controllers
    from exopin.simulation.comparison import (
        format_table,
        stop_lines,
        submit_comparison,
        worker_pool,
        write_outputs,
    )

    names = parse_controllers(args.controller)
    config = load_config_or_print(
        args,
        {
            "robot.urdf": args.urdf,
            "scenario.trajectory": args.trajectory,
            "scenario.duration": args.duration,
            "scenario.uncertainty": args.uncertainty,
            "scenario.seed": args.seed,
            "patient.model": args.patient,
        },
    )
    if config is None:  # --print-config: printed, no work
        return 0
    from exopin.simulation.resources import check_comparison

    check_comparison(config, len(names), args.workers)  # memory and time, before any run
    from exopin.model.roles import print_assignments

    print_assignments(config)  # one line per joint: column, sign, schedule and why
    draw = args.viz or args.record
    if draw:  # refuse a bad request before the runs, not after
        from exopin import viz
        from exopin.scenario import build_robot

        viz.check_playback(viz.DEFAULT_RATE_HZ, args.viz_speed)
        if args.record:
            viz.check_record_path(args.record)
        robot = build_robot(config)
        viz.drawable_geometry(robot)
    start = time.perf_counter()
    batches = -(-len(names) // args.batch)
    with worker_pool(args.workers, batches) as pool:  # the runs, then the figures and logs
        # The inputs are checked (and the impedance loaded or designed, which may warn) before the
        # progress bar is drawn, so that a warning has a line of its own.
        pending = submit_comparison(config, names, args.impedance, pool, args.batch)
        with tqdm(total=len(names), desc="runs", unit="run", file=sys.stderr) as bar:
            comparison = pending.result(
                progress=lambda name: (bar.set_postfix_str(name), bar.update())
            )
        for warning in comparison.scenario["reference_demand"]["warnings"]:
            print(f"warning: {warning}", file=sys.stderr)
        for line in stop_lines(comparison):  # every safety stop, and what it does to the metrics
            print(line, file=sys.stderr)
        write_outputs(comparison, args.out, plots=not args.no_plots, pool=pool)
    print(format_table(comparison))
    print(f"wrote {args.out}/metrics.json and the logs in {time.perf_counter() - start:.1f} s")
    if args.record:
        path = viz.record_html(args.record, robot, comparison.logs, speed=args.viz_speed)
        print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB): open it in a browser, offline")
    if args.viz:
        live = viz.serve(robot, comparison.logs, speed=args.viz_speed)
        print(f"Meshcat viewer: {live.url}  (open it in a browser; the animation plays once,")
        print("  then replay or scrub it in Open Controls > Animations)")
        try:
            viz.wait_for_user()
        finally:
            live.close()
    return 0


if __name__ == "__main__":
    run(main)
