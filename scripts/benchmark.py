#!/usr/bin/env python
"""Measure what exopin costs on this machine and print a table (``--json FILE`` writes the figures).

1. the cost of one control step of each controller, the observer and the patient model (µs);
2. wall seconds per simulated second of each full closed loop, and of a bare reference loop
   (Pinocchio ABA + RK4 at 1 ms under PD plus gravity) measured in the same process: their ratio is
   the headline figure;
3. the impedance design time for grids of 50, 100, 200 and 400 points, compile and solve apart;
4. the wall time of the paper reproduction (seven controllers, two trajectories, figures).

Example:
    python scripts/benchmark.py --json results/benchmark.json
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

from exopin.cli import run, write_text_atomic


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--json", help="write the figures to this JSON file")
    p.add_argument("--duration", type=float, default=5.0, help="simulated seconds per loop timing")
    p.add_argument("--skip-paper", action="store_true", help="skip the paper-reproduction timing")
    args = p.parse_args(argv)
    if args.json:  # checked before the measurements, not after them
        from exopin.cli import check_output_file

        check_output_file(args.json, "--json")

    from exopin.benchmark import default_config, loop_costs, step_costs
    from exopin.config import load_config
    from exopin.impedance.benchmark import benchmark_design, format_benchmark

    config = default_config()
    result: dict = {
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
        }
    }
    steps = step_costs(config)
    result["step_us"] = steps
    print("cost of one step [µs], median of 5 batches of 5000 calls")
    for name, value in steps.items():
        print(f"  {name:<34s} {value:8.1f}")
    loops = loop_costs(config, args.duration)
    result["loop_s_per_simulated_s"] = loops
    print(f"\nclosed loop, wall s per simulated s (median of 3 runs of {args.duration:g} s)")
    for name, value in loops.items():
        print(f"  {name:<10s} {value:8.3f}   {value / loops['bare']:5.2f}× bare")
    # The loop as the performance issue defines it: controller, observer, impedance loop, patient
    # and plant, without the safety supervisor and motion limits that came later.
    bare_loop = load_config(None, {"safety.enabled": False, "limits.enabled": False})
    lean = loop_costs(bare_loop, args.duration, controllers=("imp-asmc",))
    result["loop_s_per_simulated_s_without_safety"] = lean
    print(
        f"  imp-asmc without supervisor and motion limits {lean['imp-asmc']:.3f}   "
        f"{lean['imp-asmc'] / lean['bare']:5.2f}× bare"
    )
    rows = benchmark_design()
    result["impedance_design"] = rows
    print("\nimpedance design, 3×3 default targets [s]\n" + format_benchmark(rows))
    if not args.skip_paper:
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            subprocess.run(
                [sys.executable, str(Path(__file__).with_name("reproduce_paper.py")), "--out", tmp],
                check=True,
                capture_output=True,
            )
            result["paper_reproduction_s"] = time.perf_counter() - start
        print(
            f"\npaper reproduction (7 controllers × 2 trajectories × 10 s, figures): "
            f"{result['paper_reproduction_s']:.1f} s"
        )
    if args.json:
        write_text_atomic(args.json, json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    run(main)
