"""The paper's claims judged by one rule, from intervals over a study's samples.

Closed forms of the intervals (log ratio, mean, proportion), the rule's three outcomes, and that
every word written (summary.json, table.md, verdicts.md, the single-seed lines) is the one the
numbers next to it give.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from exopin.errors import ExopinError
from exopin.io.config import load_config
from exopin.reports.verdicts import Verdict, decide, interval, judge
from exopin.simulation.metrics import METRIC_KEYS
from exopin.studies import RunResult, Study, draw_samples, summarise_study, write_outputs
from exopin.studies.montecarlo import StudyResult
from exopin.studies.outputs import reference_velocity_rms, verdict_table
from exopin.studies.statistics import claim_statistics, mean_interval, ratio

# The constructed samples differ between controllers by nearly constant amounts: scipy's t test
# warns of the narrow spread, which is the construction, not a fault.
pytestmark = pytest.mark.filterwarnings("ignore:Precision loss occurred:RuntimeWarning")

JOINTS = ("hip_abduction", "hip_flexion", "knee_flexion")
T975 = {1: 12.706204736174707, 2: 4.302652729749464}  # Student t quantiles 0.975 (tables)


# --- the rule -------------------------------------------------------------------------------


def test_rule_holds_does_not_hold_undecided():
    assert decide([(-2.0, -1.0), (-0.5, -0.1)], 0.0) is True  # every interval below
    assert decide([(-2.0, -1.0), (0.1, 0.5)], 0.0) is False  # one wholly above
    assert decide([(-0.5, 0.5), (0.1, 0.5)], 0.0) is False  # ... even with another undecided
    assert decide([(-2.0, -1.0), (-0.5, 0.5)], 0.0) is None  # one contains the bound
    assert decide([(-2.0, -1.0), (math.nan, math.nan)], 0.0) is None  # one not estimated
    assert decide([(-2.0, -1.0), (None, None)], 0.0) is None  # NaN written as null in JSON
    assert decide([], 0.0) is None
    assert decide([(0.0, 0.0)], 0.0) is None  # a point on the bound: neither side
    assert decide([(0.0, 0.2)], 0.0) is None  # [0, u] against "never" (0): never shown
    assert decide([(0.01, 0.2)], 0.0) is False  # one event refutes "never"
    assert decide([(2.0, 3.0)], 1.0, "above") is True
    assert decide([(0.0, 0.5)], 1.0, "above") is False
    with pytest.raises(ExopinError, match="side"):
        decide([(0.0, 1.0)], 0.5, "left")


def test_a_verdict_cannot_be_kinder_than_its_intervals():
    cells = [interval("A − B", "knee", -0.1, -0.3, 0.1)]  # contains 0: undecided
    with pytest.raises(ExopinError, match="intervals give None"):
        Verdict("A lower", True, "kind prose", 0.0, "below", tuple(cells))
    v = Verdict.judged("A lower", cells, 0.0)
    assert v.holds is None and v.word == "undecided"
    assert v.line().startswith("[undecided] A lower — A − B: knee -0.1 [-0.3, 0.1]")
    assert Verdict("not run", None, "needs smc").word == "n/a"  # no intervals: not checked
    again = Verdict.from_json(json.loads(json.dumps(v.to_json())))
    assert again == v and v.to_json()["verdict"] == "undecided"


# --- the intervals: closed forms ------------------------------------------------------------


def test_log_ratio_interval_closed_form():
    # log(a/b) = 0 and log 4: mean log 2, sd log4/√2, se = log 2, so the 95 % interval of the
    # geometric mean ratio is 2^(1 ± t) with t = t_0.975(1).
    out = ratio([1.0, 8.0], [1.0, 2.0])
    # rel 1e-12 for exp/log rounding (measured 1.1e-16), 1e-9 where t quantiles enter (measured
    # 1.1e-14; the T975 above are scipy's to 1e-15); the same below
    assert out["n"] == 2 and out["estimate"] == pytest.approx(2.0, rel=1e-12)
    assert out["ci_low"] == pytest.approx(2.0 ** (1 - T975[1]), rel=1e-9)
    assert out["ci_high"] == pytest.approx(2.0 ** (1 + T975[1]), rel=1e-9)
    # An exact common ratio: the point; NaN pairs and non-positive values are dropped.
    out = ratio([0.3, 0.6, math.nan, 0.0, 0.9], [3.0, 6.0, 1.0, 1.0, 9.0])
    assert out["n"] == 3 and out["dropped"] == 1
    # a zero-width interval at the common ratio 0.1 (measured 2.8e-16 relative off)
    assert out["estimate"] == out["ci_low"] == out["ci_high"] == pytest.approx(0.1, rel=1e-12)


def test_mean_interval_closed_form():
    out = mean_interval([1.0, 2.0, 3.0, math.nan])  # mean 2, sd 1, se 1/√3
    half = T975[2] / math.sqrt(3.0)
    assert out["n"] == 3 and out["estimate"] == 2.0
    # measured 3e-16 relative off; rel 1e-9 as above
    assert (out["ci_low"], out["ci_high"]) == pytest.approx((2.0 - half, 2.0 + half), rel=1e-9)


# --- a constructed study --------------------------------------------------------------------

N = 30  # samples: the minimum per gait


@pytest.fixture(scope="module")
def base():
    return load_config(None, {"scenario.duration": 2.5})  # > one gait cycle (1.1 s)


def _metrics(error, tau_e, chattering, observer, saturated):
    metrics = {k: [1.0, 1.0, 1.0] for k in METRIC_KEYS}
    metrics["rms_error_steady_deg"] = [error] * 3
    metrics["interaction_rms_nm"] = [tau_e] * 3
    metrics["chattering"] = list(chattering)
    metrics["observer_rms_velocity_error"] = list(observer)
    metrics["saturation_fraction"] = list(saturated)
    return metrics


def _study(base, velocity, saturated_sample=None, diverged_sample=None):
    """IMP-ASMC best and chattering a twentieth of SMC's on every joint but the knee (half)."""
    names = ("imp-asmc", "imp-smc", "asmc", "smc")
    study = Study(base, names, samples=N, trajectories=("natural",))
    results = []
    for i in range(N):
        wobble = 1.0 + 0.1 * math.sin(3.0 * i)  # sample to sample, shared by the controllers
        smc = [2000.0 * wobble, 5000.0 * wobble, 4000.0 * wobble]
        for name in names:
            error = {"imp-asmc": 0.2, "imp-smc": 0.4, "asmc": 0.15, "smc": 0.3}[name]
            tau_e = {"imp-asmc": 3.0, "imp-smc": 3.1, "asmc": 5.0, "smc": 5.2}[name]
            share = [0.05, 0.05, 0.5] if name in ("asmc", "imp-asmc") else [1.0, 1.0, 1.0]
            scale = 1.0 + 0.01 * math.cos(i)
            chattering = [s * f * scale for s, f in zip(smc, share, strict=True)]
            observer = [0.01 * velocity[0], 0.02 * velocity[1], 0.08 * velocity[2]]
            observer = [o * (1.0 + 0.05 * math.sin(i + 1.0)) for o in observer]
            saturated = [0.0, 0.0, 0.0]
            if name == "imp-asmc" and i == saturated_sample:
                saturated = [0.01, 0.0, 0.0]
            m = _metrics(error + 0.01 * wobble, tau_e * wobble, chattering, observer, saturated)
            dead = name == "imp-asmc" and i == diverged_sample
            if dead:
                m = {k: [math.nan] * 3 for k in METRIC_KEYS}
            results.append(RunResult(i, "natural", name, dead, 0.2 if dead else None, m))
    return StudyResult(study, JOINTS, draw_samples(base, JOINTS, 0, N), results, {})


@pytest.fixture(scope="module")
def velocity(base):
    return reference_velocity_rms(base, "natural")


def test_reference_velocity_rms_is_what_a_run_logs(base, velocity):
    from exopin.simulation.comparison import assemble_run
    from exopin.simulation.loop import run

    log = run(*assemble_run(base, "ctc"))
    steady = log.steady()  # the paper reproduction's RMS θ̇_d (exopin.studies.paper)
    expected = np.sqrt(np.mean(log.qd_d[steady] ** 2, axis=0))
    # the same samples of θ̇_d, averaged in one order or another: rounding only (rtol 1e-12,
    # plus np.allclose's default atol 1e-8 on values of order 1)
    assert np.allclose(velocity, expected, rtol=1e-12)
    short = load_config(None, {"scenario.duration": 0.5})
    assert all(math.isnan(v) for v in reference_velocity_rms(short, "natural"))


def _by_name(summary):
    return {Verdict.from_json(v).name: Verdict.from_json(v) for v in summary["verdicts"]}


def test_claims_c_d_e_from_their_intervals(base, velocity):
    summary = summarise_study(_study(base, velocity))
    claims = summary["claims"]["natural"]
    knee = claims["chattering_ratio"]["asmc / smc"][2]
    # the constructed share 0.5, exact per sample (measured 4.4e-16 off)
    assert knee["n"] == N and knee["estimate"] == pytest.approx(0.5, rel=1e-9)
    rel = claims["observer_relative_error"]["imp-asmc"]
    # the constructed shares, each times a 5 % wobble that averages to 4.7e-4 relative over the
    # 30 samples (measured); 1 % is 20× that
    assert [r["estimate"] for r in rel] == pytest.approx([0.01, 0.02, 0.08], rel=0.01)
    sat = claims["saturated"]["imp-asmc"]
    # Clopper-Pearson for k = 0 in closed form (measured 3e-15 relative; default rel 1e-6)
    assert sat[0]["fraction"] == 0.0 and sat[0]["ci_high"] == pytest.approx(1 - 0.025 ** (1 / N))
    words = {name.split(" (")[0]: v.word for name, v in _by_name(summary).items()}
    assert words["IMP-ASMC has the lowest tracking error of the impedance controllers"] == "holds"
    assert words["SMC chatters and ASMC does not"] == "does not hold"  # the knee: half, not 1/10
    assert words["the observer converges"] == "does not hold"  # the knee: 8 % > 5 %
    # No run of 30 saturated: the rate is below 11.6 % (95 %), not shown below 5 %.
    assert words["IMP-ASMC's torques stay within the actuator limits"] == "undecided"
    assert words["IMP-ASMC never diverges and is never stopped by the safety supervisor"] == (
        "undecided"
    )


def test_saturation_and_divergence_count_against_the_claims(base, velocity):
    result = _study(base, velocity, saturated_sample=4, diverged_sample=7)
    grouped = result.grouped()
    sat = claim_statistics(grouped, {"natural": velocity})["natural"]["saturated"]["imp-asmc"]
    # The saturated run and the diverged one reach the limit at the hip; only the diverged
    # one elsewhere.
    assert [s["fraction"] for s in sat] == [2 / N, 1 / N, 1 / N]
    verdicts = _by_name(summarise_study(result))
    robust = verdicts["IMP-ASMC never diverges and is never stopped by the safety supervisor"]
    assert robust.word == "does not hold" and "diverged 0.0333 of 30 runs" in robust.detail


def test_every_word_written_is_the_one_its_numbers_give(base, velocity, tmp_path):
    result = _study(base, velocity, saturated_sample=4)
    write_outputs(result, tmp_path, plots=False)
    summary = json.loads((tmp_path / "summary.json").read_text())
    table = (tmp_path / "verdicts.md").read_text()
    listed = (tmp_path / "table.md").read_text()
    assert table == verdict_table(summary)
    assert len(summary["verdicts"]) == 7  # (a), (b) twice, (c), (d), (e), never diverges
    for v in summary["verdicts"]:
        cells = [(c["low"], c["high"]) for c in v["intervals"]]
        holds = decide(cells, v["bound"], v["side"])
        assert v["holds"] is holds
        assert v["verdict"] == {True: "holds", False: "does not hold", None: "undecided"}[holds]
        assert f"| {v['name']} | natural | **{v['verdict']}** |" in table
        assert f"[{v['verdict']:>5s}] {v['claim']} — " in listed
    # The per-cell marks of verdicts.md follow the same rule: ✗ on the chattering knee.
    row = next(line for line in table.splitlines() if "| ASMC / SMC (< 0.1)" in line)
    assert row.count("✓") == 2 and row.endswith("✗ |")


def test_single_seed_words_come_from_the_same_rule():
    metrics = {
        "imp-asmc": _metrics(0.2, 3.0, [100.0, 100.0, 100.0], [0.01] * 3, [0.0] * 3),
        "imp-smc": _metrics(0.3, 3.5, [900.0] * 3, [0.01] * 3, [0.0] * 3),
        "asmc": _metrics(0.1, 5.0, [100.0, 100.0, 300.0], [0.01] * 3, [0.0] * 3),
        "smc": _metrics(0.3, 4.0, [2000.0] * 3, [0.01] * 3, [0.0] * 3),
    }
    found = {v.name: v for v in judge(metrics, [1.0, 1.0, 1.0], JOINTS)}
    for v in found.values():  # each word is decide() of its point intervals
        assert v.holds is decide([(c["low"], c["high"]) for c in v.intervals], v.bound, v.side)
    assert found["IMP-ASMC has the lowest tracking error of the impedance controllers"].holds
    chatter = found["SMC chatters and ASMC does not (chattering at most a tenth of SMC's)"]
    assert chatter.word == "does not hold"  # ASMC's knee: 300/2000 = 0.15 > 0.1
    assert found["the observer converges (RMS velocity error < 5 % of RMS θ̇_d)"].word == "holds"
    metrics["imp-asmc"]["saturation_fraction"] = [0.0, 0.002, 0.0]
    limits = {v.name: v for v in judge(metrics, [1.0] * 3)}[
        "IMP-ASMC's torques stay within the actuator limits"
    ]
    assert limits.line().startswith("[does not hold] IMP-ASMC's torques stay within")
