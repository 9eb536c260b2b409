#!/usr/bin/env python
"""Measure what exopin costs on this machine; print a table, and write it for the docs.

In one run, against a bare reference loop (Pinocchio ABA + RK4 at 1 ms under PD plus gravity,
written as plainly as possible) timed in the same process:

1. the cost of one control step of each controller, the observer and the patient model (µs);
2. wall seconds per simulated second of each full closed loop (a single run), and their ratio to
   the bare loop;
3. the batched closed loop: wall seconds per world and simulated second of batches of
   B = 1, 8, 64, 256 IMP-ASMC runs on different sampled plants and patients, and the memory a
   run of a batch holds; the cost of one ABA of B different plants (a loop of pinocchio.aba, and
   pinocchio.abaInParallel, which can only take one model for all);
4. the throughput of the robustness study (simulated seconds per wall second) on 1 and 2
   workers, and the wall time of a 512-simulation tuning of one controller;
5. the impedance design time and the wall time of the paper reproduction.

``--json FILE`` writes every figure; ``--gallery viz`` writes viz/performance.md (the README's
performance table, with the issue's targets; recorded in viz/provenance.json). ``--quick`` skips
the study, the tuning, the design and the reproduction (a minute instead of several).

Example:
    python scripts/benchmark.py --json results/benchmark.json --gallery viz
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from exopin.cli.common import run, write_text_atomic

#: The targets of the performance issue: (what, ratio or seconds, bound).
TARGETS = {
    "batch64": 0.25,  # per world and simulated second, B = 64, against the bare loop
    "single": 2.0,  # the single run (B = 1) against the bare loop
    "study_s": 180.0,  # 100 samples × 7 controllers × 2 gaits × 10 s on 2 workers
    "paper_s": 10.0,  # the paper reproduction
    "tuning_s": 60.0,  # a 512-simulation tuning of one controller
}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--json", help="write the figures to this JSON file")
    p.add_argument("--gallery", help="write performance.md into this folder (e.g. viz)")
    p.add_argument(
        "--duration", type=float, default=5.0, help="simulated seconds per loop timing (default 5)"
    )
    p.add_argument(
        "--batch-duration",
        type=float,
        default=2.0,
        help="simulated seconds of each batch timing (default 2)",
    )
    p.add_argument(
        "--study-samples",
        type=int,
        default=100,
        help="samples of the timed robustness study (default 100: the 1,400 runs of 10 s the "
        "target is set for)",
    )
    p.add_argument("--quick", action="store_true", help="skip the study, tuning, design, paper")
    p.add_argument("--skip-paper", action="store_true", help="skip the paper-reproduction timing")
    args = p.parse_args(argv)
    from exopin.cli.common import check_output_dir, check_output_file
    from exopin.io.config import require

    # Every value and output is checked before the measurements, not after them.
    require(args.duration > 0.0, f"--duration must be positive [s], got {args.duration}")
    require(args.batch_duration > 0.0, "--batch-duration must be positive [s]")
    require(
        args.study_samples >= 1, f"--study-samples must be at least 1, got {args.study_samples}"
    )
    if args.json:
        check_output_file(args.json, "--json")
    if args.gallery:
        check_output_dir(args.gallery, create=False, option="--gallery")
        check_output_file(Path(args.gallery) / "performance.md", "--gallery")

    from exopin.studies.performance import (
        batch_costs,
        default_config,
        loop_costs,
        performance_markdown,
        plant_call_costs,
        step_costs,
        study_throughput,
        tuning_wall_time,
    )

    config = default_config()
    result: dict = {
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "load_average_at_start": list(os.getloadavg()),
        },
        "targets": TARGETS,
    }
    steps = step_costs(config)
    result["step_us"] = steps
    print("cost of one step [µs], median of 5 batches of 5000 calls")
    for name, value in steps.items():
        print(f"  {name:<34s} {value:8.1f}")
    loops = loop_costs(config, args.duration)
    result["loop_s_per_simulated_s"] = loops
    print(
        f"\nclosed loop, one run, wall s per simulated s (median of 3 runs of {args.duration:g} s)"
    )
    for name, value in loops.items():
        print(f"  {name:<10s} {value:8.4f}   {value / loops['bare']:5.2f}× bare")
    batches = batch_costs(config, duration=args.batch_duration)
    result["batch"] = batches
    print(f"\nbatched closed loop, IMP-ASMC, {args.batch_duration:g} s runs on sampled worlds")
    print(f"  bare loop {batches['bare']:.4f} s per simulated s; single run "
          f"{batches['single_ratio']:.2f}× bare")  # fmt: skip
    for size, value in batches["per_world"].items():
        ratio = batches["per_world_ratio"][size]
        print(f"  B = {size:<4d} {value:8.5f} s per world and simulated s   {ratio:5.3f}× bare")
    print(f"  memory per run of a batch: {batches['bytes_per_run_and_simulated_s'] / 1e6:.2f} MB "
          "per simulated second")  # fmt: skip
    plant = plant_call_costs(config)
    result["aba_us"] = plant
    print("\none ABA of 64 different sampled plants [µs per plant]")
    for name, value in plant.items():
        print(f"  {name:<44s} {value:6.2f}")
    if not args.quick:
        study = study_throughput(config, samples=args.study_samples)
        result["study"] = study
        result["study_samples"] = args.study_samples
        print(f"\nrobustness study, {args.study_samples} samples × 7 controllers × 2 gaits × 10 s")
        for workers, value in study.items():
            print(f"  {workers} worker(s): {value['wall_s']:.1f} s, "
                  f"{value['throughput']:.1f} simulated s per wall s")  # fmt: skip
        tuning = tuning_wall_time(config)
        result["tuning"] = tuning
        print(f"\ntuning of {tuning['controller']} ({tuning['simulations']} training "
              f"simulations, 2 workers): {tuning['wall_s']:.1f} s")  # fmt: skip
        from exopin.impedance.timing import benchmark_design, format_benchmark

        rows = benchmark_design()
        result["impedance_design"] = rows
        print("\nimpedance design, 3×3 default targets [s]\n" + format_benchmark(rows))
        if not args.skip_paper:
            with tempfile.TemporaryDirectory() as tmp:
                start = time.perf_counter()
                script = Path(__file__).with_name("reproduce_paper.py")
                subprocess.run(
                    [sys.executable, str(script), "--out", tmp], check=True, capture_output=True
                )
                result["paper_reproduction_s"] = time.perf_counter() - start
            print(f"\npaper reproduction (7 controllers × 2 trajectories × 10 s, figures): "
                  f"{result['paper_reproduction_s']:.1f} s")  # fmt: skip
    result["machine"]["load_average_at_end"] = list(os.getloadavg())
    if args.json:
        write_text_atomic(args.json, json.dumps(result, indent=2) + "\n")
    if args.gallery:
        from exopin.reports.readme import provenance, record_provenance

        command = "python scripts/benchmark.py " + " ".join(
            argv if argv is not None else sys.argv[1:]
        )
        target = Path(args.gallery) / "performance.md"
        write_text_atomic(target, performance_markdown(result, TARGETS, command.strip()))
        record_provenance(args.gallery, ["performance.md"], provenance(sys.argv))
    return 0


if __name__ == "__main__":
    run(main)
