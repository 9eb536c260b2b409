"""The patient-centred impedance objective: the softest swing under a deviation bound."""

from __future__ import annotations

import numpy as np
import pytest

from exopin.errors import ConfigError
from exopin.impedance import ImpedanceTargets
from exopin.impedance.compliance import ComplianceGoal, span_maxima
from exopin.impedance.design import build_design_problem
from exopin.impedance.search import design_impedance
from exopin.impedance.solve import solve_design

JOINTS = ("hip_abduction", "hip_flexion", "knee_flexion")
PERIOD = 1.1


def _goal(
    deviation_deg=5.0, stance=1.0, load_scale=1.0, k_h=(150.0, 150.0, 80.0)
) -> ComplianceGoal:
    """A hold torque with a swing peak at every joint, like an active patient's."""
    phase = np.arange(1100) / 1100
    bump = np.exp(-(((phase - 0.78) / 0.08) ** 2))
    load = load_scale * np.stack([9.0 * bump + 2.0, 19.0 * bump + 3.0, 23.0 * bump + 2.0], axis=1)
    return ComplianceGoal(
        phase=phase,
        load=load,
        patient_stiffness=np.array(k_h),
        deviation=np.radians(np.full(3, deviation_deg)),
        stance_fraction=stance,
    )


@pytest.fixture(scope="module")
def targets() -> ImpedanceTargets:
    return ImpedanceTargets.default(JOINTS)


@pytest.fixture(scope="module")
def designs(targets):
    """The target design and the compliant one at 5°, both with the α search."""
    fitted = design_impedance(targets, PERIOD)
    compliant = design_impedance(targets, PERIOD, goal=_goal())
    return fitted, compliant


def _diag(a: np.ndarray) -> np.ndarray:
    return np.einsum("kii->ki", a)


def test_span_maxima_equal_a_brute_force_maximum_over_each_closed_span():
    rng = np.random.default_rng(4)
    phase = np.sort(rng.uniform(0.0, 1.0, 300))
    values = rng.normal(size=(300, 2))
    got = span_maxima(phase, values, 7)
    for j in range(7):
        lo, hi = j / 7, (j + 1) / 7
        inside = (phase >= lo) & (phase <= hi)
        # the neighbours just outside the span bound the linear interpolant at its ends
        left = np.flatnonzero(phase < lo)
        right = np.flatnonzero(phase > hi)
        neighbours = [left[-1] if left.size else -1, right[0] if right.size else 0]
        expect = np.max(np.vstack([values[inside], values[neighbours]]), axis=0)
        assert np.array_equal(got[j], expect)


def test_the_bound_holds_at_every_phase_of_the_design_not_only_at_samples(designs):
    _, compliant = designs
    goal = compliant.goal
    assert compliant.certified and compliant.certificate.certified_for_all_t
    # K_d on a grid 37× finer than the knots, between the load's samples: the floor is the span's
    # largest load, so the quasi-static deviation stays within the bound everywhere.
    fine = np.arange(20 * 37 * 8) / (20 * 37 * 8)
    kd = _diag(compliant.profile.evaluate_phase(fine, PERIOD).Kd)
    load = np.stack([np.interp(fine, goal.phase, goal.load[:, i], period=1.0) for i in range(3)], 1)
    deviation = load / (kd + goal.patient_stiffness)
    assert np.all(deviation <= goal.deviation * (1 + 1e-6))
    # and the softest swing leans on the bound where the load is large (hip and knee flexion)
    assert np.all(deviation.max(axis=0)[1:] > 0.8 * goal.deviation[1:])


def test_the_compliant_swing_is_softer_than_the_fitted_one_and_stance_keeps_the_targets(
    designs, targets
):
    fitted, compliant = designs
    phase = np.arange(2000) / 2000
    swing = compliant.goal.in_swing(phase)
    goal = compliant.goal
    kd_fitted = _diag(fitted.profile.evaluate_phase(goal.phase, PERIOD).Kd)
    fitted_ok = np.all(goal.predicted_deviation(kd_fitted) <= goal.deviation, axis=0)
    assert fitted_ok.tolist() == [True, True, False]  # the targets' swing knee is too soft
    for name in ("Kd", "Cd"):
        soft = _diag(getattr(compliant.profile.evaluate_phase(phase, PERIOD), name))
        firm = _diag(getattr(fitted.profile.evaluate_phase(phase, PERIOD), name))
        # softer wherever the fitted design already meets the bound
        assert np.all(
            soft[swing].mean(axis=0)[fitted_ok] < 0.7 * firm[swing].mean(axis=0)[fitted_ok]
        )
    # and stiffer where it does not: the knee's swing stiffness rises to meet the bound
    peak = np.array([0.78])  # the load's peak
    knee = [_diag(d.profile.evaluate_phase(peak, PERIOD).Kd)[0, 2] for d in (compliant, fitted)]
    assert knee[0] > 1.5 * knee[1]
    # stance (spans not all in swing): K_d ≥ the smallest target of its span, at every sample
    stance_spans = compliant.goal.span_stance(20)
    kd = _diag(compliant.profile.evaluate_phase(phase, PERIOD).Kd)
    target = _diag(targets.sample(phase)["K_d"])
    span = np.minimum((phase * 20).astype(int), 19)
    for j in np.flatnonzero(stance_spans):
        rows = span == j
        assert np.all(kd[rows] >= target[rows].min(axis=0) * (1 - 1e-6))


def test_a_looser_bound_never_makes_the_optimum_worse(targets):
    # The feasible set grows with ξ_max, so at a fixed α the optimal objective cannot increase.
    values = []
    for deviation in (3.0, 5.0, 10.0):
        problem = build_design_problem(targets, PERIOD, goal=_goal(deviation))
        values.append(solve_design(problem, 7.0).objective)
    assert values[0] >= values[1] >= values[2]
    assert values[0] > values[2]  # and the bound binds: it does work


def test_no_load_no_deviation_floor_and_the_hold_torque_sets_it_in_closed_form():
    goal = _goal()
    floor = goal.stiffness_floor()
    expect = np.maximum(goal.load / goal.deviation - goal.patient_stiffness, 0.0)
    assert np.array_equal(floor, expect)
    zero = _goal(load_scale=0.0)
    assert np.all(zero.stiffness_floor() == 0.0)
    # with the floor as K_d the predicted deviation is the bound wherever the floor is active
    active = floor > 0
    assert np.allclose(
        goal.predicted_deviation(floor)[active],
        np.broadcast_to(goal.deviation, floor.shape)[active],
    )


def test_coupled_targets_and_bad_goals_are_refused(targets):
    with pytest.raises(ConfigError, match="per-joint"):
        build_design_problem(targets, PERIOD, structure="full", goal=_goal())
    with pytest.raises(ConfigError, match="deviation_deg"):
        _goal(deviation_deg=0.0)
    with pytest.raises(ConfigError, match="swing"):
        ComplianceGoal(np.arange(4) / 4, np.ones((4, 3)), 1.0, 0.1, swing=(0.7, 0.6))
    with pytest.raises(ConfigError, match="stance_fraction"):
        _goal(stance=-1.0)


def test_the_file_records_the_objective_and_its_predicted_deviation(designs, tmp_path):
    fitted, compliant = designs
    arrays = compliant.arrays()
    assert str(arrays["objective_kind"]) == "compliant"
    assert np.array_equal(arrays["compliance_deviation"], compliant.goal.deviation)
    assert np.all(arrays["compliance_predicted_deviation"] <= compliant.goal.deviation * (1 + 1e-6))
    assert str(fitted.arrays()["objective_kind"]) == "targets"
    assert "objective: compliant swing" in compliant.report()
    path = compliant.save(tmp_path / "c.npz")
    from exopin.impedance import load_design

    assert load_design(path).certified


def test_the_scenario_goal_is_the_patients_torque_on_a_robot_holding_theta_d():
    from exopin.api import Scenario
    from exopin.scenario.compliance import compliance_goal

    scenario = Scenario()
    goal = compliance_goal(scenario.config, scenario.robot, scenario.reference)
    # the shipped active patient: τ̂ = K_h (θ_h − θ_d) + B_h (θ̇_h − θ̇_d) with its own intent
    from exopin.human.patient import PatientIntent

    pat = scenario.config["patient"]
    t = goal.phase * scenario.reference.period
    intent = PatientIntent(
        scenario.reference,
        amplitude_scale=[
            pat["amplitude_scale"][k] for k in ("hip_abduction", "hip_flexion", "knee")
        ],
        lag_s=pat["lag_fraction"] * scenario.reference.period,
    )
    q_h, qd_h, _ = intent.evaluate(t)
    q_d, qd_d, _ = scenario.reference.evaluate(t)
    k_h = np.array([pat["stiffness"][k] for k in ("hip_abduction", "hip_flexion", "knee")])
    b_h = np.array([pat["damping"][k] for k in ("hip_abduction", "hip_flexion", "knee")])
    expect = np.abs(k_h * (q_h - q_d) + b_h * (qd_h - qd_d))
    assert np.allclose(goal.load, expect, rtol=1e-9, atol=1e-9)
    assert np.array_equal(goal.patient_stiffness, k_h)


def test_an_unknown_objective_is_one_config_error():
    from exopin.api import Scenario

    with pytest.raises(ConfigError, match="impedance.objective"):
        Scenario(overrides={"impedance.objective": "softest"})


def test_the_closed_loop_comparison_measures_what_a_run_of_its_own_gives(tmp_path):
    from exopin.api import Scenario
    from exopin.cli.main import main
    from exopin.studies.compliance import compare_objectives

    config = tmp_path / "short.toml"
    config.write_text("[scenario]\nduration = 2.2\n")
    result = compare_objectives(str(config), settings=((5.0, 1.0),))
    asmc, fitted, compliant = result["rows"]
    assert [r["key"] for r in result["rows"]] == ["asmc", "targets", "compliant 5° stance 1"]
    for row in (fitted, compliant):
        assert np.allclose(
            row["ratio_to_asmc"],
            np.array(row["interaction_rms_nm"]) / np.array(asmc["interaction_rms_nm"]),
        )
        assert row["certificate"]["certified_for_all_t"]
    # the same compliant run on its own: the swing deviation max |θ_r − θ_d| after one cycle
    scenario = Scenario(
        str(config),
        overrides={
            "impedance.objective": "compliant",
            "impedance.compliance.deviation_deg": 5.0,
            "impedance.compliance.stance_fraction": 1.0,
        },
        seed=0,
    )
    log = scenario.run("imp-asmc").logs["imp-asmc"]
    phase = np.mod(log.t / log.period, 1.0)
    mask = (log.t >= log.period) & (phase >= 0.6)
    expect = np.degrees(np.abs(log.q_r[mask] - log.q_d[mask]).max(axis=0))
    assert np.array_equal(np.array(compliant["swing_max_deviation_deg"]), expect)
    assert compliant["swing_max_deviation_deg"] != fitted["swing_max_deviation_deg"]
    # the command writes the same table into the gallery
    gallery = tmp_path / "viz"
    gallery.mkdir()
    assert main(["design", "--compare", "--config", str(config), "--gallery", str(gallery)]) == 0
    text = (gallery / "impedance_compliance.md").read_text()
    assert "IMP-ASMC, compliant: ξ within 5°" in text and "ASMC (no impedance)" in text


def test_a_study_over_two_gaits_designs_the_compliant_impedance_for_each_gait():
    """Under the compliant objective the load is the gait's: one design per gait, as alone."""
    import copy

    from exopin.io.config import load_config
    from exopin.scenario import build_robot
    from exopin.scenario.impedance_table import build_impedance, impedance_table
    from exopin.studies.montecarlo import impedance_tables

    config = load_config(None, {"impedance.objective": "compliant"})
    tables = impedance_tables(config, ("natural", "second"))
    robot = build_robot(config)
    for gait in ("natural", "second"):
        alone = copy.deepcopy(config)
        alone["scenario"]["trajectory"] = gait
        period = float(config["scenario"]["period"])
        own = impedance_table(build_impedance(alone, robot, period), period, 1e-3)
        np.testing.assert_array_equal(tables[gait].Kd, own.Kd, err_msg=gait)
    assert not np.array_equal(tables["natural"].Kd, tables["second"].Kd)
    # the targets objective does not depend on the gait: one design for both
    shared = impedance_tables(load_config(None, {}), ("natural", "second"))
    assert shared["natural"] is shared["second"]
