"""A study's outputs: the per-sample table, the summary, the robustness tables and the verdict.

Written atomically into the study directory (:func:`write_outputs`):

- ``samples.csv``: one row per run and joint: sample, its scenario seed and sampled values,
  trajectory, controller, joint, whether it diverged (and when), the safety supervisor's first
  stop (kind and time; empty if none), then every metric of
  :data:`exopin.simulation.metrics.METRIC_KEYS` (``nan`` for a diverged run). Rows in a fixed
  order, floats written exactly (``repr``): the file is the same bytes whatever executed the study.
- ``summary.json``: the study's definition and fingerprint, the statistics of
  :func:`.statistics.summarise` (with the means of the tuning's objective,
  :class:`.objective.Objective`), the paired comparisons, the intervals of the paper's claims
  (:func:`.statistics.claim_statistics`), the verdicts (:func:`verdicts`: each with its word,
  bound and intervals) and the timing.
- ``table.md``: the robustness tables and the verdict in Markdown.
- ``verdicts.md``: the paper's claims, each one's verdict per gait and the intervals it rests on
  (:func:`verdict_table`), a generated file for inclusion in other documents.
- ``box_<trajectory>.png``: box plots (unless ``plots=False``).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from exopin.cli.common import write_text_atomic
from exopin.reports.verdicts import (
    CHATTERING_RATIO_BOUND,
    OBSERVER_ERROR_BOUND,
    SATURATION_RATE_BOUND,
    Verdict,
    decide,
    describe_intervals,
    interval,
)
from exopin.scenario import CONTROLLER_NAMES
from exopin.simulation.metrics import METRIC_KEYS
from exopin.studies.montecarlo import StudyResult
from exopin.studies.objective import Objective
from exopin.studies.statistics import claim_statistics, compare, summarise

#: The paired comparisons of a summary: IMP-ASMC against each other controller, and impedance
#: against none for the other two inner controllers.
PAIRS = tuple(("imp-asmc", c) for c in CONTROLLER_NAMES if c != "imp-asmc") + (
    ("imp-smc", "smc"),
    ("imp-ctc", "ctc"),
)

_SAMPLE_COLUMNS = (
    ("patient.amplitude_scale", "amplitude_scale"),
    ("patient.lag_fraction", "lag_fraction"),
    ("patient.stiffness", "K_h_nm_per_rad"),
    ("patient.damping", "B_h_nms_per_rad"),
    ("disturbance.amplitude", "disturbance_bound_nm"),
)


def samples_csv(result: StudyResult) -> str:
    """The per-sample metrics table as CSV text (see the module docstring)."""
    samples = {s.index: s for s in result.samples}
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(
        ["sample", "scenario_seed", *(c for _, c in _SAMPLE_COLUMNS), "trajectory", "controller"]
        + ["joint", "diverged", "diverged_at_s", "safety_stop", "stopped_at_s", *METRIC_KEYS]
    )
    for run in result.results:
        sample = samples[run.sample]
        for j, joint in enumerate(result.joint_names):
            drawn = []
            for key, _ in _SAMPLE_COLUMNS:
                value = sample.overrides[key]
                drawn.append(repr(float(value[j] if isinstance(value, list) else value)))
            at = "" if run.diverged_at is None else repr(run.diverged_at)
            stopped = "" if run.stopped_at is None else repr(run.stopped_at)
            metrics = [repr(float(run.metrics[k][j])) for k in METRIC_KEYS]
            writer.writerow(
                [run.sample, sample.scenario_seed, *drawn, run.trajectory, run.controller]
                + [joint, int(run.diverged), at, run.stop or "", stopped, *metrics]
            )
    return buffer.getvalue()


def reference_velocity_rms(config: Mapping[str, Any], trajectory: str) -> list[float]:
    """The RMS of θ̇_d after the first gait cycle per joint [rad/s], as the runs tabulate it.

    The same on every sample of a trajectory (the samples vary the patient and the plant, not
    the therapist's θ_d); NaN when the runs are not longer than one cycle.
    """
    from exopin.scenario import build_reference, build_robot

    sc = config["scenario"]
    robot = build_robot(config)
    reference = build_reference(config, robot, trajectory)
    dt = float(sc["control_dt"])
    t = np.arange(int(round(float(sc["duration"]) / dt))) * dt
    steady = t >= reference.period
    if steady.sum() < 2:
        return [math.nan] * robot.n
    qd_d = reference.evaluate(t)[1]
    return np.sqrt(np.mean(qd_d[steady] ** 2, axis=0)).tolist()


def summarise_study(result: StudyResult) -> dict[str, Any]:
    """The content of ``summary.json``."""
    grouped = result.grouped()
    statistics = summarise(grouped)
    objective = Objective()
    for (trajectory, controller), runs in grouped.items():
        statistics[trajectory][controller]["objective"] = objective.summary(runs)
    comparisons = compare(grouped, PAIRS)
    trajectories = list(dict.fromkeys(t for t, _ in grouped))
    velocity = {t: reference_velocity_rms(result.study.config, t) for t in trajectories}
    out = {
        "study": {"fingerprint": result.fingerprint, **result.study.describe()},
        "joint_names": list(result.joint_names),
        "statistics": statistics,
        "paired": comparisons,
        "claims": claim_statistics(grouped, velocity),
        "timing": result.timing,
    }
    out["verdicts"] = [v.to_json() for v in verdicts(out)]
    return out


def _fmt(values: Sequence[float], digits: int = 3) -> str:
    return ", ".join("n/a" if v is None or math.isnan(v) else f"{v:.{digits}g}" for v in values)


def _interval(p: Mapping[str, float]) -> str:
    return f"{p['mean_difference']:+.3g} [{p['ci_low']:+.3g}, {p['ci_high']:+.3g}]"


def _cells(
    label: str, entries: Sequence[Mapping[str, Any]], joints: Sequence[str], key: str = "estimate"
) -> list[dict[str, Any]]:
    """The interval of each joint's statistics entry (``key``, ``ci_*``): ``verdicts.interval``."""
    return [
        interval(label, joint, _num(e[key]), _num(e["ci_low"]), _num(e["ci_high"]), e["n"])
        for joint, e in zip(joints, entries, strict=True)
    ]


def _num(x: Any) -> float:
    return math.nan if x is None else float(x)


#: How each claim's intervals are made (the ``method`` of its verdicts, shown by verdicts.md).
METHODS = {
    "tracking": "paired t 95 % interval of the mean difference IMP-ASMC − X of "
    "rms_error_steady_deg [deg]",
    "interaction": "paired t 95 % interval of the mean difference of interaction_rms_nm [N·m]",
    "chattering": "paired t 95 % interval of the mean log ratio of chattering, exponentiated: "
    "the geometric mean ratio A/SMC",
    "saturation": "exact (Clopper–Pearson) 95 % interval of the fraction of runs whose "
    "commanded torque reached the limit (a diverged run counts as reaching it)",
    "observer": "one-sample t 95 % interval of the mean of observer_rms_velocity_error / "
    "RMS θ̇_d (after the first cycle)",
    "robust": "exact (Clopper–Pearson) 95 % interval of the fraction of runs",
}


def verdicts(summary: Mapping[str, Any]) -> list[Verdict]:
    """The paper's claims, judged with 95 % intervals over the samples by one rule.

    The rule (:func:`exopin.reports.verdicts.decide`): a claim holds if every interval (per joint,
    and per opponent) lies wholly on the claim's side of its bound, does not hold if some interval
    lies wholly on the other side, and is undecided otherwise. Per trajectory:

    1. IMP-ASMC tracks its reference θ_r better than each other impedance controller (IMP-SMC,
       IMP-CTC, ASTSM): the paired difference of ``rms_error_steady_deg`` below 0.
    2. Impedance lowers the interaction torque (IMP-ASMC vs ASMC, IMP-SMC vs SMC): the paired
       difference of ``interaction_rms_nm`` below 0.
    3. SMC chatters and ASMC does not: the geometric mean ratio of ``chattering``, ASMC/SMC and
       IMP-ASMC/SMC, below :data:`~exopin.reports.verdicts.CHATTERING_RATIO_BOUND` (a tenth).
    4. IMP-ASMC's torques stay within the actuator limits: the fraction of runs whose commanded
       torque reached a joint's limit below :data:`~exopin.reports.verdicts.SATURATION_RATE_BOUND`.
    5. The observer converges: the mean of IMP-ASMC's ``observer_rms_velocity_error`` over the
       RMS of θ̇_d below :data:`~exopin.reports.verdicts.OBSERVER_ERROR_BOUND` (5 %); n/a when the
       runs are not longer than a gait cycle.
    6. IMP-ASMC never diverges and is never stopped by the safety supervisor: the fractions of
       runs below 0 — a "never", which sampling can refute (one run) but not show: at best
       undecided, with the interval's upper end as the rate the samples exclude.

    A claim whose controllers did not run is left out.
    """
    out: list[Verdict] = []
    joints = summary["joint_names"]
    n_samples = summary["study"]["samples"]
    claims = summary.get("claims", {})
    for trajectory, pairs in summary["paired"].items():
        label = f"({trajectory} gait, {n_samples} samples)"
        claim = claims.get(trajectory, {})
        out += _tracking_verdicts(pairs, joints, label, trajectory)
        out += _interaction_verdicts(pairs, joints, label, trajectory)
        out += _chattering_verdicts(claim, joints, label, trajectory)
        out += _saturation_verdicts(claim, joints, label, trajectory)
        out += _observer_verdicts(claim, joints, label, trajectory)
    for trajectory, controllers in summary["statistics"].items():
        if "imp-asmc" in controllers:
            out.append(_robust_verdict(controllers["imp-asmc"], trajectory))
    return out


def _tracking_verdicts(pairs, joints, label: str, gait: str) -> list[Verdict]:
    """Claim 1 of :func:`verdicts`: IMP-ASMC tracks θ_r best of the impedance controllers."""
    opponents = [c for c in ("imp-smc", "imp-ctc", "astsm") if f"imp-asmc vs {c}" in pairs]
    if not opponents:
        return []
    cells = []
    for c in opponents:
        stats_ = pairs[f"imp-asmc vs {c}"]["rms_error_steady_deg"]
        cells += _cells(f"IMP-ASMC − {c.upper()} [deg]", stats_, joints, "mean_difference")
    name = "IMP-ASMC has the lowest tracking error of the impedance controllers"
    return [
        Verdict.judged(
            f"{name} {label}", cells, 0.0, name=name, method=METHODS["tracking"], gait=gait
        )
    ]


def _interaction_verdicts(pairs, joints, label: str, gait: str) -> list[Verdict]:
    """Claim 2 of :func:`verdicts`: impedance lowers the interaction torque, pair by pair."""
    out = []
    for a, b in (("imp-asmc", "asmc"), ("imp-smc", "smc")):
        key = f"{a} vs {b}"
        if key not in pairs:
            continue
        stats_ = pairs[key]["interaction_rms_nm"]
        cells = _cells(f"{a.upper()} − {b.upper()} [N·m]", stats_, joints, "mean_difference")
        rel = _fmt([100 * _num(p["relative"]) for p in stats_], 2)
        name = f"impedance lowers interaction torque, {a.upper()} vs {b.upper()}"
        out.append(
            Verdict.judged(
                f"{name} {label}",
                cells,
                0.0,
                detail=f"{describe_intervals(cells)} ({rel} %)",
                name=name,
                method=METHODS["interaction"],
                gait=gait,
            )
        )
    return out


def _chattering_verdicts(claim, joints, label: str, gait: str) -> list[Verdict]:
    """Claim 3 of :func:`verdicts`: SMC chatters and ASMC does not."""
    if "asmc / smc" not in claim.get("chattering_ratio", {}):
        return []
    cells = []
    for pair, entries in claim["chattering_ratio"].items():
        a, b = (x.strip().upper() for x in pair.split("/"))
        cells += _cells(f"{a} / {b}", entries, joints)
    name = "SMC chatters and ASMC does not (chattering at most a tenth of SMC's)"
    return [
        Verdict.judged(
            f"{name} {label}",
            cells,
            CHATTERING_RATIO_BOUND,
            name=name,
            method=METHODS["chattering"],
            gait=gait,
        )
    ]


def _saturation_verdicts(claim, joints, label: str, gait: str) -> list[Verdict]:
    """Claim 4 of :func:`verdicts`: IMP-ASMC's torques stay within the actuator limits."""
    if "imp-asmc" not in claim.get("saturated", {}):
        return []
    entries = [{**p, "estimate": p["fraction"]} for p in claim["saturated"]["imp-asmc"]]
    cells = _cells("IMP-ASMC runs at the limit", entries, joints)
    name = (
        "IMP-ASMC's torques stay within the actuator limits (the limit reached in fewer "
        f"than {SATURATION_RATE_BOUND:.0%} of runs)"
    )
    return [
        Verdict.judged(
            f"{name} {label}",
            cells,
            SATURATION_RATE_BOUND,
            name=name,
            method=METHODS["saturation"],
            gait=gait,
        )
    ]


def _observer_verdicts(claim, joints, label: str, gait: str) -> list[Verdict]:
    """Claim 5 of :func:`verdicts`: the observer converges (n/a on runs of one cycle or less)."""
    name = f"the observer converges (RMS velocity error < {OBSERVER_ERROR_BOUND:.0%} of RMS θ̇_d)"
    velocity = claim.get("velocity_rms")
    if velocity is not None and not all(_num(v) > 0 for v in velocity):
        return [
            Verdict(
                f"{name} {label}",
                None,
                "no RMS θ̇_d: the runs are not longer than one gait cycle",
                name=name,
                gait=gait,
            )
        ]
    if "imp-asmc" not in claim.get("observer_relative_error", {}):
        return []
    entries = claim["observer_relative_error"]["imp-asmc"]
    cells = _cells("IMP-ASMC RMS(ẑ2 − θ̇) / RMS θ̇_d", entries, joints)
    return [
        Verdict.judged(
            f"{name} {label}",
            cells,
            OBSERVER_ERROR_BOUND,
            name=name,
            method=METHODS["observer"],
            gait=gait,
        )
    ]


def _robust_verdict(entry, trajectory: str) -> Verdict:
    """Claim 6 of :func:`verdicts`: IMP-ASMC never diverges and is never stopped."""
    div, stop = entry["diverged"], entry["stopped"]
    cells = [
        interval(what, "all", _num(p["fraction"]), _num(p["ci_low"]), _num(p["ci_high"]), p["n"])
        for what, p in (("diverged", div), ("stopped", stop))
    ]
    name = "IMP-ASMC never diverges and is never stopped by the safety supervisor"
    return Verdict.judged(
        f"{name} ({trajectory} gait)",
        cells,
        0.0,
        detail=(
            f"diverged {_num(div['fraction']):.3g} of {div['n']} runs (95 % CI "
            f"[{_num(div['ci_low']):.3g}, {_num(div['ci_high']):.3g}]); stopped by the "
            f"safety supervisor {_num(stop['fraction']):.3g} (95 % CI "
            f"[{_num(stop['ci_low']):.3g}, {_num(stop['ci_high']):.3g}])"
        ),
        name=name,
        method=METHODS["robust"],
        gait=trajectory,
    )


def _side(cell: Mapping[str, Any], bound: float, side: str) -> str:
    """✓ wholly on the claim's side of ``bound``, ✗ wholly on the other, ? otherwise."""
    word = decide([(cell["low"], cell["high"])], bound, side)
    return {True: "✓", False: "✗", None: "?"}[word]


def verdict_table(summary: Mapping[str, Any]) -> str:
    """``verdicts.md``: each claim's verdict per gait with the intervals it rests on.

    One row per compared quantity (the first of a claim carries the claim, the gait and the
    verdict), one column per joint: estimate [95 % interval] and ✓ (wholly on the claim's side
    of the bound), ✗ (wholly on the other side) or ? (neither). The words are those of
    :func:`exopin.reports.verdicts.decide` on the same intervals.
    """
    joints = summary["joint_names"]
    st = summary["study"]
    found = [Verdict.from_json(v) for v in summary["verdicts"]]
    lines = [
        f"# The paper's claims over {st['samples']} sampled plants and patients per gait",
        "",
        f"Generated by `scripts/robustness.py` (study seed {st['seed']}, {st['samples']} samples, "
        f"uncertainty ±{st['uncertainty']:.0%}, {st['duration_s']:g} s runs, controllers "
        f"{', '.join(st['controllers'])}; fingerprint `{st['fingerprint'][:12]}`): do not edit.",
        "",
        "A claim **holds** if every interval lies wholly on the claim's side of its bound (✓), "
        "**does not hold** if some interval lies wholly on the other side (✗), and is "
        "**undecided** otherwise (? : an interval contains the bound). 95 % intervals over the "
        "study's samples; two controllers are compared on the same samples (paired).",
    ]
    if st["samples"] < 30:
        lines += ["", f"**Only {st['samples']} samples per gait: an illustration, not evidence.**"]
    lines += [
        "",
        "| claim | gait | verdict | compared (claim) | " + " | ".join(joints) + " |",
        "|---|---|---|---|" + "---|" * len(joints),
    ]
    methods: dict[str, str] = {}
    for v in found:
        name = v.name or v.claim
        if v.method:
            methods.setdefault(v.method, name)
        groups: dict[str, dict[str, dict]] = {}
        for cell in v.intervals:
            groups.setdefault(cell["label"], {})[cell["joint"]] = cell
        if not groups:
            lines.append(f"| {name} | {v.gait} | **{v.word}** | {v.detail} |" + " |" * len(joints))
            continue
        relation = "<" if v.side == "below" else ">"
        if v.method == METHODS["robust"]:  # fractions of runs against 0: "never"
            relation = "never:"
        for row, (label, cells) in enumerate(groups.items()):
            first = row == 0
            head = f"| {name} | {v.gait} | **{v.word}** |" if first else "| | | |"
            if set(cells) == {"all"}:
                cell = cells["all"]
                values = [_cell(cell, v.bound, v.side)] + [""] * (len(joints) - 1)
            else:
                values = [_cell(cells[j], v.bound, v.side) if j in cells else "" for j in joints]
            lines.append(f"{head} {label} ({relation} {v.bound:g}) | " + " | ".join(values) + " |")
    lines += ["", "Intervals:", ""]
    lines += [f"- {name}: {method}." for method, name in methods.items()]
    return "\n".join(lines) + "\n"


def _cell(cell: Mapping[str, Any], bound: float, side: str) -> str:
    est, low, high = (_num(cell[k]) for k in ("estimate", "low", "high"))
    text = "n/a" if math.isnan(est) else f"{est:.3g}"
    if low != high or math.isnan(low):
        text += " [" + ", ".join("n/a" if math.isnan(x) else f"{x:.3g}" for x in (low, high))
        text += "]"
    return f"{text} {_side(cell, bound, side)}"


#: The metrics of the robustness tables of ``table.md``.
TABLE_KEYS = (
    "rms_error_steady_deg",
    "rms_error_desired_deg",
    "interaction_rms_nm",
    "torque_rms_nm",
    "chattering",
)


def markdown(summary: Mapping[str, Any], keys: Sequence[str] = TABLE_KEYS) -> str:
    """The robustness tables (mean ± sd, 95th percentile, worst), paired tables and verdicts."""
    joints = summary["joint_names"]
    st = summary["study"]
    lines = [
        f"# Robustness study: {st['samples']} samples, uncertainty ±{st['uncertainty']:.0%}, "
        f"{st['duration_s']:g} s runs, seed {st['seed']}",
        "",
        "Cells per joint (" + ", ".join(joints) + "): mean ± sd (95th percentile; worst).",
    ]
    for trajectory, controllers in summary["statistics"].items():
        lines += ["", f"## {trajectory} gait", ""]
        lines += [
            "| controller | diverged [95 % CI] | stopped by safety [95 % CI] | saturated once "
            "(runs, per joint) | objective J |",
            "|---|---|---|---|---:|",
        ]
        for name, entry in controllers.items():
            div, stop = entry["diverged"], entry["stopped"]
            cost = entry.get("objective", {}).get("cost", math.nan)
            lines.append(
                f"| {name.upper()} | {div['fraction']:.3g} [{div['ci_low']:.2g}, "
                f"{div['ci_high']:.2g}] | {stop['fraction']:.3g} [{stop['ci_low']:.2g}, "
                f"{stop['ci_high']:.2g}] | {_fmt(entry['saturated_fraction'], 2)} | {cost:.3g} |"
            )
        for key in keys:
            lines += ["", f"**{key}**", "", "| controller | " + " | ".join(joints) + " |"]
            lines.append("|---|" + "---|" * len(joints))
            for name, entry in controllers.items():
                m = entry["metrics"][key]
                cells = [
                    f"{m['mean'][j]:.3g} ± {m['std'][j]:.2g} ({m['p95'][j]:.3g}; "
                    f"{m['worst'][j]:.3g})"
                    for j in range(len(joints))
                ]
                lines.append(f"| {name.upper()} | " + " | ".join(cells) + " |")
        pairs = summary["paired"].get(trajectory, {})
        for key in ("rms_error_steady_deg", "interaction_rms_nm"):
            if not pairs:
                break
            lines += ["", f"Paired A − B, **{key}**: mean [95 % t CI] (Wilcoxon p)", ""]
            lines += ["| pair | " + " | ".join(joints) + " |", "|---|" + "---|" * len(joints)]
            for pair, table in pairs.items():
                cells = [f"{_interval(p)} ({p['wilcoxon_p']:.2g})" for p in table[key]]
                lines.append(f"| {pair.upper()} | " + " | ".join(cells) + " |")
    lines += ["", "## Verdicts", ""]
    lines += [f"- {Verdict.from_json(v).line()}" for v in summary["verdicts"]]
    return "\n".join(lines) + "\n"


def nan_to_none(value: Any) -> Any:
    """``value`` with every float NaN (nested in dicts and lists) replaced by None, for JSON."""
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, dict):
        return {k: nan_to_none(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [nan_to_none(v) for v in value]
    return value


def write_outputs(
    result: StudyResult,
    out_dir: str | Path,
    plots: bool = True,
    summary: Mapping[str, Any] | None = None,
) -> list[Path]:
    """Write ``samples.csv``, ``summary.json``, ``table.md``, ``verdicts.md``, the box plots.

    Args:
        result: the study's runs.
        out_dir: the study directory.
        plots: also draw the box plots.
        summary: :func:`summarise_study` of ``result`` if already computed.

    Returns:
        The paths written.
    """
    out = Path(out_dir)
    summary = summarise_study(result) if summary is None else summary
    written = []
    for name, text in (
        ("samples.csv", samples_csv(result)),
        ("summary.json", json.dumps(nan_to_none(summary), indent=1, allow_nan=False) + "\n"),
        ("table.md", markdown(summary)),
        ("verdicts.md", verdict_table(summary)),
    ):
        write_text_atomic(out / name, text)
        written.append(out / name)
    if plots:
        from exopin.studies.plots import box_plots

        written += box_plots(result, out)
    return written
