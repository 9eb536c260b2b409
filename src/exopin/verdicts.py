"""The paper's claims checked against measured metrics: each verdict holds or fails, with numbers.

The claims (paper §3 and abstract) and the targets of the default scenario (issue "IMP-ASMC and its
baselines in closed loop"):

1. IMP-ASMC has the lowest tracking error of the impedance controllers (IMP-ASMC, IMP-SMC,
   IMP-CTC, ASTSM), by ``rms_error_steady_deg`` against the reference each tracks, on every joint.
2. Impedance lowers interaction torques: ``interaction_rms_nm`` of IMP-ASMC below ASMC's and of
   IMP-SMC below SMC's, on every joint.
3. SMC chatters and ASMC does not: ``chattering`` of ASMC and IMP-ASMC at most a tenth of SMC's.
4. Torques stay within the actuator limits: IMP-ASMC's ``saturation_fraction`` is 0.
5. The observer converges: IMP-ASMC's ``observer_rms_velocity_error`` below 5 % of the RMS joint
   velocity of θ̇_d.
6. Targets: IMP-ASMC ``rms_error_steady_deg`` < 0.5° on every joint; ``interaction_rms_nm`` at most
   half of pure ASMC's on every joint.

A verdict is "n/a" when a controller it needs did not run.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

Metrics = Mapping[str, Mapping[str, Sequence[float]]]


@dataclass(frozen=True)
class Verdict:
    """One claim and what was measured.

    Attributes:
        claim: the claim, in words.
        holds: True, False, or None when it could not be checked.
        detail: the numbers behind it.
    """

    claim: str
    holds: bool | None
    detail: str

    def line(self) -> str:
        """One line: ``[holds] claim — detail``."""
        word = {True: "holds", False: "FAILS", None: "n/a"}[self.holds]
        return f"[{word:>5s}] {self.claim} — {self.detail}"


def _fmt(values: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:.3g}" for v in values) + "]"


def _have(metrics: Metrics, *names: str) -> bool:
    return all(n in metrics for n in names)


def judge(metrics: Metrics, velocity_rms: Sequence[float] | None = None) -> list[Verdict]:
    """Check every claim that the available controllers allow.

    Args:
        metrics: per-controller metrics (``metrics.json``'s ``controllers``).
        velocity_rms: RMS of θ̇_d per joint [rad/s], for the observer's relative error.
    """
    out: list[Verdict] = []
    key = "rms_error_steady_deg"
    imp = [c for c in ("imp-asmc", "imp-smc", "imp-ctc", "astsm") if c in metrics]
    claim = "IMP-ASMC has the lowest tracking error of the impedance controllers"
    if "imp-asmc" in metrics and len(imp) > 1:
        errs = np.array([metrics[c][key] for c in imp])
        best = [imp[i] for i in np.argmin(errs, axis=0)]
        holds = all(b == "imp-asmc" for b in best)
        detail = (
            "; ".join(f"{c} {_fmt(metrics[c][key])}" for c in imp)
            + f" deg (best per joint: {best})"
        )
        out.append(Verdict(claim, holds, detail))
    else:
        out.append(Verdict(claim, None, "needs imp-asmc and another impedance controller"))

    for a, b in (("imp-asmc", "asmc"), ("imp-smc", "smc")):
        claim = f"impedance lowers interaction torque ({a.upper()} vs {b.upper()})"
        if _have(metrics, a, b):
            x, y = metrics[a]["interaction_rms_nm"], metrics[b]["interaction_rms_nm"]
            holds = all(u < v for u, v in zip(x, y, strict=True))
            out.append(Verdict(claim, holds, f"RMS τ_e {_fmt(x)} vs {_fmt(y)} N·m"))
        else:
            out.append(Verdict(claim, None, f"needs {a} and {b}"))

    claim = "SMC chatters and ASMC does not (chattering at most a tenth of SMC's)"
    if _have(metrics, "smc", "asmc"):
        s = metrics["smc"]["chattering"]
        parts, holds = [], True
        for c in ("asmc", "imp-asmc"):
            if c in metrics:
                ratio = [u / v for u, v in zip(metrics[c]["chattering"], s, strict=True)]
                holds &= all(r <= 0.1 for r in ratio)
                parts.append(f"{c}/smc {_fmt(ratio)}")
        out.append(Verdict(claim, holds, f"SMC {_fmt(s)} N·m/s; " + "; ".join(parts)))
    else:
        out.append(Verdict(claim, None, "needs smc and asmc"))

    claim = "IMP-ASMC's torques stay within the actuator limits"
    if "imp-asmc" in metrics:
        sat = metrics["imp-asmc"]["saturation_fraction"]
        out.append(
            Verdict(
                claim,
                all(s == 0 for s in sat),
                f"saturated fraction {_fmt(sat)}, peak |τ| "
                f"{_fmt(metrics['imp-asmc']['torque_peak_nm'])} N·m",
            )
        )
    claim = "the observer converges (RMS velocity error < 5 % of RMS θ̇_d)"
    if velocity_rms is not None and not all(np.isfinite(v) and v > 0 for v in velocity_rms):
        out.append(Verdict(claim, None, "no RMS θ̇_d: the run is not longer than one gait cycle"))
    elif "imp-asmc" in metrics and velocity_rms is not None:
        err = metrics["imp-asmc"]["observer_rms_velocity_error"]
        rel = [e / v for e, v in zip(err, velocity_rms, strict=True)]
        out.append(
            Verdict(
                claim,
                all(r < 0.05 for r in rel),
                f"error {_fmt(err)} rad/s = {_fmt([100 * r for r in rel])} %",
            )
        )

    claim = "target: IMP-ASMC rms_error_steady_deg < 0.5 deg on every joint"
    if "imp-asmc" in metrics:
        e = metrics["imp-asmc"][key]
        out.append(Verdict(claim, all(v < 0.5 for v in e), f"{_fmt(e)} deg"))
    claim = "target: IMP-ASMC interaction RMS at most half of ASMC's"
    if _have(metrics, "imp-asmc", "asmc"):
        x, y = metrics["imp-asmc"]["interaction_rms_nm"], metrics["asmc"]["interaction_rms_nm"]
        ratio = [u / v for u, v in zip(x, y, strict=True)]
        out.append(Verdict(claim, all(r <= 0.5 for r in ratio), f"ratio {_fmt(ratio)}"))
    return out
