"""The lab-gait demonstration: a recorded crouch gait assisted toward the normative gait.

docs/guides/lab-gait-data.md shows it; ``exopin gallery --lab-gait`` writes it.

1. Writes ``lab_gait_crouch_trial.c3d``: four cycles of the shipped crouch gait (OpenSim's
   crouch2.mot, :func:`exopin.reference.crouch_table`), 1.25-1.35 s each, at 200 Hz in Plug-in
   Gait signs, with Foot Strike events as Nexus writes them (a lab's recording of a
   pathological gait).
2. Runs ``exopin simulate --patient-gait lab_gait_crouch_trial.c3d`` for IMP-ASMC (compliant)
   and ASMC (rigid), θ_d the normative ``natural`` gait, and once with the default intent
   (``patient.gait = therapist``) for comparison; the supervisor off (it stops the crouch runs
   at once on their interaction torque, which the summary reports), once with it on.
3. Writes ``lab_gait_cycles.png`` (the trial's cycles, their mean ± SD against the normative
   gait), ``lab_gait_assist.png`` (θ_d, θ_h and θ over the last cycle) and
   ``lab_gait_summary.md`` (the numbers the guide shows, a generated block).

Needs the lab extra (ezc3d).
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np

from exopin.cli.common import atomic_path, write_text_atomic
from exopin.errors import ExopinError
from exopin.reference.lab import lab_average

JOINTS = ("hip_abduction", "hip_flexion", "knee_flexion")
DURATIONS = (1.3, 1.25, 1.35, 1.3)
RATE = 200.0


def write_trial(path: Path) -> None:
    """The crouch trial (module docstring, step 1)."""
    from exopin.reference import GaitTrajectory, crouch_table
    from exopin.reference.c3d import write_c3d
    from exopin.reference.recording import Event

    table = crouch_table()
    crouch = GaitTrajectory(
        table.percent,
        np.stack([table.column("hip_adduction_r"), table.column("hip_flexion_r"),
                  -table.column("knee_angle_r"), table.column("ankle_angle_r")], axis=1),
        ("add", "flex", "knee", "ankle"), 1.0, harmonics=10,
    )  # fmt: skip
    strikes = 0.4 + np.r_[0.0, np.cumsum(DURATIONS)]
    t = np.arange(int((strikes[-1] + 0.4) * RATE)) / RATE
    k = np.clip(np.searchsorted(strikes, t, side="right") - 1, 0, len(DURATIONS) - 1)
    phase = np.mod((t - strikes[k]) / np.asarray(DURATIONS)[k], 1.0)
    q = np.degrees(crouch.evaluate(phase)[0])
    z = np.zeros_like(t)
    angles = {
        "Patient:RHipAngles": np.c_[q[:, 1], q[:, 0], z],  # PiG: flexion +, adduction +
        "Patient:RKneeAngles": np.c_[q[:, 2], z, z],
        "Patient:RAnkleAngles": np.c_[q[:, 3], z, z],
    }
    events = [Event("Right", "Foot Strike", float(s)) for s in strikes]
    events += [
        Event("Right", "Foot Off", float(s + 0.62 * d))
        for s, d in zip(strikes, DURATIONS, strict=False)
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    write_c3d(path, angles, RATE, events)


def simulate(out: Path, *options: str) -> dict:
    """``exopin simulate`` of IMP-ASMC and ASMC with ``options``; its ``metrics.json``."""
    from exopin.cli.cmd_simulate import main

    args = ["--controller", "imp-asmc,asmc", "--duration", "6.6", "--no-plots", "--workers", "1"]
    if main([*args, "--out", str(out), *options]) != 0:
        raise ExopinError(f"exopin simulate {' '.join(options)} failed")
    return json.loads((out / "metrics.json").read_text())


def figures(out: Path, avg, logs: Path) -> None:
    """The trial's cycles against the normative gait, and the assisted runs' last cycle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from exopin.reference import schwartz_table

    normal = schwartz_table("Free")
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4), constrained_layout=True)
    for ax, name in zip(axes, JOINTS, strict=True):
        c = avg.columns.index(name)
        for cycle in avg.cycles:
            ax.plot(avg.percent, cycle[:, c], color="0.75", lw=0.8)
        ax.fill_between(avg.percent, avg.mean[:, c] - avg.sd[:, c], avg.mean[:, c] + avg.sd[:, c],
                        color="C3", alpha=0.25)  # fmt: skip
        ax.plot(avg.percent, avg.mean[:, c], color="C3", label="crouch trial: mean ± SD")
        ax.plot(normal.percent, normal.column(name), "k--", label="normative (Schwartz, Free)")
        ax.set(title=name, xlabel="gait cycle [%]", ylabel="[deg]")
    axes[0].legend(fontsize=8)
    with atomic_path(out / "lab_gait_cycles.png") as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    fig, axes = plt.subplots(2, 3, figsize=(12, 6), sharex=True, constrained_layout=True)
    for row, controller in enumerate(("imp-asmc", "asmc")):
        log = np.load(logs / f"{controller}.npz", allow_pickle=True)
        t, period = log["t"], float(log["period"])
        last = t >= t[-1] - period
        for j, name in enumerate(JOINTS):
            ax = axes[row, j]
            ax.plot(t[last], np.degrees(log["q_d"][last, j]), "k--", label="θ_d (normative)")
            ax.plot(t[last], np.degrees(log["q_h"][last, j]), "C3", label="θ_h (crouch intent)")
            ax.plot(t[last], np.degrees(log["q"][last, j]), "C0", label="θ (the leg)")
            ax.set(title=f"{controller}: {name}", ylabel="[deg]")
            ax.set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8)
    with atomic_path(out / "lab_gait_assist.png") as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def summary(out: Path, crouch: dict, default: dict, stopped: dict, avg) -> None:
    """The guide's table (``lab_gait_summary.md``) from the runs' metrics."""
    lines = [
        f"Trial: {len(avg.origins)} right cycles from the Foot Strike events, "
        f"{avg.duration:.2f} s on average, run on θ_d's period "
        f"{crouch['scenario']['period_s']:g} s.",
        "",
        "| controller | patient's intent θ_h | RMS error to θ_d [deg] (hip abd., hip flex., knee) "
        "| RMS interaction torque [N·m] | peak interaction [N·m] |",
        "|---|---|---|---|---|",
    ]
    stops = ", ".join(
        f"{n} at {stopped['controllers'][n]['stopped_at_s']:.2f} s "
        f"({stopped['controllers'][n]['stop_kind']}, {stopped['controllers'][n]['stop_joint']})"
        for n in ("imp-asmc", "asmc")
    )
    lines.insert(1, f"With the default safety supervisor on, the crouch intent stops: {stops}.")
    lines.insert(2, "The runs below have the supervisor off (safety.enabled = false).")
    for label, metrics in (("crouch trial", crouch), ("θ_d (therapist)", default)):
        for name in ("imp-asmc", "asmc"):
            m = metrics["controllers"][name]
            rms = ", ".join(f"{v:.2f}" for v in m["rms_error_desired_deg"])
            tau = ", ".join(f"{v:.1f}" for v in m["interaction_rms_nm"])
            peak = ", ".join(f"{v:.1f}" for v in m["interaction_peak_nm"])
            stop = f" (stopped at {m['stopped_at_s']:.2f} s)" if m.get("stopped_at_s") else ""
            lines.append(f"| {name}{stop} | {label} | {rms} | {tau} | {peak} |")
    write_text_atomic(out / "lab_gait_summary.md", "\n".join(lines) + "\n")


#: The files :func:`write_lab_gait` writes into the gallery.
FILES = (
    "lab_gait_crouch_trial.c3d",
    "lab_gait_cycles.png",
    "lab_gait_assist.png",
    "lab_gait_summary.md",
)


def write_lab_gait(out: str | Path) -> list[Path]:
    """Write the demonstration's :data:`FILES` into ``out`` (module docstring)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    trial = out / FILES[0]
    write_trial(trial)
    with tempfile.TemporaryDirectory() as tmp:
        off = Path(tmp) / "no_supervisor.toml"
        off.write_text("[safety]\nenabled = false\n")
        stopped = simulate(Path(tmp) / "stopped", "--patient-gait", str(trial))
        crouch = simulate(Path(tmp) / "crouch", "--patient-gait", str(trial), "--config", str(off))
        default = simulate(Path(tmp) / "default", "--config", str(off))
        avg = lab_average(trial)  # the trial's mean cycle, for both
        figures(out, avg, Path(tmp) / "crouch")
    summary(out, crouch, default, stopped, avg)
    return [out / name for name in FILES]
