"""The safety report: what a clinical-engineering review asks of a controller with a patient inside.

For a configuration (the shipped default scenario, or ``exopin safety --config FILE``), each
numbered section measures one thing and prints its table (:func:`safety_report` runs them):

1. safety stops of every controller, and the patient-effort metrics (work per cycle, the
   fraction of the gait the robot assists / resists) (:func:`section_stops`);
2. a scripted patient who resists hard at the knee mid-swing: when the supervisor stops, against
   the configured time (:func:`section_resist`);
3. the first-second peak torque rate with and without the smooth start (:func:`section_start`);
4. the comparison table with actuator realism (delay, torque lag, friction) off and on
   (:func:`section_realism`);
5. the energy the variable impedance of IMP-ASMC produces over ten gait cycles, without a tank,
   with an unlimited tank (the same piecewise-constant integration, never refused) and with
   energy tanks, and the interaction torques with and without the guard
   (:func:`section_energy`).

Every figure also goes into one dictionary (``exopin safety --json FILE`` writes it; the README's
safety tables are made from it by :data:`exopin.reports.readme.SAFETY_TABLES`).
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

#: Where a section's lines go (``print``, or ``tqdm.write`` under a progress bar).
Emit = Callable[[str], None]
#: The sections, by number: what each measures.
SECTIONS = {
    "1": "safety stops and patient effort",
    "2": "a patient resisting mid-swing",
    "3": "the smooth start",
    "4": "actuator realism",
    "5": "the energy of the variable impedance",
}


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
    """The robot, reference and certified impedance table of one configuration, built once.

    Args:
        config: a validated configuration.
        on_run: called with the controller's name after each run (a progress bar).
    """

    def __init__(self, config: dict, on_run: Callable[[str], None] | None = None):
        from exopin.scenario import build_impedance, build_reference, build_robot, impedance_table

        self.config = config
        self.on_run = on_run
        self.robot = build_robot(config)
        self.reference = build_reference(config, self.robot)
        design = build_impedance(config, self.robot, self.reference.period)
        self.table = impedance_table(
            design, self.reference.period, config["scenario"]["control_dt"]
        )

    def run(self, name: str, overrides: dict | None = None, tank=None, log_impedance=False):
        """One closed loop of controller ``name`` with ``overrides`` (dotted keys) applied.

        Returns:
            ``(log, controller, world)``.
        """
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
        log = run(world, controller)
        if self.on_run is not None:
            self.on_run(name)
        return log, controller, world


def energy_tanks() -> dict[str, Any]:
    """The energy tanks section 5 compares (by label), after its run without a tank."""
    from exopin.control.energy import EnergyTank

    return {
        "unlimited (never refuses)": EnergyTank(1e9, 0.0, np.inf),
        "T0 = 1 J, T_max = 2 J": EnergyTank(1.0, 0.01, 2.0),
        "T0 = 0.05 J, T_max = 0.1 J": EnergyTank(0.05, 0.01, 0.1),
        "budget 0.5 J (no harvest)": EnergyTank(0.51, 0.01, 0.51, harvest=0.0),
        "budget 0.1 J (no harvest)": EnergyTank(0.11, 0.01, 0.11, harvest=0.0),
    }


def _fmt(values, digits=2) -> str:
    return "[" + ", ".join(f"{v:.{digits}f}" for v in values) + "]"


def section_stops(
    bench: Bench, names: Sequence[str], duration: float, out: dict, emit: Emit = print
) -> None:
    """Section 1: each controller's safety stops and the patient-effort metrics."""
    from exopin.simulation.metrics import compute_metrics, effort_metrics, safety_metrics

    emit(f"\n1. Default scenario, {duration:g} s: safety stops and patient effort (per joint)")
    emit(f"{'controller':10s} {'stops':>5s}  {'patient W/cycle [J]':24s} {'robot assists':20s}"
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
        emit(
            f"{name:10s} {s['safety_stops']:5d}  {_fmt(e['patient_work_per_cycle_j']):24s} "
            f"{_fmt(e['robot_assist_fraction']):20s} {_fmt(e['robot_resist_fraction']):20s}{first}"
        )


def section_resist(bench: Bench, names: Sequence[str], out: dict, emit: Emit = print) -> None:
    """Section 2: a patient who resists hard at the knee mid-swing; when the supervisor stops."""
    config = bench.config
    T = bench.reference.period
    onset = 2.0 * T + 0.8 * T  # mid-swing of the third cycle
    knee = [j for j, n in enumerate(bench.robot.joint_names) if "knee" in n][0]
    qd = bench.reference.evaluate(np.array([onset]))[1][0, knee]
    torque = -np.sign(qd) * 80.0  # against the knee's motion at the onset
    hold = float(config["safety"]["interaction_time"])
    emit(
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
        emit(f"  {name:10s} {line}; peak |τ_e| at the knee {peak:.1f} N·m")
        out["resist"]["runs"][name] = {"events": log.events, "delay_s": delay, "peak_nm": peak}


def section_start(bench: Bench, names: Sequence[str], out: dict, emit: Emit = print) -> None:
    """Section 3: the first-second peak torque rate, abrupt and with a 0.5 s smooth start."""
    from exopin.simulation.metrics import safety_metrics

    emit("\n3. First-second peak torque rate [N·m/s] per joint, and |τ(0)| [N·m]")
    out["smooth_start"] = {}
    for name in names:
        row = {}
        for blend in (0.0, 0.5):
            log, _, _ = bench.run(name, {"scenario.duration": 1.2, "limits.smooth_start_s": blend})
            row[blend] = safety_metrics(log)
        out["smooth_start"][name] = {str(k): v for k, v in row.items()}
        emit(
            f"  {name:10s} abrupt {_fmt(row[0.0]['torque_rate_peak_first_second'], 0):24s} "
            f"smooth 0.5 s {_fmt(row[0.5]['torque_rate_peak_first_second'], 0):24s} "
            f"|τ(0)| {_fmt(row[0.0]['initial_torque_nm'], 1)} -> "
            f"{_fmt(row[0.5]['initial_torque_nm'], 1)}"
        )


def section_realism(
    bench: Bench, names: Sequence[str], duration: float, out: dict, emit: Emit = print
) -> None:
    """Section 4: the metrics with actuator realism (:data:`REALISM`) off and on."""
    from exopin.simulation.metrics import compute_metrics

    keys = ("rms_error_steady_deg", "interaction_rms_nm", "torque_rms_nm", "chattering")
    emit(f"\n4. Actuator realism off -> on ({REALISM}), {duration:g} s")
    emit(f"{'controller':10s} {'metric':22s} {'off':30s} {'on':30s}")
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
            emit(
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
        emit(
            f"{name:10s} {'safety_stops':22s} {res['off']['stops']:<30d} {res['on']['stops']}{note}"
        )


def section_energy(bench: Bench, cycles: int, out: dict, emit: Emit = print) -> None:
    """Section 5: the energy IMP-ASMC's varying impedance produces, with and without tanks."""
    from exopin.control.energy import production_by_joint, tabulated_energy

    T = bench.reference.period
    duration = cycles * T
    emit(f"\n5. IMP-ASMC, {cycles} gait cycles ({duration:.1f} s): energy produced by the varying "
          "impedance with τ_e ≠ 0")  # fmt: skip
    base = {"scenario.duration": duration}
    log, _, _ = bench.run("imp-asmc", base, log_impedance=True)
    x = log.extra
    e = tabulated_energy(log.t, T, x["xi"], x["xi_dot"], x["tau_e_meas"], bench.table)
    by_joint = production_by_joint(log.t, x["xi"], x["xi_dot"], bench.table)
    phase = e.produced_by_phase(10)
    emit(
        f"  no tank (midpoint rule): produced {e.total_produced():.4f} J (net Σ P = "
        f"{e.produced.sum():+.4f} J), input {e.input.sum():+.4f} J, dissipated "
        f"{e.dissipation.sum():.4f} J; per joint (first order) {_fmt(by_joint, 4)} J"
    )
    emit(f"    by gait phase (10 % bins) {_fmt(phase, 4)} J")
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
    emit(f"  {'tank':34s} {'produced [J]':>12s} {'held ticks':>10s} {'RMS |τ_e| [N·m]':24s}"
          " peak |τ_e| [N·m]")  # fmt: skip
    rms0 = np.sqrt(np.mean(log.tau_e**2, axis=0))
    emit(f"  {'none (midpoint rule)':34s} {e.total_produced():12.4f} {0:10d} {_fmt(rms0):24s} "
          f"{_fmt(np.max(np.abs(log.tau_e), axis=0))}")  # fmt: skip
    tanks = energy_tanks()
    out["energy"]["tanks"] = {}
    for label, tank in tanks.items():
        log_t, c, _ = bench.run("imp-asmc", base, tank=tank, log_impedance=True)
        rms = np.sqrt(np.mean(log_t.tau_e**2, axis=0))
        peak = np.max(np.abs(log_t.tau_e), axis=0)
        emit(f"  {label:34s} {c.produced_energy:12.4f} {c.held_ticks:10d} {_fmt(rms):24s} "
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


def resist_controllers(names: Sequence[str]) -> list[str]:
    """The controllers of section 2: IMP-ASMC and ASMC among ``names``, else all of them."""
    return [n for n in ("imp-asmc", "asmc") if n in names] or list(names)


def check_sections(sections: str) -> str:
    """``sections`` (e.g. ``"125"``): digits of :data:`SECTIONS`, at least one, none twice.

    Raises:
        ConfigError: another character, none, or a section given twice.
    """
    from exopin.errors import ConfigError

    bad = sorted(set(sections) - set(SECTIONS))
    if not sections or bad or len(set(sections)) != len(sections):
        raise ConfigError(
            f"--sections must be some of the digits {''.join(SECTIONS)}, each at most once "
            f"(e.g. 125), got {sections!r}"
        )
    return sections


def count_runs(names: Sequence[str], sections: str) -> int:
    """The closed loops :func:`safety_report` runs (for a progress bar)."""
    per = {
        "1": len(names),
        "2": len(resist_controllers(names)),
        "3": 2 * len(names),
        "4": 2 * len(names),
        "5": 1 + len(energy_tanks()),
    }
    return sum(per[s] for s in check_sections(sections))


def safety_report(
    config: dict,
    names: Sequence[str],
    sections: str = "12345",
    duration: float = 10.0,
    cycles: int = 10,
    emit: Emit = print,
    on_run: Callable[[str], None] | None = None,
    bench: Bench | None = None,
) -> dict[str, Any]:
    """Run the sections of the safety report; print their tables; return every figure.

    Args:
        config: a validated configuration.
        names: the controllers (sections 1-4; section 5 runs IMP-ASMC).
        sections: which sections, e.g. ``"125"``.
        duration: seconds of each run of sections 1 and 4.
        cycles: gait cycles of section 5.
        emit: where the lines go.
        on_run: called with the controller's name after each closed loop.
        bench: the :class:`Bench` of ``config`` if already built (its ``on_run`` is replaced).

    Returns:
        ``{"controllers", "joint_names", "default", "resist", "smooth_start", "realism",
        "energy"}`` (the sections run).
    """
    check_sections(sections)
    if bench is None:
        bench = Bench(config, on_run)
    else:
        bench.on_run = on_run
    out: dict[str, Any] = {"controllers": list(names), "joint_names": list(bench.robot.joint_names)}
    if "1" in sections:
        section_stops(bench, names, duration, out, emit)
    if "2" in sections:
        section_resist(bench, resist_controllers(names), out, emit)
    if "3" in sections:
        section_start(bench, names, out, emit)
    if "4" in sections:
        section_realism(bench, names, duration, out, emit)
    if "5" in sections:
        section_energy(bench, cycles, out, emit)
    return out
