"""The paper's claims checked against measured numbers: each verdict's word comes from its numbers.

The claims (paper §3 and abstract) and the targets of the default scenario (issue "IMP-ASMC and its
baselines in closed loop"):

1. IMP-ASMC has the lowest tracking error of the impedance controllers (IMP-ASMC, IMP-SMC,
   IMP-CTC, ASTSM), by ``rms_error_steady_deg`` against the reference each tracks, on every joint.
2. Impedance lowers interaction torques: ``interaction_rms_nm`` of IMP-ASMC below ASMC's and of
   IMP-SMC below SMC's, on every joint.
3. SMC chatters and ASMC does not: ``chattering`` of ASMC and IMP-ASMC at most a tenth of SMC's.
4. Torques stay within the actuator limits: IMP-ASMC's commanded torque never reaches them.
5. The observer converges: IMP-ASMC's ``observer_rms_velocity_error`` below 5 % of the RMS joint
   velocity of θ̇_d.
6. Targets: IMP-ASMC ``rms_error_steady_deg`` < 0.5° on every joint; ``interaction_rms_nm`` at most
   half of pure ASMC's on every joint.

The rule (:func:`decide`), one for every verdict, single-seed or statistical: each claim compares
some quantities (one per joint, and per opponent) with a bound, and each quantity is an interval,
a confidence interval over a study's samples (:mod:`exopin.studies.outputs`) or a single run's value
as a point interval [x, x] (:func:`judge`, the illustration of ``scripts/reproduce_paper.py``).
The claim **holds** if every interval lies wholly on the claim's side of the bound, **does not
hold** if some interval lies wholly on the other side, and is **undecided** otherwise (an interval
contains the bound, or is NaN). A verdict that could not be checked (a controller it needs did not
run) has no intervals and reads **n/a**. :class:`Verdict` keeps its intervals and refuses a word
other than the one they give, so the words cannot be kinder than the numbers.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from exopin.errors import ExopinError

Metrics = Mapping[str, Mapping[str, Sequence[float]]]

#: The words of a verdict, by its ``holds``.
WORDS = {True: "holds", False: "does not hold", None: "undecided"}
#: The word of a verdict that could not be checked (no intervals).
NOT_CHECKED = "n/a"
#: The sides of a bound a claim can be on: the quantity below it, or above it.
SIDES = ("below", "above")
#: Claim 3: ASMC's (and IMP-ASMC's) chattering over SMC's is below this.
CHATTERING_RATIO_BOUND = 0.1
#: Claim 4, "no saturation", as a rate: IMP-ASMC's commanded torque reaches a joint's limit in
#: fewer than this fraction of runs. "Never" cannot be shown by sampling (no finite sample puts
#: an interval wholly at 0); 1 in 20 is the usual tolerance, and the exact 95 % interval of 0
#: saturated runs of N falls below it from N = 72 on (1 − 0.025^(1/N) < 0.05).
SATURATION_RATE_BOUND = 0.05
#: Claim 5: the observer's RMS velocity error over the RMS of θ̇_d is below this.
OBSERVER_ERROR_BOUND = 0.05


def _number(x: Any) -> float:
    return math.nan if x is None else float(x)


def decide(
    intervals: Iterable[tuple[float | None, float | None]], bound: float, side: str = "below"
) -> bool | None:
    """The rule of every verdict: holds, does not hold or undecided, from intervals and a bound.

    Args:
        intervals: ``(low, high)`` per compared quantity (a point value as ``(x, x)``); None or
            NaN for a quantity that could not be estimated.
        bound: the claim's bound, in the quantities' unit.
        side: ``"below"`` (the claim is quantity < bound) or ``"above"`` (quantity > bound).

    Returns:
        False if some interval lies wholly on the other side of ``bound``; else True if every
        interval lies wholly on the claim's side; else None (undecided; also with no interval).

    Raises:
        ExopinError: ``side`` is not one of :data:`SIDES` (a programming error).
    """
    if side not in SIDES:
        raise ExopinError(f"side = {side!r} must be one of {SIDES}")
    every_on_claim_side, some_on_other_side, count = True, False, 0
    for low, high in intervals:
        count += 1
        lo, hi = _number(low), _number(high)
        # Comparisons with NaN are False: a NaN interval is on neither side.
        on_claim_side = hi < bound if side == "below" else lo > bound
        on_other_side = lo > bound if side == "below" else hi < bound
        every_on_claim_side &= on_claim_side
        some_on_other_side |= on_other_side
    if some_on_other_side:
        return False
    return True if every_on_claim_side and count else None


def interval(
    label: str,
    joint: str,
    estimate: float,
    low: float | None = None,
    high: float | None = None,
    n: int = 1,
) -> dict[str, Any]:
    """One compared quantity of a verdict: its estimate and interval (a point without them).

    Args:
        label: what is compared (``"IMP-ASMC − IMP-SMC"``, ``"ASMC / SMC"``...).
        joint: the joint's name.
        estimate: the estimate (mean, geometric mean, fraction, or the single run's value).
        low: the interval's lower end; None: the point ``estimate``.
        high: its upper end; None: the point ``estimate``.
        n: the samples (pairs) it rests on.
    """
    estimate = float(estimate)
    return {
        "label": label,
        "joint": joint,
        "estimate": estimate,
        "low": estimate if low is None else float(low),
        "high": estimate if high is None else float(high),
        "n": int(n),
    }


@dataclass(frozen=True)
class Verdict:
    """One claim, what was measured, and the word the measurement gives.

    Attributes:
        claim: the claim, in words (with the gait and the number of samples where they apply).
        holds: True (holds), False (does not hold) or None (undecided, or n/a without
            intervals); always :func:`decide` of ``intervals`` when there are intervals.
        detail: the numbers behind it, in words.
        bound: the claim's bound (in the intervals' unit), or None.
        side: ``"below"`` or ``"above"``: the side of ``bound`` the claim puts the quantities.
        intervals: the compared quantities (:func:`interval`), empty if not checked.
        gait: the trajectory, or ``""``.
        name: the claim without its gait and samples (a table's first column), or ``""``.
        method: how the intervals were made, or ``""``.

    Raises:
        ExopinError: ``holds`` is not what ``intervals`` give (a word kinder, or harsher, than the
            numbers).
    """

    claim: str
    holds: bool | None
    detail: str
    bound: float | None = None
    side: str = "below"
    intervals: tuple[dict[str, Any], ...] = field(default_factory=tuple)
    gait: str = ""
    name: str = ""
    method: str = ""

    def __post_init__(self):
        object.__setattr__(self, "intervals", tuple(dict(i) for i in self.intervals))
        if self.intervals:
            expected = decide(
                ((i["low"], i["high"]) for i in self.intervals), self.bound, self.side
            )
            if self.holds is not expected:
                raise ExopinError(
                    f"verdict {self.claim!r}: holds = {self.holds} but its intervals give "
                    f"{expected} ({WORDS[expected]})"
                )

    @classmethod
    def judged(
        cls,
        claim: str,
        intervals: Sequence[Mapping[str, Any]],
        bound: float,
        side: str = "below",
        detail: str | None = None,
        **kw: Any,
    ) -> Verdict:
        """The verdict the intervals give (:func:`decide`); ``detail`` by default from them too."""
        holds = decide(((i["low"], i["high"]) for i in intervals), bound, side)
        text = describe_intervals(intervals) if detail is None else detail
        return cls(claim, holds, text, bound, side, tuple(intervals), **kw)

    @property
    def word(self) -> str:
        """``holds``, ``does not hold``, ``undecided``, or ``n/a`` (not checked)."""
        if self.holds is None and not self.intervals:
            return NOT_CHECKED
        return WORDS[self.holds]

    def line(self) -> str:
        """One line: ``[word] claim — detail``."""
        return f"[{self.word:>5s}] {self.claim} — {self.detail}"

    def to_json(self) -> dict[str, Any]:
        """The verdict as JSON values, with its word; read back by :meth:`from_json`."""
        out = {
            "claim": self.claim,
            "verdict": self.word,
            "holds": self.holds,
            "detail": self.detail,
            "bound": self.bound,
            "side": self.side,
            "intervals": [dict(i) for i in self.intervals],
            "gait": self.gait,
            "name": self.name,
            "method": self.method,
        }
        return out

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Verdict:
        """The inverse of :meth:`to_json` (NaN written as null read back as None)."""
        keys = ("claim", "holds", "detail", "bound", "side", "intervals", "gait", "name", "method")
        return cls(**{k: data[k] for k in keys if k in data})


def _g(x: Any) -> str:
    v = _number(x)
    return "n/a" if math.isnan(v) else f"{v:.3g}"


def describe_intervals(intervals: Sequence[Mapping[str, Any]]) -> str:
    """The intervals in words: ``label: joint est [low, high]; ...`` grouped by label."""
    groups: dict[str, list[str]] = {}
    for i in intervals:
        cell = f"{i['joint']} {_g(i['estimate'])}"
        if _number(i["low"]) != _number(i["high"]) or math.isnan(_number(i["low"])):
            cell += f" [{_g(i['low'])}, {_g(i['high'])}]"
        groups.setdefault(i["label"], []).append(cell)
    return " | ".join(f"{label}: " + "; ".join(cells) for label, cells in groups.items())


def _fmt(values: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:.3g}" for v in values) + "]"


def _have(metrics: Metrics, *names: str) -> bool:
    return all(n in metrics for n in names)


def _points(label: str, values: Sequence[float], joints: Sequence[str]) -> list[dict[str, Any]]:
    return [interval(label, j, v) for j, v in zip(joints, values, strict=True)]


def judge(
    metrics: Metrics,
    velocity_rms: Sequence[float] | None = None,
    joint_names: Sequence[str] | None = None,
) -> list[Verdict]:
    """Check every claim that the available controllers allow, on one run per controller.

    Each value is a point interval for :func:`decide`: a claim holds when every value is on its
    side of the bound, does not hold when one is on the other side, and is undecided only when a
    value equals the bound.

    Args:
        metrics: per-controller metrics (``metrics.json``'s ``controllers``).
        velocity_rms: RMS of θ̇_d per joint [rad/s], for the observer's relative error.
        joint_names: the joints' names (default ``joint 0``, ``joint 1``...).
    """
    out: list[Verdict] = []
    any_metrics = next(iter(metrics.values()), {})
    n = len(next(iter(any_metrics.values()), []))
    joints = list(joint_names) if joint_names is not None else [f"joint {j}" for j in range(n)]
    key = "rms_error_steady_deg"
    imp = [c for c in ("imp-asmc", "imp-smc", "imp-ctc", "astsm") if c in metrics]
    claim = "IMP-ASMC has the lowest tracking error of the impedance controllers"
    if "imp-asmc" in metrics and len(imp) > 1:
        errs = np.array([metrics[c][key] for c in imp])
        best = [imp[i] for i in np.argmin(errs, axis=0)]
        points = []
        for c in imp[1:]:
            diff = np.asarray(metrics["imp-asmc"][key]) - np.asarray(metrics[c][key])
            points += _points(f"IMP-ASMC − {c.upper()}", diff, joints)
        detail = (
            "; ".join(f"{c} {_fmt(metrics[c][key])}" for c in imp)
            + f" deg (best per joint: {best})"
        )
        out.append(Verdict.judged(claim, points, 0.0, detail=detail, name=claim))
    else:
        out.append(Verdict(claim, None, "needs imp-asmc and another impedance controller"))

    for a, b in (("imp-asmc", "asmc"), ("imp-smc", "smc")):
        claim = f"impedance lowers interaction torque ({a.upper()} vs {b.upper()})"
        if _have(metrics, a, b):
            x, y = metrics[a]["interaction_rms_nm"], metrics[b]["interaction_rms_nm"]
            diff = np.asarray(x) - np.asarray(y)
            points = _points(f"{a.upper()} − {b.upper()}", diff, joints)
            detail = f"RMS τ_e {_fmt(x)} vs {_fmt(y)} N·m"
            out.append(Verdict.judged(claim, points, 0.0, detail=detail, name=claim))
        else:
            out.append(Verdict(claim, None, f"needs {a} and {b}"))

    claim = "SMC chatters and ASMC does not (chattering at most a tenth of SMC's)"
    if _have(metrics, "smc", "asmc"):
        s = metrics["smc"]["chattering"]
        parts, points = [], []
        for c in ("asmc", "imp-asmc"):
            if c in metrics:
                ratio = [u / v for u, v in zip(metrics[c]["chattering"], s, strict=True)]
                points += _points(f"{c.upper()} / SMC", ratio, joints)
                parts.append(f"{c}/smc {_fmt(ratio)}")
        detail = f"SMC {_fmt(s)} N·m/s; " + "; ".join(parts)
        out.append(Verdict.judged(claim, points, CHATTERING_RATIO_BOUND, detail=detail, name=claim))
    else:
        out.append(Verdict(claim, None, "needs smc and asmc"))

    claim = "IMP-ASMC's torques stay within the actuator limits"
    if "imp-asmc" in metrics:
        sat = metrics["imp-asmc"]["saturation_fraction"]
        # Saturated at least once (1) or never (0): one run's fraction of runs, against the
        # statistical verdict's bound (0 < SATURATION_RATE_BOUND < 1).
        reached = [1.0 if s > 0 else 0.0 for s in sat]
        points = _points("IMP-ASMC reached the limit", reached, joints)
        detail = (
            f"saturated fraction {_fmt(sat)}, peak |τ| "
            f"{_fmt(metrics['imp-asmc']['torque_peak_nm'])} N·m"
        )
        out.append(Verdict.judged(claim, points, SATURATION_RATE_BOUND, detail=detail, name=claim))
    claim = "the observer converges (RMS velocity error < 5 % of RMS θ̇_d)"
    if velocity_rms is not None and not all(np.isfinite(v) and v > 0 for v in velocity_rms):
        out.append(Verdict(claim, None, "no RMS θ̇_d: the run is not longer than one gait cycle"))
    elif "imp-asmc" in metrics and velocity_rms is not None:
        err = metrics["imp-asmc"]["observer_rms_velocity_error"]
        rel = [e / v for e, v in zip(err, velocity_rms, strict=True)]
        points = _points("IMP-ASMC RMS(ẑ2 − θ̇) / RMS θ̇_d", rel, joints)
        detail = f"error {_fmt(err)} rad/s = {_fmt([100 * r for r in rel])} %"
        out.append(Verdict.judged(claim, points, OBSERVER_ERROR_BOUND, detail=detail, name=claim))

    claim = "target: IMP-ASMC rms_error_steady_deg < 0.5 deg on every joint"
    if "imp-asmc" in metrics:
        e = metrics["imp-asmc"][key]
        points = _points("IMP-ASMC", e, joints)
        out.append(Verdict.judged(claim, points, 0.5, detail=f"{_fmt(e)} deg", name=claim))
    claim = "target: IMP-ASMC interaction RMS at most half of ASMC's"
    if _have(metrics, "imp-asmc", "asmc"):
        x, y = metrics["imp-asmc"]["interaction_rms_nm"], metrics["asmc"]["interaction_rms_nm"]
        ratio = [u / v for u, v in zip(x, y, strict=True)]
        points = _points("IMP-ASMC / ASMC", ratio, joints)
        out.append(Verdict.judged(claim, points, 0.5, detail=f"ratio {_fmt(ratio)}", name=claim))
    return out
