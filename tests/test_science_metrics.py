"""Every measure of exopin.simulation.metrics hand-computed on a small constructed RunLog.

The log has K = 6 ticks, dt = 0.5 s and two joints; signals are small integers (errors in
degrees) so that every expected value below is worked out by hand in a comment, not by
re-running the module's formula. Values before the first cycle (t < T) are made large on
purpose, so that a measure that forgets the "steady" mask is off by a lot. Tolerances: the
only error is float rounding of a handful of operations on numbers ≤ 100, so rel = 1e-12.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from exopin.simulation.log import RunLog
from exopin.simulation.metrics import (
    METRIC_KEYS,
    compute_metrics,
    effort_metrics,
    safety_metrics,
    stop_metrics,
    truncated,
)

REL = 1e-12  # float rounding of sums of a few integers (see the module docstring)

# Columns: joint 0, joint 1; rows: ticks t = 0, 0.5, 1.0, 1.5, 2.0, 2.5 (steady for T = 1: t ≥ 1).
ERR_DEG = [[3, 0], [-4, 0], [1, 2], [-1, 2], [1, -2], [-1, 2]]  # θ − θ_r [deg]
ERR_D_DEG = [[100, 100], [100, 100], [3, 0], [-3, 0], [3, 0], [-3, 4]]  # θ − θ_d [deg]
TAU_E = [[10, 0], [1, 0], [2, 3], [-2, -4], [2, 0], [-2, 0]]  # true interaction [N·m]
TAU = [[50, 0], [0, 0], [1, 2], [3, 1], [1, 1], [3, 3]]  # applied torque [N·m]
TAU_CMD = [[50, 0], [0, 1], [1, 0.5], [2, -1], [3, 0], [-2, 0]]  # commanded torque [N·m]
LIMIT = [2.0, 1.0]  # effort limits [N·m]
OBS_ERR = [[9, 9], [9, 9], [1, 0], [-1, 0], [1, 0], [-1, 2]]  # ẑ2 − θ̇ [rad/s]
QD = [[1, 0], [1, 0], [1, -1], [1, -1], [1, -1], [1, 5]]  # true velocity [rad/s]


def make_log(
    period: float = 1.0, events: list[dict] | None = None, dt: float = 0.5, k: int = 6
) -> RunLog:
    """The constructed log: the first ``k`` rows of the tables above, at t = dt·(0, 1, ...)."""
    n = 2
    t = dt * np.arange(k)
    q_r = np.full((k, n), 0.3)
    q = q_r + np.radians(np.array(ERR_DEG[:k], dtype=float))
    q_d = q - np.radians(np.array(ERR_D_DEG[:k], dtype=float))
    qd = np.array(QD[:k], dtype=float)
    zeros = np.zeros((k, n))
    return RunLog(
        controller="hand",
        joint_names=("a", "b"),
        period=period,
        t=t,
        q=q,
        qd=qd,
        q_d=q_d,
        qd_d=zeros.copy(),
        qdd_d=zeros.copy(),
        q_r=q_r,
        qd_r=zeros.copy(),
        q_h=q_d.copy(),
        tau=np.array(TAU[:k], dtype=float),
        tau_cmd=np.array(TAU_CMD[:k], dtype=float),
        tau_e=np.array(TAU_E[:k], dtype=float),
        tau_d=zeros.copy(),
        z1=q.copy(),
        z2=qd + np.array(OBS_ERR[:k], dtype=float),
        z3=zeros.copy(),
        effort_limit=np.array(LIMIT),
        events=list(events or []),
    )


# Hand computations (steady ticks: rows 2..5).
EXPECTED = {
    # joint 0: (9 + 16 + 1 + 1 + 1 + 1)/6 = 29/6; joint 1: (0 + 0 + 4·4)/6 = 16/6
    "rms_error_deg": [math.sqrt(29 / 6), math.sqrt(16 / 6)],
    "max_abs_error_deg": [4.0, 2.0],
    "rms_error_steady_deg": [1.0, 2.0],  # |1|,|−1|,... and |2|,...
    "mean_abs_error_steady_deg": [1.0, 2.0],
    # joint 0: all ±3 → 3; joint 1: (0 + 0 + 0 + 16)/4 = 4 → 2; mean |.|: 3 and 4/4 = 1
    "rms_error_desired_deg": [3.0, 2.0],
    "mean_abs_error_desired_deg": [3.0, 1.0],
    # joint 0: all ±2 → 2; joint 1: (9 + 16)/4 = 25/4 → 2.5
    "interaction_rms_nm": [2.0, 2.5],
    "interaction_peak_nm": [10.0, 4.0],  # the peak is over the whole run (t = 0 for joint 0)
    # joint 0: (1 + 9 + 1 + 9)/4 = 5; joint 1: (4 + 1 + 1 + 9)/4 = 15/4
    "torque_rms_nm": [math.sqrt(5.0), math.sqrt(15 / 4)],
    "torque_peak_nm": [50.0, 3.0],
    # |τ_cmd| ≥ limit: joint 0 rows 0, 3 (= 2, equality counts), 4, 5 → 4/6; joint 1 rows 1, 3 → 2/6
    "saturation_fraction": [4 / 6, 2 / 6],
    # steady diffs joint 0: 2, 2, 2 → mean 2 / 0.5 s = 4; joint 1: 1, 0, 2 → 1 / 0.5 s = 2
    "chattering": [4.0, 2.0],
    # joint 0: all ±1 → 1; joint 1: (0 + 0 + 0 + 4)/4 = 1
    "observer_rms_velocity_error": [1.0, 1.0],
}


def test_metric_keys_are_exactly_the_hand_computed_ones():
    assert tuple(EXPECTED) == METRIC_KEYS


@pytest.mark.parametrize("key", METRIC_KEYS)
def test_each_metric_matches_its_hand_computation(key):
    got = compute_metrics(make_log())[key]
    assert got == pytest.approx(EXPECTED[key], rel=REL), key


def test_chattering_is_a_rate_per_second_not_per_tick():
    # The same torque samples on a grid twice as coarse (dt = 1 s instead of 0.5 s, T scaled
    # likewise so the same rows are steady): the mean |Δτ| per tick is unchanged (2 and 1), the
    # rate per second halves (4 → 2, 2 → 1). A chattering without "/ dt" would not change.
    log = make_log()
    slow = make_log(period=2.0)
    slow.t = 2.0 * log.t  # dt = 1 s, same torque samples, same steady ticks (t ≥ 2)
    assert compute_metrics(slow)["chattering"] == pytest.approx([2.0, 1.0], rel=REL)


def test_a_run_shorter_than_two_steady_ticks_is_measured_over_all_ticks():
    # T = 10 s: no steady tick → the whole run: RMS over all rows as in rms_error_deg.
    got = compute_metrics(make_log(period=10.0))
    assert got["rms_error_steady_deg"] == pytest.approx(EXPECTED["rms_error_deg"], rel=REL)
    # T = 2.5 s: one steady tick (< 2) → the whole run as well.
    got = compute_metrics(make_log(period=2.5))
    assert got["rms_error_steady_deg"] == pytest.approx(EXPECTED["rms_error_deg"], rel=REL)


def test_exactly_two_steady_ticks_are_used_as_they_are():
    # T = 2 s: rows 4, 5 (errors 1, −1 and −2, 2) → RMS 1 and 2, not the whole-run value.
    got = compute_metrics(make_log(period=2.0))
    assert got["rms_error_steady_deg"] == pytest.approx([1.0, 2.0], rel=REL)


EVENTS = [
    {"kind": "velocity_limit", "joint": "b", "time": 0.5, "stop": False, "value": 1.0},
    {"kind": "torque_rate", "joint": "a", "time": 1.5, "stop": True, "value": 2.0},
    {"kind": "velocity_limit", "joint": "a", "time": 2.0, "stop": True, "value": 3.0},
]


def test_safety_metrics_by_hand():
    got = safety_metrics(make_log(events=EVENTS))
    assert got["safety_stops"] == 2
    assert got["first_stop_s"] == 1.5
    assert got["first_stop_kind"] == "torque_rate"
    assert got["first_stop_joint"] == "a"
    assert got["velocity_limit_events"] == 2
    assert got["initial_torque_nm"] == [50.0, 0.0]
    # t < 1 s: rows 0, 1; |Δτ| / dt = 50 / 0.5 = 100 and 0 / 0.5 = 0 (row 2 at t = 1 excluded:
    # including it would give joint 1 a rate of 2 / 0.5 = 4).
    assert got["torque_rate_peak_first_second"] == pytest.approx([100.0, 0.0], rel=REL)


def test_safety_metrics_without_events():
    got = safety_metrics(make_log())
    assert got["safety_stops"] == 0
    assert got["first_stop_s"] is None and got["first_stop_kind"] is None
    assert got["first_stop_joint"] is None


# P_h = τ_e θ̇: joint 0 [10, 1, 2, −2, 2, −2], joint 1 [0, 0, −3, 4, 0, 0]
# P_r = τ θ̇:   joint 0 [50, 0, 1, 3, 1, 3],   joint 1 [0, 0, −2, −1, −1, 15]
@pytest.mark.parametrize(
    ("period", "expected"),
    [
        # T = 1.5: (2.5 + 0.5)/1.5 = 2 cycles, all 6 rows, count 2 → Σ·0.5/2
        (
            1.5,
            {
                "patient_work_per_cycle_j": [11 * 0.25, 1 * 0.25],
                "patient_positive_work_per_cycle_j": [15 * 0.25, 4 * 0.25],
                "patient_power_peak_w": [10.0, 4.0],
                "robot_work_per_cycle_j": [58 * 0.25, 11 * 0.25],
                "robot_assist_fraction": [5 / 6, 1 / 6],
                "robot_resist_fraction": [0.0, 3 / 6],
            },
        ),
        # T = 1.25: 3/1.25 = 2.4 → 2 cycles, rows t < 2.5 (0..4), count 2
        (
            1.25,
            {
                "patient_work_per_cycle_j": [13 * 0.25, 1 * 0.25],
                "patient_positive_work_per_cycle_j": [15 * 0.25, 4 * 0.25],
                "patient_power_peak_w": [10.0, 4.0],
                "robot_work_per_cycle_j": [55 * 0.25, -4 * 0.25],
                "robot_assist_fraction": [4 / 5, 0.0],
                "robot_resist_fraction": [0.0, 3 / 5],
            },
        ),
        # T = 2: 1 cycle, rows t < 2 (0..3), count 1 → Σ·0.5
        (
            2.0,
            {
                "patient_work_per_cycle_j": [11 * 0.5, 1 * 0.5],
                "patient_positive_work_per_cycle_j": [13 * 0.5, 4 * 0.5],
                "patient_power_peak_w": [10.0, 4.0],
                "robot_work_per_cycle_j": [54 * 0.5, -3 * 0.5],
                "robot_assist_fraction": [3 / 4, 0.0],
                "robot_resist_fraction": [0.0, 2 / 4],
            },
        ),
        # T = 10: no whole cycle → all rows, count 1
        (
            10.0,
            {
                "patient_work_per_cycle_j": [11 * 0.5, 1 * 0.5],
                "patient_positive_work_per_cycle_j": [15 * 0.5, 4 * 0.5],
                "patient_power_peak_w": [10.0, 4.0],
                "robot_work_per_cycle_j": [58 * 0.5, 11 * 0.5],
                "robot_assist_fraction": [5 / 6, 1 / 6],
                "robot_resist_fraction": [0.0, 3 / 6],
            },
        ),
    ],
)
def test_effort_metrics_by_hand(period, expected):
    got = effort_metrics(make_log(period=period))
    for key, value in expected.items():
        assert got[key] == pytest.approx(value, rel=REL, abs=1e-15), key


def test_effort_deadband_separates_assist_from_small_power():
    # ε = 1.5 W: joint 0 P_r > 1.5 at 50 and 3, 3 → 3/6; joint 1 P_r < −1.5 only at −2 → 1/6.
    got = effort_metrics(make_log(period=1.5), power_deadband_w=1.5)
    assert got["robot_assist_fraction"] == pytest.approx([3 / 6, 1 / 6], rel=REL)
    assert got["robot_resist_fraction"] == pytest.approx([0.0, 1 / 6], rel=REL, abs=1e-15)


def test_truncated_keeps_the_first_ticks_and_the_events():
    log = make_log(events=EVENTS)
    log.extra["S"] = np.arange(12.0).reshape(6, 2)
    log.extra["const"] = np.arange(3.0)  # not on the grid: kept whole
    cut = truncated(log, 3)
    assert len(cut.t) == 3 and cut.tau.shape == (3, 2)
    np.testing.assert_array_equal(cut.tau, np.array(TAU[:3], dtype=float))
    np.testing.assert_array_equal(cut.extra["S"], np.arange(6.0).reshape(3, 2))
    assert "const" not in cut.extra
    assert cut.events == EVENTS
    np.testing.assert_array_equal(cut.effort_limit, LIMIT)


def test_stop_metrics_measure_the_ticks_before_the_stop():
    got = stop_metrics(make_log(events=EVENTS))
    assert got["stopped_at_s"] == 1.5 and got["stop_kind"] == "torque_rate"
    assert got["stop_joint"] == "a"
    before = got["metrics_before_stop"]
    # Rows t < 1.5: 0, 1, 2; one steady row (< 2) → all three: (9 + 16 + 1)/3 and (0 + 0 + 4)/3.
    assert before["rms_error_steady_deg"] == pytest.approx(
        [math.sqrt(26 / 3), math.sqrt(4 / 3)], rel=REL
    )


def test_stop_metrics_with_exactly_two_ticks_before_the_stop():
    events = [{"kind": "torque", "joint": "b", "time": 1.0, "stop": True, "value": 0.0}]
    got = stop_metrics(make_log(events=events))
    # Rows 0, 1 (t < 1.0): (9 + 16)/2 → sqrt(12.5); joint 1 zero.
    assert got["metrics_before_stop"]["rms_error_steady_deg"] == pytest.approx(
        [math.sqrt(12.5), 0.0], rel=REL, abs=1e-15
    )
    early = [{"kind": "torque", "joint": "b", "time": 0.5, "stop": True, "value": 0.0}]
    assert stop_metrics(make_log(events=early))["metrics_before_stop"] is None


def test_stop_metrics_without_a_stop():
    got = stop_metrics(make_log(events=EVENTS[:1]))
    assert got == dict.fromkeys(("stopped_at_s", "stop_kind", "stop_joint", "metrics_before_stop"))


def test_effort_deadband_is_a_strict_inequality():
    # ε = 1 W exactly equals P_r = 1 (joint 0, rows 2 and 4) and −P_r = 1 (joint 1, rows 3, 4):
    # those rows are neither assist nor resist. Joint 0 assists at 50, 3, 3 → 3/6; joint 1
    # assists at 15 → 1/6 and resists only at −2 → 1/6.
    got = effort_metrics(make_log(period=1.5), power_deadband_w=1.0)
    assert got["robot_assist_fraction"] == pytest.approx([3 / 6, 1 / 6], rel=REL)
    assert got["robot_resist_fraction"] == pytest.approx([0.0, 1 / 6], rel=REL, abs=1e-15)


def test_whole_cycles_survive_float_rounding_of_the_run_length():
    # t = (0, 0.7, 1.4), T = 0.7: the run is exactly 3 cycles, but (1.4 + 0.7)/0.7 evaluates to
    # 2.9999999999999996 in floating point; the count must still be 3 cycles of all 3 rows:
    # joint 0 P_h = (10, 1, 2) → 13·0.7/3; (2 cycles would give (10 + 1)·0.7/2 = 3.85).
    log = make_log(period=0.7, dt=0.7, k=3)
    assert (log.t[-1] + log.dt) / log.period < 3.0  # the rounding this test is about
    got = effort_metrics(log)
    assert got["patient_work_per_cycle_j"][0] == pytest.approx(13 * 0.7 / 3, rel=REL)


def test_torque_rate_with_a_single_tick_in_the_first_second():
    # dt = 1 s: only t = 0 is before 1 s; no difference exists → a rate of 0, one per joint
    got = safety_metrics(make_log(dt=1.0, period=2.0))
    assert got["torque_rate_peak_first_second"] == [0.0, 0.0]
    assert got["initial_torque_nm"] == [50.0, 0.0]
