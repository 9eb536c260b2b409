"""The closed loop, checked from outside: the plant it integrates and what the controller sees.

The central check replays a logged run through ``pin.aba``: the accelerations the loop actually
produced, (θ̇_{k+1} − θ̇_k)/dt, must be those of the *perturbed* model driven by the logged
τ + τ_e − τ_d (paper eq 2–3 with the interaction added), not those of the nominal model. A loop
that integrated the nominal model (losing the ±20 % uncertainty of every comparison) fails it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from exopin.control.base import Controller, Measurement
from exopin.errors import SimulationDiverged
from exopin.io.config import load_config
from exopin.scenario import build_world, make_controller
from exopin.simulation.loop import run

DURATION = 0.3  # s: 300 ticks, enough for the replay statistics, a fraction of a second to run


def _replay(log, model) -> np.ndarray:
    """Trapezoidal acceleration over each period: mean of ABA at its two ends, inputs held."""
    data = model.createData()
    out = np.empty((len(log.t) - 1, log.q.shape[1]))
    for k in range(len(log.t) - 1):
        force = log.tau[k] + log.tau_e[k] - log.tau_d[k]
        a0 = pin.aba(model, data, log.q[k], log.qd[k], force)
        a1 = pin.aba(model, data, log.q[k + 1], log.qd[k + 1], force)
        out[k] = 0.5 * (a0 + a1)
    return out


@pytest.fixture(scope="module")
def perturbed_run():
    config = load_config(overrides={"scenario.duration": DURATION})
    assert config["scenario"]["uncertainty"] == pytest.approx(0.2)
    world = build_world(config)
    return world, run(world, make_controller("smc", world.robot, config))


def test_the_loop_integrates_the_perturbed_model_not_the_nominal_one(perturbed_run):
    world, log = perturbed_run
    achieved = np.diff(log.qd, axis=0) / log.dt
    residual_true = achieved - _replay(log, world.true_model)
    residual_nominal = achieved - _replay(log, world.robot.model)
    rms_true = np.sqrt(np.mean(residual_true**2))
    rms_nominal = np.sqrt(np.mean(residual_nominal**2))
    # RK4 vs the trapezoid over 1 ms: O(dt²·jerk), measured 6e-3 rad/s² at most on this run.
    assert np.max(np.abs(residual_true)) < 0.02
    # The ±20 % model error shows as accelerations off by ~0.3–17 rad/s² (measured): ≥ 100×.
    assert rms_nominal > 100 * rms_true


def test_the_true_model_differs_from_the_nominal_by_at_most_the_level(perturbed_run):
    world, _ = perturbed_run
    nominal, true = world.robot.model, world.true_model
    ratios = []
    for i in range(1, nominal.njoints):
        ratio = true.inertias[i].mass / nominal.inertias[i].mass
        assert abs(ratio - 1.0) <= 0.2 + 1e-12  # |δ| ≤ level
        ratios.append(ratio)
        lengths = np.asarray(true.jointPlacements[i].translation)
        nominal_lengths = np.asarray(nominal.jointPlacements[i].translation)
        nz = nominal_lengths != 0.0
        assert np.all(np.abs(lengths[nz] / nominal_lengths[nz] - 1.0) <= 0.2 + 1e-12)
    # Uniform δ on 3 links: all three within 1 % of nominal has probability (0.05)^3 ≈ 1e-4.
    assert max(abs(r - 1.0) for r in ratios) > 0.01


def test_without_uncertainty_the_replay_matches_the_nominal_model():
    """The cross-check that the replay is not vacuous: at 0 % both models are one."""
    config = load_config(overrides={"scenario.duration": 0.1, "scenario.uncertainty": 0.0})
    world = build_world(config)
    log = run(world, make_controller("smc", world.robot, config))
    achieved = np.diff(log.qd, axis=0) / log.dt
    assert np.max(np.abs(achieved - _replay(log, world.robot.model))) < 0.02  # as above


class Spy(Controller):
    """Records every Measurement and returns a fixed, large torque pattern."""

    name = "spy"

    def __init__(self, torque: np.ndarray):
        self.torque = np.asarray(torque, dtype=float)
        self.seen: list[Measurement] = []

    def reset(self, dt: float) -> None:
        self.dt = dt
        self.seen = []

    def step(self, m: Measurement) -> np.ndarray:
        self.seen.append(m.copy())
        k = len(self.seen)
        return self.torque * (1.0 if k % 2 else -0.5)


def _spy_run(ideal: bool, torque=(500.0, 1.0, -2.0), **overrides):
    over = {
        "scenario.duration": 0.05,
        "scenario.ideal_sensing": ideal,
        "safety.enabled": False,
    }
    over.update(overrides)
    config = load_config(overrides=over)
    world = build_world(config)
    world.supervisor = None
    world.smooth_start = None
    world.motion_limits = None
    spy = Spy(torque)
    return world, spy, run(world, spy)


def test_the_controller_sees_measurements_and_the_last_applied_torque():
    world, spy, log = _spy_run(ideal=False)
    assert len(spy.seen) == len(log.t)
    limit = world.robot.effort_limits
    for k, m in enumerate(spy.seen):
        assert m.t == log.t[k]
        np.testing.assert_array_equal(m.q_ref, world.q_d[k])
        np.testing.assert_array_equal(m.qd_ref, world.qd_d[k])
        np.testing.assert_array_equal(m.qdd_ref, world.qdd_d[k])
        np.testing.assert_array_equal(m.qd, log.z2[k])  # the observer's velocity
        np.testing.assert_allclose(m.tau_e, log.tau_e[k] + world.cuff_noise[k], rtol=0, atol=0)
        previous = np.zeros(3) if k == 0 else log.tau[k - 1]
        np.testing.assert_array_equal(m.tau_prev, previous)
        # θ measured = true θ + encoder noise, rounded to one count (half a count at most).
        r = world.encoder_resolution
        assert r > 0.0
        assert np.all(np.abs(m.q - (log.q[k] + world.encoder_noise[k])) <= 0.5 * r + 1e-15)
        np.testing.assert_allclose(m.q / r, np.rint(m.q / r), rtol=0, atol=1e-6)
    # The applied torque is the command clipped at the effort limits (500 N·m saturates).
    np.testing.assert_array_equal(log.tau, np.clip(log.tau_cmd, -limit, limit))
    assert np.any(np.abs(log.tau_cmd) > limit)


def test_with_ideal_sensing_the_controller_sees_the_true_state():
    world, spy, log = _spy_run(ideal=True)
    for k, m in enumerate(spy.seen):
        np.testing.assert_array_equal(m.q, log.q[k])
        np.testing.assert_array_equal(m.qd, log.qd[k])


def test_the_observer_starts_at_the_first_measurement():
    # Encoder noise of 0.05° (≈ 18 counts): two ticks' measurements differ, so ẑ1(0) must be
    # the one of tick 0, not of any other tick.
    world, spy, log = _spy_run(ideal=False, **{"noise.encoder_std_deg": 0.05})
    assert np.all(
        np.abs(world.encoder_noise[0] - world.encoder_noise[1]) > world.encoder_resolution
    )
    np.testing.assert_array_equal(log.z1[0], spy.seen[0].q)


def test_without_encoder_counts_the_measurement_is_not_rounded():
    world, spy, log = _spy_run(ideal=False, **{"noise.encoder_counts": 0})
    assert world.encoder_resolution == 0.0
    for k, m in enumerate(spy.seen):
        np.testing.assert_allclose(m.q, log.q[k] + world.encoder_noise[k], rtol=0, atol=1e-15)


def test_divergence_is_caught_at_the_limit():
    config = load_config(overrides={"scenario.duration": 0.3})
    world = build_world(config)
    world.supervisor = None
    q0 = np.linalg.norm(world.q0)
    # A limit just above ‖θ(0)‖ passes the first tick; a limit just below it stops at t = 0.
    world.divergence_limit = 0.999 * q0
    with pytest.raises(SimulationDiverged, match="smc"):
        run(world, make_controller("smc", world.robot, config))
    world.divergence_limit = 1.5 * q0 + 10.0
    log = run(world, make_controller("smc", world.robot, config))
    assert len(log.t) == len(world.t)


def test_the_run_starts_at_the_worlds_initial_state():
    config = load_config(overrides={"scenario.duration": 0.05})
    world = build_world(config)
    log = run(world, make_controller("smc", world.robot, config))
    np.testing.assert_array_equal(log.q[0], world.q0)
    np.testing.assert_array_equal(log.qd[0], world.v0)
    # θ(0) = θ_d(0) + the configured offset (2°, −3°, 4°): the controller starts off its target.
    np.testing.assert_allclose(np.degrees(log.q[0] - world.q_d[0]), [2.0, -3.0, 4.0], rtol=1e-12)


def test_a_passive_joint_starts_at_rest_and_follows_its_spring():
    over = {
        "scenario.duration": 0.2,
        "scenario.uncertainty": 0.0,
        "robot.passive.knee_flexion.stiffness": 50.0,
        "robot.passive.knee_flexion.rest_deg": 10.0,
        "robot.passive.knee_flexion.damping": 1.0,
    }
    config = load_config(overrides=over)
    world = build_world(config)
    assert world.robot.n == 2 and world.robot.joint_names == ("hip_abduction", "hip_flexion")
    log = run(world, make_controller("smc", world.robot, config))
    knee = log.extra["q_passive"][:, 0]
    assert knee[0] == pytest.approx(np.radians(10.0), rel=1e-12)
    np.testing.assert_array_equal(log.q[0], world.q0)
    np.testing.assert_array_equal(log.qd[0], world.v0)
    # Replay the first step through the full model: the knee, at rest with velocity 0, carries
    # no spring or damper torque: the generalized force is (τ + τ_e − τ_d, 0).
    model = world.true_model
    q_full = np.array([log.q[0, 0], log.q[0, 1], knee[0]])
    v_full = np.array([log.qd[0, 0], log.qd[0, 1], 0.0])
    force = np.append(log.tau[0] + log.tau_e[0] - log.tau_d[0], 0.0)
    a0 = pin.aba(model, model.createData(), q_full, v_full, force)
    achieved = (log.qd[1] - log.qd[0]) / log.dt
    # One 1 ms step: the knee accelerates at ~100 rad/s² and drags the hip; the one-ended
    # replay is then off by 0.13 rad/s² (measured): tolerance 0.5.
    np.testing.assert_allclose(achieved, a0[:2], rtol=0, atol=0.5)
    # Not vacuous: a knee started at 0 rad instead of its 10° rest (spring torque 50·0.175 =
    # 8.7 N·m) would move the hip's acceleration by ~21 rad/s² (measured), 40× the tolerance.
    wrong = force.copy()
    wrong[2] = -50.0 * knee[0]
    a_wrong = pin.aba(model, model.createData(), q_full, v_full, wrong)
    assert np.max(np.abs(a_wrong[:2] - a0[:2])) > 20 * 0.5


def _detail_world(q_d, limits=None):
    from types import SimpleNamespace

    from exopin.model.robot import default_urdf, load_robot

    robot = load_robot(default_urdf())
    t = 0.01 * np.arange(len(q_d))
    return SimpleNamespace(q_d=np.asarray(q_d, dtype=float), motion_limits=limits, robot=robot, t=t)


def test_divergence_detail_blames_a_reference_outside_the_range_by_more_than_the_band():
    from exopin.simulation.loop import _divergence_detail

    # Knee range [−0.0873, 2.0944] rad (URDF), band 5° = 0.0873 rad: θ_d = 2.22 rad is 0.126 rad
    # (7.2°) outside, beyond the band (and within 10°, so the band's value matters); row 2.
    q_d = [[0.0, 0.0, 1.0], [0.0, 0.0, 1.5], [0.0, 0.0, 2.22], [0.0, 0.0, 1.0]]
    text = _divergence_detail(_detail_world(q_d), np.array([0.1, 0.2, 3.0]), 10.0)
    assert "knee_flexion" in text and "t = 0.020 s" in text and "0.126 rad outside" in text
    assert "reference itself is implausible" in text and "range of motion" in text
    # Below the range works the same way (lower − θ_d > band): hip abduction at −0.5 rad,
    # 0.151 rad (8.7°) below −0.3491.
    q_d = [[-0.5, 0.0, 0.0], [0.0, 0.0, 0.0]]
    text = _divergence_detail(_detail_world(q_d), np.zeros(3), 10.0)
    assert "hip_abduction" in text and "t = 0.000 s" in text and "0.151 rad outside" in text
    # Out of range *and* beyond the norm limit: the range is named (the more specific cause).
    q_d = [[0.0, 0.0, 2.22]]
    text = _divergence_detail(_detail_world(q_d), np.zeros(3), 2.0)
    assert "outside its range of motion" in text and "‖θ_d‖ reaches" not in text


def test_divergence_detail_inside_the_band_blames_the_gains():
    from exopin.simulation.loop import _divergence_detail

    # 2.15 rad: 0.056 rad beyond the knee's 2.0944 limit, inside the 0.0873 rad band.
    q_d = [[0.0, 0.0, 1.0], [0.0, 0.0, 2.15]]
    text = _divergence_detail(_detail_world(q_d), np.array([0.0, 0.0, 3.0]), 10.0)
    assert "lower the gains" in text and "implausible" not in text
    assert "left ‖θ‖ < 10.0 rad" in text


def test_divergence_detail_with_motion_limits_uses_their_range_and_band():
    from exopin.control.shaping import MotionLimits
    from exopin.simulation.loop import _divergence_detail

    limits = MotionLimits(np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0]), band=0.1)
    q_d = [[0.0, 1.15, 0.0]]  # 0.15 rad beyond the clinical 1 rad (band 0.1), inside the URDF's
    text = _divergence_detail(_detail_world(q_d, limits), np.zeros(3), 10.0)
    assert "hip_flexion" in text and "[-1, 1] rad" in text
    # Exactly the band beyond the limit (dyadic numbers: 1.125 − 1 = 0.125 exactly) is not
    # "more than the band".
    limits = MotionLimits(np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0]), band=0.125)
    text = _divergence_detail(_detail_world([[0.0, 1.125, 0.0]], limits), np.zeros(3), 10.0)
    assert "lower the gains" in text


def test_divergence_detail_blames_a_reference_beyond_the_norm_limit():
    from exopin.simulation.loop import _divergence_detail

    # Inside every range, but ‖θ_d‖ = ‖(0.3, 1.5, 2.0)‖ = 2.517 ≥ a limit of 2.5 rad, at row 1.
    q_d = [[0.0, 0.0, 0.0], [0.3, 1.5, 2.0], [0.0, 0.0, 0.1]]
    text = _divergence_detail(_detail_world(q_d), np.zeros(3), 2.5)
    assert "‖θ_d‖ reaches 2.52 rad at t = 0.010 s, beyond 2.5 rad" in text
    # Just above the norm: 2.52 < 2.6 → no blame on the reference.
    text = _divergence_detail(_detail_world(q_d), np.zeros(3), 2.6)
    assert "lower the gains" in text
    # The norm exactly at the limit counts (≥).
    norm = float(np.linalg.norm([0.3, 1.5, 2.0]))
    assert "implausible" in _divergence_detail(_detail_world(q_d), np.zeros(3), norm)


def test_divergence_is_caught_at_the_largest_angle_of_the_run():
    config = load_config(overrides={"scenario.duration": 0.3})
    world = build_world(config)
    log = run(world, make_controller("smc", world.robot, config))
    peak = float(np.max(np.linalg.norm(log.q, axis=1)))
    world.divergence_limit = 1.001 * peak
    assert len(run(world, make_controller("smc", world.robot, config)).t) == len(world.t)
    world.divergence_limit = 0.999 * peak
    with pytest.raises(SimulationDiverged):
        run(world, make_controller("smc", world.robot, config))


def test_the_observer_starts_at_the_reference_velocity_or_the_configured_one():
    config = load_config(overrides={"scenario.duration": 0.02})
    world = build_world(config)
    world.observer_velocity0 = None
    log = run(world, make_controller("smc", world.robot, config))
    np.testing.assert_array_equal(log.z2[0], world.qd_d[0])
    np.testing.assert_array_equal(log.z3[0], 0.0)
    world.observer_velocity0 = np.array([0.5, -0.5, 1.0])
    log = run(world, make_controller("smc", world.robot, config))
    np.testing.assert_array_equal(log.z2[0], [0.5, -0.5, 1.0])


def test_wall_time_is_the_duration_of_the_loop():
    config = load_config(overrides={"scenario.duration": 0.05})
    world = build_world(config)
    log = run(world, make_controller("smc", world.robot, config))
    assert 0.0 < log.wall_time_s < 30.0  # 50 ticks take milliseconds; not a clock reading


@pytest.mark.parametrize("ideal", [False, True])
def test_smooth_start_blends_the_reference_from_the_measured_posture(ideal):
    from exopin.control.shaping import SmoothStart

    config = load_config(
        overrides={
            "scenario.duration": 0.05,
            "scenario.ideal_sensing": ideal,
            "safety.enabled": False,
        }
    )
    world = build_world(config)
    world.motion_limits = None
    world.smooth_start = SmoothStart(0.02)  # 20 ticks of blend
    q_d_before = world.q_d.copy()
    spy = Spy((0.0, 0.0, 0.0))
    log = run(world, spy)
    # b(0) = 1: the reference starts at the posture the controller sees (measured, or true θ).
    start = log.q[0] if ideal else spy.seen[0].q
    np.testing.assert_allclose(spy.seen[0].q_ref, start, rtol=0, atol=1e-15)
    np.testing.assert_allclose(spy.seen[0].qd_ref, world.qd_d[0], rtol=0, atol=1e-15)  # ḃ(0) = 0
    for k in range(20, 50):  # from T_b on: θ_d itself
        np.testing.assert_array_equal(spy.seen[k].q_ref, world.q_d[k])
    assert np.any(spy.seen[10].q_ref != world.q_d[10])
    np.testing.assert_array_equal(world.q_d, q_d_before)  # the world's θ_d is not modified
    np.testing.assert_array_equal(log.q_d, q_d_before)
    np.testing.assert_array_equal(log.q_r[0], spy.seen[0].q_ref)


def test_motion_limits_clip_a_pure_controllers_reference():
    from exopin.control.shaping import MotionLimits

    config = load_config(overrides={"scenario.duration": 0.05, "safety.enabled": False})
    world = build_world(config)
    world.smooth_start = None
    q_d_before = world.q_d.copy()
    # A range whose upper edge sits just above the reference's start: the band clips it.
    lower = q_d_before.min(axis=0) - 1.0
    upper = q_d_before[0] + 0.01
    world.motion_limits = MotionLimits(lower, upper, band=0.05)
    spy = Spy((0.0, 0.0, 0.0))
    run(world, spy)
    expected = [q_d_before.copy(), world.qd_d.copy(), world.qdd_d.copy()]
    MotionLimits(lower, upper, band=0.05).apply(*expected)
    for k, m in enumerate(spy.seen):
        np.testing.assert_array_equal(m.q_ref, expected[0][k])
        np.testing.assert_array_equal(m.qd_ref, expected[1][k])
        assert np.all(m.q_ref < upper)
    assert np.any(expected[0] != q_d_before)  # the clip acted
    np.testing.assert_array_equal(world.q_d, q_d_before)


def test_an_impedance_controller_tracks_a_reference_clipped_by_the_motion_limits():
    """θ_r = θ_d + ξ is clipped tick by tick inside the impedance loop: with an upper limit
    10 mrad below the reference's maximum, every tracked θ_r stays below it (the soft clip keeps
    c(θ) < θ_max); without limits the same run's θ_r goes above it."""
    from exopin.control.shaping import MotionLimits
    from exopin.scenario import build_impedance, build_reference, impedance_table

    config = load_config(overrides={"scenario.duration": 0.3})
    world = build_world(config)
    period = build_reference(config, world.robot).period
    table = impedance_table(build_impedance(config, world.robot, period), period, 1e-3)
    upper = world.q_d.max(axis=0) - 0.01
    lower = world.q_d.min(axis=0) - 1.0
    world.motion_limits = MotionLimits(lower, upper, band=0.05)
    log = run(world, make_controller("imp-smc", world.robot, config, table))
    assert np.all(log.q_r < upper)
    assert "xi" not in log.extra  # ξ is logged only on request (world.log_impedance)
    world.motion_limits = None
    world.log_impedance = True
    log = run(world, make_controller("imp-smc", world.robot, config, table))
    assert np.all(np.any(log.q_r >= upper, axis=0))
    assert log.extra["xi"].shape == log.q.shape and "tank_energy" in log.extra
    # A pure controller has no ξ to log, whatever the world asks.
    log = run(world, make_controller("smc", world.robot, config))
    assert "xi" not in log.extra
