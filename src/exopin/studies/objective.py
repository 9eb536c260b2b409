"""The one objective of the tuning: a scalar cost of a set of runs, the same for every controller.

Used by :mod:`exopin.studies.tuning` on the training and held-out samples, and reported per
controller by a robustness study, so a tuned controller's cost can be read off the study too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from exopin.studies.runs import RunResult

#: The measured terms of the objective (joint means of one run).
TERMS = ("error_deg", "interaction_nm", "torque_nm", "chattering_nm_s")


@dataclass(frozen=True)
class Objective:
    """The cost of a set of runs, the same for every controller.

    Per run, with every quantity averaged over the joints (steady: after the first cycle):

        J = w_e RMS(θ − θ_track) [deg] + w_i RMS(τ_e) [N·m] + w_u RMS(τ) [N·m]
            + w_c TV(τ) [N·m/s]  (+ P_sat if saturating)

    a diverged run costs ``divergence_penalty`` instead; a run saturates when its commanded
    torque is at the limit on more than ``saturation_limit`` of the ticks of some joint. The
    cost of a trial is the mean of J over its runs.

    Attributes:
        w_error: per deg of RMS tracking error against θ_track (θ_r for impedance variants).
        w_interaction: per N·m of RMS interaction torque (10 N·m weigh as 0.5°).
        w_torque: per N·m of RMS applied torque (50 N·m weigh as 0.5°).
        w_chattering: per N·m/s of torque total variation (10⁴ N·m/s weigh as 1°).
        saturation_limit: fraction of ticks at the limit above which a run saturates.
        saturation_penalty: added to J of a saturating run.
        divergence_penalty: J of a diverged run (finite, so the optimiser can still rank).
    """

    w_error: float = 1.0
    w_interaction: float = 0.05
    w_torque: float = 0.01
    w_chattering: float = 1e-4
    saturation_limit: float = 0.01
    saturation_penalty: float = 10.0
    divergence_penalty: float = 100.0

    def terms(self, result: RunResult) -> dict[str, float]:
        """The joint means of the four measured terms of one run (NaN when it diverged)."""
        m = result.metrics
        return {
            "error_deg": float(np.mean(m["rms_error_steady_deg"])),
            "interaction_nm": float(np.mean(m["interaction_rms_nm"])),
            "torque_nm": float(np.mean(m["torque_rms_nm"])),
            "chattering_nm_s": float(np.mean(m["chattering"])),
        }

    def run_cost(self, result: RunResult) -> float:
        """J of one run."""
        if result.diverged:
            return self.divergence_penalty
        t = self.terms(result)
        cost = (
            self.w_error * t["error_deg"]
            + self.w_interaction * t["interaction_nm"]
            + self.w_torque * t["torque_nm"]
            + self.w_chattering * t["chattering_nm_s"]
        )
        if max(result.metrics["saturation_fraction"]) > self.saturation_limit:
            cost += self.saturation_penalty
        return float(cost)

    def cost(self, results: Sequence[RunResult]) -> float:
        """The mean J over runs (in the given order: keep it fixed for bit-identical sums)."""
        return float(np.mean([self.run_cost(r) for r in results]))

    def summary(self, results: Sequence[RunResult]) -> dict[str, float]:
        """The mean of each term over the finished runs, the divergences and the cost."""
        finished = [self.terms(r) for r in results if not r.diverged]
        out = {k: float(np.mean([t[k] for t in finished])) if finished else math.nan for k in TERMS}
        out["diverged"] = float(sum(r.diverged for r in results))
        out["cost"] = self.cost(results)
        return out
