"""The paper's experiment in one call: seven controllers, two trajectories, Table 2 and verdicts."""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from exopin.cli.common import atomic_path, write_text_atomic
from exopin.errors import ConfigError
from exopin.reports.figures import markdown_table, observer_start_png
from exopin.reports.verdicts import judge
from exopin.scenario import CONTROLLER_NAMES
from exopin.simulation.comparison import (
    DEFAULT_COMPARISON_BATCH,
    STOP_MARK,
    format_table,
    stop_notes,
    submit_comparison,
    worker_pool,
    write_output_sets,
)
from exopin.simulation.metrics import METRIC_KEYS

TRAJECTORIES = ("natural", "second")
TABLE2_CONTROLLERS = ("imp-asmc", "imp-smc", "imp-ctc", "astsm")
#: The rows of the README's per-gait table (the impedance controllers first), and their labels.
PAPER_ROWS = ("imp-asmc", "imp-smc", "imp-ctc", "astsm", "asmc", "smc", "ctc")
PAPER_LABELS = {"astsm": "ASTSM (fixed imp.)"}
#: The columns of the README's per-gait table: (heading, metric key, decimals).
PAPER_COLUMNS = (
    ("RMS error vs θ_track, steady [deg]", "rms_error_steady_deg", 2),
    ("RMS error vs θ_d [deg]", "rms_error_desired_deg", 2),
    ("RMS τ_e [N·m]", "interaction_rms_nm", 2),
    ("peak \\|τ\\| [N·m]", "torque_peak_nm", 0),
    ("chattering [N·m/s]", "chattering", 0),
    ("observer RMS error [rad/s]", "observer_rms_velocity_error", 2),
)
#: Significant digits of every number in ``paper_metrics.json``. The reproduction is bit-identical
#: from its seed on one machine (any precision would compare equal there); four digits catch any
#: change of 0.05 % or more while leaving room for the last-bit differences of another BLAS.
METRICS_DIGITS = 4
#: The compact outputs of the reproduction, written into ``--out`` and into the gallery; CI
#: regenerates them and compares them with the committed ones (``viz/``).
GALLERY_FILES = (
    "paper_natural.md",
    "paper_second.md",
    "table2.md",
    "paper_verdicts.md",
    "paper_metrics.json",
)


def check_duration(config: Mapping[str, Any]) -> None:
    """Refuse runs not longer than one gait cycle (the paper's metrics start after the first).

    Raises:
        ConfigError: ``scenario.duration`` <= ``scenario.period``.
    """
    sc = config["scenario"]
    duration, period = float(sc["duration"]), float(sc.get("period", 1.1))
    if not duration > period:  # Table 2 and the verdicts are "after the first cycle": empty
        raise ConfigError(
            f"scenario.duration = {duration:g} s is not longer than one gait cycle "
            f"(T = {period:g} s): the paper's metrics (Table 2, the verdicts) are taken after "
            f"the first cycle and would be empty; give --duration of at least {2 * period:g} s"
        )


def reproduce(
    config: Mapping[str, Any],
    out_dir: str | Path,
    plots: bool = True,
    workers: int | None = None,
    progress: Callable[[str], None] | None = None,
    gallery: str | Path | None = None,
    batch: int = DEFAULT_COMPARISON_BATCH,
) -> str:
    """Run all seven controllers on both trajectories; write every output; return the report.

    The runs go in batches of ``batch`` controllers of one trajectory (default: one batch of all
    seven per trajectory, one per worker); the results do not depend on it.

    The fourteen runs and the figures share one pool of ``workers`` processes (default one per
    core): both trajectories' batches run at once, then the workers draw every figure, Fig 4's
    own two short runs included, while this process writes the logs and tables.

    Besides each trajectory's folder and ``report.md``, writes the compact outputs
    :data:`GALLERY_FILES` into ``out_dir`` (and, if given, into ``gallery``): the README's table
    of each gait (:func:`paper_table`), Table 2 of the natural gait (:func:`table2_markdown`), the
    verdicts of both gaits with the reference's torque demand (:func:`verdicts_markdown`) and
    every metric rounded to :data:`METRICS_DIGITS` significant digits (:func:`paper_metrics`).

    Raises:
        ConfigError: the runs are not longer than one gait cycle (nothing is run or written).
    """
    out = Path(out_dir)
    check_duration(config)
    sections = []
    judged: dict[str, list] = {}
    configs = {}
    for trajectory in TRAJECTORIES:
        cfg = copy.deepcopy(dict(config))
        cfg["scenario"] = {**cfg["scenario"], "trajectory": trajectory}
        configs[trajectory] = cfg
    with worker_pool(workers) as pool:
        pending = {
            t: submit_comparison(c, CONTROLLER_NAMES, pool=pool, batch=batch)
            for t, c in configs.items()
        }
        comparisons = {t: started.result(progress) for t, started in pending.items()}
        # The paper's Fig 4, the observer's estimate converging from a start away from θ̇: drawn
        # by a worker while the others draw the figures of each trajectory; written here.
        start = configs[TRAJECTORIES[0]]
        fig4 = pool.submit(observer_start_png, start) if plots and pool is not None else None
        sets = [(comparison, out / t) for t, comparison in comparisons.items()]
        write_output_sets(sets, plots=plots, pool=pool)  # every figure submitted at once
        if plots:
            png = observer_start_png(start) if fig4 is None else fig4.result()
            with atomic_path(out / "fig4_observer.png") as tmp:
                tmp.write_bytes(png)
    for trajectory, comparison in comparisons.items():
        cfg = configs[trajectory]
        joints = comparison.scenario["joint_names"]
        log = comparison.logs["imp-asmc"]
        steady = log.steady()
        velocity_rms = np.sqrt(np.mean(log.qd_d[steady] ** 2, axis=0)).tolist()
        verdicts = judge(comparison.metrics, velocity_rms)
        judged[trajectory] = verdicts
        sections.append(
            f"## {trajectory} gait (seed {cfg['scenario']['seed']}, uncertainty "
            f"{cfg['scenario']['uncertainty']:.0%}, patient {cfg['patient']['model']})\n\n"
            + table2_markdown(comparison.metrics, joints, trajectory)
            + "\n"
            + "\n".join(f"- {v.line()}" for v in verdicts)
            + "\n\n```\n"
            + format_table(comparison)
            + "\n```\n"
        )
    report = "# exopin reproduction of Bakhtiari et al. (2024)\n\n" + "\n".join(sections)
    write_text_atomic(out / "report.md", report)
    results = {t: c.to_json() for t, c in comparisons.items()}
    compact = {f"paper_{t}.md": paper_table(r) for t, r in results.items()}
    natural = comparisons["natural"]
    compact["table2.md"] = table2_markdown(
        natural.metrics, natural.scenario["joint_names"], "natural"
    )
    compact["paper_verdicts.md"] = verdicts_markdown(
        {t: c.scenario for t, c in comparisons.items()}, judged
    )
    velocity = {}
    for trajectory, comparison in comparisons.items():
        log = comparison.logs["imp-asmc"]
        velocity[trajectory] = np.sqrt(np.mean(log.qd_d[log.steady()] ** 2, axis=0)).tolist()
    compact["paper_metrics.json"] = (
        json.dumps(paper_metrics(results, velocity), indent=1, allow_nan=False) + "\n"
    )
    for folder in (out, *(() if gallery is None else (Path(gallery),))):
        for name in GALLERY_FILES:
            write_text_atomic(folder / name, compact[name])
    if plots and gallery is not None:  # Fig 4 is shown in the gallery (not compared by CI)
        with atomic_path(Path(gallery) / "fig4_observer.png") as tmp:
            tmp.write_bytes((out / "fig4_observer.png").read_bytes())
    return report


def verdicts_markdown(
    scenarios: Mapping[str, Mapping[str, Any]], verdicts: Mapping[str, Sequence[Any]]
) -> str:
    """The README's single-seed verdicts: each claim's word and the numbers it rests on, per gait.

    Args:
        scenarios: each gait's ``metrics.json`` scenario (seed, uncertainty, patient, the
            reference's torque demand and the effort limits).
        verdicts: each gait's :func:`exopin.reports.verdicts.judge`, in the report's order.

    Returns:
        Markdown: per gait, one bullet per verdict (``**word**: claim — numbers``), then the peak
        torque demand of the reference against the effort limits.
    """
    lines = []
    for trajectory, found in verdicts.items():
        scenario = scenarios[trajectory]
        sc = scenario["config"]["scenario"]
        lines += [
            f"**{trajectory} gait** (seed {sc['seed']}, uncertainty {sc['uncertainty']:.0%}, "
            f"patient {scenario['config']['patient']['model']})",
            "",
        ]
        lines += [f"- **{v.word}**: {v.claim} — {v.detail}" for v in found]
        demand = scenario.get("reference_demand") or {}
        if demand.get("peak_torque_nm"):
            peaks = ", ".join(f"{x:.1f}" for x in demand["peak_torque_nm"])
            limits = ", ".join(f"{x:g}" for x in scenario["effort_limits_nm"])
            lines.append(
                f"- the reference's torque demand (peak RNEA torque of the nominal model along "
                f"θ_d) per joint: {peaks} N·m, against the effort limits {limits} N·m"
            )
        lines.append("")
    return "\n".join(lines)


def table2_markdown(
    metrics: Mapping[str, Mapping[str, Any]], joints: Sequence[str], trajectory: str
) -> str:
    """The paper's Table 2 of one gait: the mean absolute error after the first cycle [deg].

    Two Markdown tables of :data:`TABLE2_CONTROLLERS`: against the reference each controller
    tracks (θ_r), and against the therapist's θ_d.
    """
    return (
        markdown_table(
            metrics,
            joints,
            "mean_abs_error_steady_deg",
            TABLE2_CONTROLLERS,
            f"Table 2 ({trajectory} gait): mean absolute tracking error after the first cycle "
            "[deg], against the reference each controller tracks (θ_r)",
        )
        + "\n"
        + markdown_table(
            metrics,
            joints,
            "mean_abs_error_desired_deg",
            TABLE2_CONTROLLERS,
            f"Against the therapist's θ_d ({trajectory} gait) [deg]",
        )
    )


def _cell(values: Sequence[float], digits: int) -> str:
    return ", ".join("n/a" if not math.isfinite(v) else f"{v:.{digits}f}" for v in values)


def paper_table(results: Mapping[str, Any]) -> str:
    """The README's table of one gait: a row per controller, :data:`PAPER_COLUMNS` per joint.

    Args:
        results: the content of the gait's ``metrics.json``
            (:meth:`exopin.simulation.comparison.Comparison.to_json`).

    Returns:
        The Markdown table; a controller the safety supervisor stopped is marked ``†``, with a
        note under the table (:func:`exopin.simulation.comparison.stop_notes`).
    """
    controllers = results["controllers"]
    stopped = {
        name
        for name, entry in controllers.items()
        if any(e["stop"] for e in entry.get("events", ()))
    }
    head = "| controller | " + " | ".join(h for h, _, _ in PAPER_COLUMNS) + " |"
    lines = [head, "|---" * (len(PAPER_COLUMNS) + 1) + "|"]
    for name in PAPER_ROWS:
        if name not in controllers:
            continue
        label = PAPER_LABELS.get(name, name.upper()) + (f" {STOP_MARK}" if name in stopped else "")
        cells = [_cell(controllers[name][key], digits) for _, key, digits in PAPER_COLUMNS]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    notes = stop_notes(results, upper=True)
    return "\n".join(lines + ([""] + notes if notes else [])) + "\n"


def _round(value: Any, digits: int = METRICS_DIGITS) -> Any:
    """``value`` with every float rounded to ``digits`` significant digits (NaN: None)."""
    if isinstance(value, float):
        return None if not math.isfinite(value) else float(f"{value:.{digits}g}")
    if isinstance(value, Mapping):
        return {k: _round(v, digits) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_round(v, digits) for v in value]
    return value


def paper_metrics(
    results: Mapping[str, Mapping[str, Any]], velocity_rms: Mapping[str, Sequence[float]]
) -> dict[str, Any]:
    """Every metric of the reproduction, rounded to :data:`METRICS_DIGITS` significant digits.

    Args:
        results: the content of each gait's ``metrics.json``, by trajectory.
        velocity_rms: the RMS of θ̇_d after the first cycle per joint [rad/s], by trajectory (the
            scale of the observer's verdict).

    Returns:
        ``{"precision", "gaits": {trajectory: {"joint_names", "seed", "reference_velocity_rms",
        "controllers": {name: {metric: [per joint], "stopped_at_s", "stop_kind",
        "stop_joint"}}}}}``; no wall times (they are not reproducible).
    """
    gaits = {}
    for trajectory, result in results.items():
        scenario = result["scenario"]
        controllers = {}
        for name, entry in result["controllers"].items():
            controllers[name] = {key: _round(entry[key]) for key in METRIC_KEYS} | {
                key: _round(entry.get(key)) for key in ("stopped_at_s", "stop_kind", "stop_joint")
            }
        gaits[trajectory] = {
            "joint_names": list(scenario["joint_names"]),
            "seed": scenario["config"]["scenario"]["seed"],
            "reference_velocity_rms_rad_s": _round(list(velocity_rms[trajectory])),
            "controllers": controllers,
        }
    return {"precision": f"{METRICS_DIGITS} significant digits", "gaits": gaits}
