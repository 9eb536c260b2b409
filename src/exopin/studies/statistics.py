"""Statistics of a study: per controller and joint, and paired comparisons on the same samples.

Per controller, trajectory, joint and metric (:data:`exopin.simulation.metrics.METRIC_KEYS`), over
the runs that did not diverge: the mean, the sample standard deviation (ddof = 1), the 95th
percentile (linear interpolation) and the worst case (the maximum: every metric is "lower is
better"). Per controller and trajectory: the fractions of runs that diverged and that the safety
supervisor stopped (:mod:`exopin.control.supervisor`), each with its exact (Clopper–Pearson) 95 %
interval, and per joint the fraction of runs whose commanded torque reached the effort limit at
least once.

Paired comparisons (:func:`paired`): controller A against B on the samples where both finished,
d_i = m_A,i − m_B,i. The mean difference gets a Student-t 95 % confidence interval
(``scipy.stats.ttest_rel``) and a Wilcoxon signed-rank test (``scipy.stats.wilcoxon``, two-sided,
exact for small samples without ties); "A lower" means the interval lies below 0.

The intervals of the paper's claims (:func:`claim_statistics`, judged by
:mod:`exopin.studies.outputs`), per trajectory and joint:

- a ratio of two controllers on the same samples (chattering, ASMC over SMC): :func:`ratio`, the
  paired t interval of the mean of log(A_i/B_i), exponentiated: an interval of the geometric mean
  ratio. The claim is multiplicative ("a tenth of"), and on logs it is a paired difference like
  the others: the t interval of the pairs' log differences, exact for log-normal ratios. Chattering
  spans an order of magnitude over the samples (noise, cuffs, plants), so raw ratios are skewed
  and a t interval on them covers poorly at N = 30; logs make them nearly symmetric. A bootstrap
  was not chosen: at N = 30 the percentile bootstrap undercovers skewed data too, and it adds a
  random stream to a report that is otherwise a pure function of the runs.
- a metric against a constant (the observer's RMS velocity error over the RMS of θ̇_d, which is
  the same on every sample of a trajectory): :func:`mean_interval`, the one-sample t interval of
  the mean relative error. Arithmetic, not geometric: the arithmetic mean is the larger of the
  two, so the stricter for a claim "below".
- a proportion of runs (the torque reached the limit, a run diverged or was stopped):
  :func:`proportion`, the exact Clopper–Pearson interval.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from exopin.simulation.metrics import METRIC_KEYS
from exopin.studies.runs import RunResult


def describe(values: np.ndarray) -> dict[str, list[float]]:
    """Mean, standard deviation, 95th percentile and worst case per column, NaN rows ignored.

    Args:
        values: shape (runs, joints); rows of NaN (diverged runs) are left out.
    """
    values = np.asarray(values, dtype=float)
    finite = values[~np.isnan(values).any(axis=1)] if values.size else values
    n_joints = values.shape[1] if values.ndim == 2 else 0
    if len(finite) == 0:
        nan = [math.nan] * n_joints
        return {"mean": nan, "std": nan, "p95": nan, "worst": nan}
    std = finite.std(axis=0, ddof=1) if len(finite) > 1 else np.full(n_joints, math.nan)
    return {
        "mean": finite.mean(axis=0).tolist(),
        "std": std.tolist(),
        "p95": np.percentile(finite, 95, axis=0).tolist(),
        "worst": finite.max(axis=0).tolist(),
    }


@dataclass(frozen=True)
class Paired:
    """A against B on the same samples, for one metric and joint.

    Attributes:
        n: pairs used (samples where both finished).
        mean_a, mean_b: the two means over those pairs.
        mean_difference: mean of d = A − B.
        ci_low, ci_high: the 95 % t confidence interval of the mean difference.
        median_difference: median of d (robust to the few runs that fail badly).
        relative: mean_difference / mean_b.
        wilcoxon_p: two-sided p-value of the signed-rank test (NaN if n < 2 or all d = 0).
    """

    n: int
    mean_a: float
    mean_b: float
    mean_difference: float
    ci_low: float
    ci_high: float
    median_difference: float
    relative: float
    wilcoxon_p: float

    def direction(self) -> str:
        """``"lower"`` or ``"higher"`` (A against B) if the interval excludes 0, else ``"tie"``."""
        if self.ci_high < 0.0:
            return "lower"
        if self.ci_low > 0.0:
            return "higher"
        return "tie"


def paired(a: Sequence[float], b: Sequence[float], confidence: float = 0.95) -> Paired:
    """Compare paired values (NaN pairs dropped): t interval of the mean difference, Wilcoxon."""
    from scipy import stats  # here, not at the top: scipy.stats is slow to import

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    keep = ~(np.isnan(a) | np.isnan(b))
    a, b = a[keep], b[keep]
    n = int(len(a))
    nan = math.nan
    if n == 0:
        return Paired(0, nan, nan, nan, nan, nan, nan, nan, nan)
    d = a - b
    mean_d, mean_b, median_d = float(d.mean()), float(b.mean()), float(np.median(d))
    relative = mean_d / mean_b if mean_b != 0.0 else nan
    if n < 2 or np.all(d == d[0]):
        low = high = mean_d if np.all(d == d[0]) else nan
        return Paired(n, float(a.mean()), mean_b, mean_d, low, high, median_d, relative, nan)
    ci = stats.ttest_rel(a, b).confidence_interval(confidence_level=confidence)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # ties: the normal approximation is used
        p = float(stats.wilcoxon(a, b).pvalue) if np.any(d != 0.0) else nan
    low, high = float(ci.low), float(ci.high)
    return Paired(n, float(a.mean()), mean_b, mean_d, low, high, median_d, relative, p)


def proportion(k: int, n: int) -> dict[str, float]:
    """A fraction k/n with its exact (Clopper–Pearson) 95 % interval."""
    from scipy import stats  # here, not at the top: scipy.stats is slow to import

    if n == 0:
        return {"fraction": math.nan, "ci_low": math.nan, "ci_high": math.nan, "n": 0}
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=0.95, method="exact")
    return {"fraction": k / n, "ci_low": float(ci.low), "ci_high": float(ci.high), "n": int(n)}


def _matrix(results: Iterable[RunResult], key: str, samples: Sequence[int]) -> np.ndarray:
    by_sample = {r.sample: r.metrics[key] for r in results}
    return np.array([by_sample[s] for s in samples], dtype=float)


def summarise(
    results: Mapping[tuple[str, str], Sequence[RunResult]],
    keys: Sequence[str] = METRIC_KEYS,
) -> dict[str, dict[str, dict]]:
    """Per trajectory and controller: divergence, saturation and the statistics of every metric.

    Args:
        results: the runs of each (trajectory, controller), every sample once.
        keys: the metrics to describe.
    """
    out: dict[str, dict[str, dict]] = {}
    for (trajectory, controller), runs in results.items():
        runs = sorted(runs, key=lambda r: r.sample)
        samples = [r.sample for r in runs]
        finished = [r for r in runs if not r.diverged]
        saturated = np.array([r.saturated() for r in finished], dtype=bool)
        stops = [r.stop for r in finished if r.stop]
        entry = {
            "runs": len(runs),
            "diverged": proportion(len(runs) - len(finished), len(runs)),
            "stopped": proportion(len(stops), len(runs)),
            "stop_kinds": {k: stops.count(k) for k in sorted(set(stops))},
            "saturated_fraction": (
                saturated.mean(axis=0).tolist() if len(finished) else [math.nan]
            ),
            "metrics": {k: describe(_matrix(runs, k, samples)) for k in keys},
        }
        out.setdefault(trajectory, {})[controller] = entry
    return out


def compare(
    results: Mapping[tuple[str, str], Sequence[RunResult]],
    pairs: Sequence[tuple[str, str]],
    keys: Sequence[str] = METRIC_KEYS,
) -> dict[str, dict[str, dict[str, list[dict]]]]:
    """Paired comparisons A − B for each pair (A, B) that ran, per trajectory, metric and joint.

    Returns:
        ``out[trajectory]["A vs B"][key]``: one :class:`Paired` (as a dict) per joint.
    """
    trajectories = list(dict.fromkeys(t for t, _ in results))
    out: dict[str, dict[str, dict[str, list[dict]]]] = {}
    for trajectory in trajectories:
        for a_name, b_name in pairs:
            if (trajectory, a_name) not in results or (trajectory, b_name) not in results:
                continue
            mine = {r.sample: r for r in results[(trajectory, a_name)]}
            theirs = {r.sample: r for r in results[(trajectory, b_name)]}
            common = sorted(set(mine) & set(theirs))
            table = {}
            for key in keys:
                a = np.array([mine[s].metrics[key] for s in common], dtype=float)
                b = np.array([theirs[s].metrics[key] for s in common], dtype=float)
                table[key] = [asdict(paired(a[:, j], b[:, j])) for j in range(a.shape[1])]
            out.setdefault(trajectory, {})[f"{a_name} vs {b_name}"] = table
    return out


def mean_interval(values: Sequence[float], confidence: float = 0.95) -> dict[str, float]:
    """The mean of ``values`` (NaN dropped) with its one-sample Student-t interval.

    Returns:
        ``n``, ``estimate`` (the mean), ``ci_low``, ``ci_high``; the interval is the point for
        constant values and NaN for fewer than two.
    """
    from scipy import stats  # here, not at the top: scipy.stats is slow to import

    x = np.asarray(values, dtype=float)
    x = x[~np.isnan(x)]
    n = int(len(x))
    if n == 0:
        return {"n": 0, "estimate": math.nan, "ci_low": math.nan, "ci_high": math.nan}
    mean = float(x.mean())
    if np.all(x == x[0]):
        return {"n": n, "estimate": mean, "ci_low": mean, "ci_high": mean}
    if n < 2:  # pragma: no cover - one value is constant
        return {"n": n, "estimate": mean, "ci_low": math.nan, "ci_high": math.nan}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # nearly equal values: a narrow interval
        ci = stats.ttest_1samp(x, 0.0).confidence_interval(confidence_level=confidence)
    return {"n": n, "estimate": mean, "ci_low": float(ci.low), "ci_high": float(ci.high)}


def ratio(a: Sequence[float], b: Sequence[float], confidence: float = 0.95) -> dict[str, float]:
    """The geometric mean of the paired ratios a_i/b_i with its interval (see the module doc).

    Pairs with a NaN (a diverged run) or a value that is not positive are dropped (``dropped``
    counts the latter: a ratio of a zero has no logarithm).

    Returns:
        ``n`` (pairs used), ``dropped``, ``estimate`` = exp(mean log(a/b)), ``ci_low``,
        ``ci_high`` = exp of the t interval of mean log(a/b).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    finite = ~(np.isnan(a) | np.isnan(b))
    positive = finite & (a > 0.0) & (b > 0.0)
    logs = np.log(a[positive]) - np.log(b[positive])
    out = mean_interval(logs, confidence)
    return {
        "n": out["n"],
        "dropped": int(finite.sum() - positive.sum()),
        "estimate": math.exp(out["estimate"]) if out["n"] else math.nan,
        "ci_low": math.exp(out["ci_low"]) if not math.isnan(out["ci_low"]) else math.nan,
        "ci_high": math.exp(out["ci_high"]) if not math.isnan(out["ci_high"]) else math.nan,
    }


#: The controller ratios of chattering judged by the claim "SMC chatters and ASMC does not".
CHATTERING_RATIOS = (("asmc", "smc"), ("imp-asmc", "smc"))


def claim_statistics(
    results: Mapping[tuple[str, str], Sequence[RunResult]],
    velocity_rms: Mapping[str, Sequence[float]] | None = None,
) -> dict[str, dict[str, Any]]:
    """The intervals of the paper's claims that the paired differences do not give.

    Args:
        results: the runs of each (trajectory, controller).
        velocity_rms: per trajectory, the RMS of θ̇_d after the first cycle per joint [rad/s]
            (NaN when the runs are not longer than a cycle).

    Returns:
        ``out[trajectory]`` with, where the controllers ran: ``chattering_ratio["A / B"]`` (one
        :func:`ratio` per joint), ``saturated["imp-asmc"]`` (per joint, :func:`proportion` of the
        runs whose commanded torque reached the limit, a diverged run counted as reaching it),
        ``observer_relative_error["imp-asmc"]`` (per joint, :func:`mean_interval` of
        ``observer_rms_velocity_error`` / RMS θ̇_d) and ``velocity_rms``.
    """
    trajectories = list(dict.fromkeys(t for t, _ in results))
    out: dict[str, dict[str, Any]] = {}
    for trajectory in trajectories:
        entry: dict[str, Any] = {"chattering_ratio": {}, "saturated": {}}
        runs = {c: {r.sample: r for r in rs} for (t, c), rs in results.items() if t == trajectory}
        for a_name, b_name in CHATTERING_RATIOS:
            if a_name not in runs or b_name not in runs:
                continue
            common = sorted(set(runs[a_name]) & set(runs[b_name]))
            a = np.array([runs[a_name][s].metrics["chattering"] for s in common], dtype=float)
            b = np.array([runs[b_name][s].metrics["chattering"] for s in common], dtype=float)
            entry["chattering_ratio"][f"{a_name} / {b_name}"] = [
                ratio(a[:, j], b[:, j]) for j in range(a.shape[1])
            ]
        if "imp-asmc" in runs:
            mine = [runs["imp-asmc"][s] for s in sorted(runs["imp-asmc"])]
            reached = np.array(
                [[True] * len(r.metrics["saturation_fraction"]) if r.diverged else r.saturated()
                 for r in mine],
                dtype=bool,
            )  # fmt: skip
            entry["saturated"]["imp-asmc"] = [
                proportion(int(reached[:, j].sum()), len(mine)) for j in range(reached.shape[1])
            ]
            if velocity_rms is not None and trajectory in velocity_rms:
                scale = np.asarray(velocity_rms[trajectory], dtype=float)
                error = np.array([r.metrics["observer_rms_velocity_error"] for r in mine])
                rel = error / np.where(scale > 0.0, scale, np.nan)
                entry["observer_relative_error"] = {
                    "imp-asmc": [mean_interval(rel[:, j]) for j in range(rel.shape[1])]
                }
                entry["velocity_rms"] = scale.tolist()
        out[trajectory] = entry
    return out
