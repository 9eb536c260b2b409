#!/usr/bin/env python
"""Safe with a patient inside: measure what a clinical-engineering review asks, and print it.

For the default scenario (or ``--config FILE``):

1. safety stops of every controller, and the patient-effort metrics (work per cycle, the
   fraction of the gait the robot assists / resists);
2. a scripted patient who resists hard at the knee mid-swing: when the supervisor stops, against
   the configured time;
3. the first-second peak torque rate with and without the smooth start;
4. the comparison table with actuator realism (delay, torque lag, friction) off and on;
5. the energy the variable impedance of IMP-ASMC produces over ten gait cycles, without a tank,
   with an unlimited tank (the same piecewise-constant integration, never refused) and with
   energy tanks, and the interaction torques with and without the guard.

Example:
    python scripts/safety_report.py --json results/safety.json
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import sys
import time

import numpy as np

from exopin.cli.common import add_config_option, write_text_atomic
from exopin.cli.common import run as cli_run

#: Actuator realism used in section 4 (see exopin.model.actuator for the sources of these values).
REALISM = {
    "actuator.delay_ticks": 2,
    "actuator.bandwidth_hz": 20.0,
    "actuator.viscous": {"hip": 1.0, "knee": 0.5, "default": 1.0},
    "actuator.coulomb": {"hip": 2.0, "knee": 1.0, "default": 2.0},
}


def _apply(config: dict, overrides: dict) -> dict:
    out = copy.deepcopy(config)
    for dotted, value in overrides.items():
        section, _, key = dotted.partition(".")
        out.setdefault(section, {})[key] = value
    return out


class Bench:
    """The robot, reference and certified impedance table of one configuration, built once."""

    def __init__(self, config: dict):
        from exopin.scenario import build_impedance, build_reference, build_robot, impedance_table

        self.config = config
        self.robot = build_robot(config)
        self.reference = build_reference(config, self.robot)
        design = build_impedance(config, self.robot, self.reference.period)
        self.table = impedance_table(
            design, self.reference.period, config["scenario"]["control_dt"]
        )

    def run(self, name: str, overrides: dict | None = None, tank=None, log_impedance=False):
        from exopin.scenario import build_world, make_controller, uses_impedance
        from exopin.simulation.loop import run

        config = _apply(self.config, overrides or {})
        world = build_world(config, self.robot, self.reference)
        if log_impedance:
            world = dataclasses.replace(world, log_impedance=True)
        table = self.table if uses_impedance(name) else None
        controller = make_controller(name, self.robot, config, table)
        if tank is not None:
            controller.tank = tank
        return run(world, controller), controller, world


def _fmt(values, digits=2) -> str:
    return "[" + ", ".join(f"{v:.{digits}f}" for v in values) + "]"


def section_stops(bench: Bench, names, duration: float, out: dict) -> None:
    from exopin.simulation.metrics import compute_metrics, effort_metrics, safety_metrics

    print(f"\n1. Default scenario, {duration:g} s: safety stops and patient effort (per joint)")
    print(f"{'controller':10s} {'stops':>5s}  {'patient W/cycle [J]':24s} {'robot assists':20s}"
          f" {'robot resists':20s}")  # fmt: skip
    out["default"] = {}
    for name in names:
        log, _, _ = bench.run(name, {"scenario.duration": duration})
        s, e = safety_metrics(log), effort_metrics(log)
        out["default"][name] = {
            "safety": s,
            "effort": e,
            "metrics": compute_metrics(log),
            "events": log.events,
        }
        first = f"  first: {s['first_stop_kind']} {s['first_stop_joint']} at " \
                f"{s['first_stop_s']:.3f} s" if s["safety_stops"] else ""  # fmt: skip
        print(
            f"{name:10s} {s['safety_stops']:5d}  {_fmt(e['patient_work_per_cycle_j']):24s} "
            f"{_fmt(e['robot_assist_fraction']):20s} {_fmt(e['robot_resist_fraction']):20s}{first}"
        )


def section_resist(bench: Bench, names, out: dict) -> None:
    config = bench.config
    T = bench.reference.period
    onset = 2.0 * T + 0.8 * T  # mid-swing of the third cycle
    knee = [j for j, n in enumerate(bench.robot.joint_names) if "knee" in n][0]
    qd = bench.reference.evaluate(np.array([onset]))[1][0, knee]
    torque = -np.sign(qd) * 80.0  # against the knee's motion at the onset
    hold = float(config["safety"]["interaction_time"])
    print(
        f"\n2. A patient who resists hard mid-swing: {torque:+.0f} N·m at the knee from "
        f"t = {onset:.3f} s (knee moving at {qd:+.2f} rad/s), threshold "
        f"{config['safety']['interaction_limit']} N·m for {hold} s"
    )
    out["resist"] = {"onset_s": onset, "torque_nm": torque, "configured_s": hold, "runs": {}}
    for name in names:
        log, _, _ = bench.run(
            name,
            {
                "scenario.duration": onset + 1.0,
                "patient.resist_torque": {bench.robot.joint_names[knee]: float(torque),
                                          "default": 0.0},
                "patient.resist_start": onset,
                "patient.resist_duration": 0.5,
            },
        )  # fmt: skip
        stops = log.stops
        if stops:
            delay = stops[0]["time"] - onset
            line = (
                f"stop: {stops[0]['kind']} at {stops[0]['joint']}, t = {stops[0]['time']:.3f} s, "
                f"{delay * 1000:.0f} ms after the onset (configured {hold * 1000:.0f} ms)"
            )
        else:
            delay, line = None, "no stop"
        peak = float(np.max(np.abs(log.tau_e[:, knee])))
        print(f"  {name:10s} {line}; peak |τ_e| at the knee {peak:.1f} N·m")
        out["resist"]["runs"][name] = {"events": log.events, "delay_s": delay, "peak_nm": peak}


def section_start(bench: Bench, names, out: dict) -> None:
    from exopin.simulation.metrics import safety_metrics

    print("\n3. First-second peak torque rate [N·m/s] per joint, and |τ(0)| [N·m]")
    out["smooth_start"] = {}
    for name in names:
        row = {}
        for blend in (0.0, 0.5):
            log, _, _ = bench.run(name, {"scenario.duration": 1.2, "limits.smooth_start_s": blend})
            row[blend] = safety_metrics(log)
        out["smooth_start"][name] = {str(k): v for k, v in row.items()}
        print(
            f"  {name:10s} abrupt {_fmt(row[0.0]['torque_rate_peak_first_second'], 0):24s} "
            f"smooth 0.5 s {_fmt(row[0.5]['torque_rate_peak_first_second'], 0):24s} "
            f"|τ(0)| {_fmt(row[0.0]['initial_torque_nm'], 1)} -> "
            f"{_fmt(row[0.5]['initial_torque_nm'], 1)}"
        )


def section_realism(bench: Bench, names, duration: float, out: dict) -> None:
    from exopin.simulation.metrics import compute_metrics

    keys = ("rms_error_steady_deg", "interaction_rms_nm", "torque_rms_nm", "chattering")
    print(f"\n4. Actuator realism off -> on ({REALISM}), {duration:g} s")
    print(f"{'controller':10s} {'metric':22s} {'off':30s} {'on':30s}")
    out["realism"] = {"settings": REALISM, "runs": {}}
    for name in names:
        res = {}
        for label, extra in (("off", {}), ("on", REALISM)):
            log, _, _ = bench.run(name, {"scenario.duration": duration, **extra})
            res[label] = {
                "metrics": compute_metrics(log),
                "stops": len(log.stops),
                "events": log.events,
            }
        out["realism"]["runs"][name] = res
        for key in keys:
            digits = 0 if key == "chattering" else 3
            print(
                f"{name:10s} {key:22s} {_fmt(res['off']['metrics'][key], digits):30s} "
                f"{_fmt(res['on']['metrics'][key], digits):30s}"
            )
        first = next((e for e in res["on"]["events"] if e["stop"]), None)
        note = (
            f"  ({first['kind']} at {first['joint']}, t = {first['time']:.3f} s: the rows above "
            "then mix the controller with the supervisor's damping mode)"
            if first
            else ""
        )
        print(
            f"{name:10s} {'safety_stops':22s} {res['off']['stops']:<30d} {res['on']['stops']}{note}"
        )


def section_energy(bench: Bench, cycles: int, out: dict) -> None:
    from exopin.control.energy import EnergyTank, production_by_joint, tabulated_energy

    T = bench.reference.period
    duration = cycles * T
    print(f"\n5. IMP-ASMC, {cycles} gait cycles ({duration:.1f} s): energy produced by the varying "
          "impedance with τ_e ≠ 0")  # fmt: skip
    base = {"scenario.duration": duration}
    log, _, _ = bench.run("imp-asmc", base, log_impedance=True)
    x = log.extra
    e = tabulated_energy(log.t, T, x["xi"], x["xi_dot"], x["tau_e_meas"], bench.table)
    by_joint = production_by_joint(log.t, x["xi"], x["xi_dot"], bench.table)
    phase = e.produced_by_phase(10)
    print(
        f"  no tank (midpoint rule): produced {e.total_produced():.4f} J (net Σ P = "
        f"{e.produced.sum():+.4f} J), input {e.input.sum():+.4f} J, dissipated "
        f"{e.dissipation.sum():.4f} J; per joint (first order) {_fmt(by_joint, 4)} J"
    )
    print(f"    by gait phase (10 % bins) {_fmt(phase, 4)} J")
    out["energy"] = {
        "cycles": cycles,
        "no_tank": {
            "produced_j": e.total_produced(),
            "net_j": float(e.produced.sum()),
            "input_j": float(e.input.sum()),
            "dissipated_j": float(e.dissipation.sum()),
            "by_joint_j": by_joint.tolist(),
            "by_phase_j": phase.tolist(),
            "interaction_rms_nm": np.sqrt(np.mean(log.tau_e**2, axis=0)).tolist(),
            "interaction_peak_nm": np.max(np.abs(log.tau_e), axis=0).tolist(),
        },
    }
    print(f"  {'tank':34s} {'produced [J]':>12s} {'held ticks':>10s} {'RMS |τ_e| [N·m]':24s}"
          " peak |τ_e| [N·m]")  # fmt: skip
    rms0 = np.sqrt(np.mean(log.tau_e**2, axis=0))
    print(f"  {'none (midpoint rule)':34s} {e.total_produced():12.4f} {0:10d} {_fmt(rms0):24s} "
          f"{_fmt(np.max(np.abs(log.tau_e), axis=0))}")  # fmt: skip
    tanks = {
        "unlimited (never refuses)": EnergyTank(1e9, 0.0, np.inf),
        "T0 = 1 J, T_max = 2 J": EnergyTank(1.0, 0.01, 2.0),
        "T0 = 0.05 J, T_max = 0.1 J": EnergyTank(0.05, 0.01, 0.1),
        "budget 0.5 J (no harvest)": EnergyTank(0.51, 0.01, 0.51, harvest=0.0),
        "budget 0.1 J (no harvest)": EnergyTank(0.11, 0.01, 0.11, harvest=0.0),
    }
    out["energy"]["tanks"] = {}
    for label, tank in tanks.items():
        log_t, c, _ = bench.run("imp-asmc", base, tank=tank, log_impedance=True)
        rms = np.sqrt(np.mean(log_t.tau_e**2, axis=0))
        peak = np.max(np.abs(log_t.tau_e), axis=0)
        print(f"  {label:34s} {c.produced_energy:12.4f} {c.held_ticks:10d} {_fmt(rms):24s} "
              f"{_fmt(peak)}")  # fmt: skip
        out["energy"]["tanks"][label] = {
            "initial_j": tank.initial,
            "minimum_j": tank.minimum,
            "maximum_j": tank.maximum,
            "produced_j": c.produced_energy,
            "held_ticks": c.held_ticks,
            "interaction_rms_nm": rms.tolist(),
            "interaction_peak_nm": peak.tolist(),
            "min_tank_j": float(np.min(log_t.extra["tank_energy"])),
        }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_config_option(p)
    p.add_argument("--duration", type=float, default=10.0, help="seconds of sections 1 and 4")
    p.add_argument("--cycles", type=int, default=10, help="gait cycles of section 5")
    p.add_argument("--controllers", default="all", help="comma-separated names or all")
    p.add_argument("--sections", default="12345", help="which sections to run, e.g. 125")
    p.add_argument("--json", help="write every figure to this JSON file")
    args = p.parse_args(argv)
    if args.json:  # checked before the sections run, not after them
        from exopin.cli.common import check_output_file

        check_output_file(args.json, "--json")

    from exopin.cli.common import load_config_or_print
    from exopin.scenario import parse_controllers

    start = time.perf_counter()
    config = load_config_or_print(args)
    if config is None:  # --print-config: printed, no work
        return 0
    names = parse_controllers(args.controllers)
    bench = Bench(config)
    out: dict = {"controllers": list(names), "joint_names": list(bench.robot.joint_names)}
    if "1" in args.sections:
        section_stops(bench, names, args.duration, out)
    if "2" in args.sections:
        section_resist(bench, [n for n in ("imp-asmc", "asmc") if n in names] or names, out)
    if "3" in args.sections:
        section_start(bench, names, out)
    if "4" in args.sections:
        section_realism(bench, names, args.duration, out)
    if "5" in args.sections:
        section_energy(bench, args.cycles, out)
    out["wall_time_s"] = time.perf_counter() - start
    from exopin.reports.readme import provenance

    out["provenance"] = provenance(sys.argv)  # the commit and source hash of these figures
    print(f"\n(wall time {out['wall_time_s']:.0f} s)")
    if args.json:
        write_text_atomic(args.json, json.dumps(out, indent=2, default=float) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(cli_run(main))
