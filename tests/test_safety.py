"""Motion limits, smooth start and the safety supervisor: closed forms on short runs."""

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from exopin.control.shaping import MotionLimits, SmoothStart, smoothstep
from exopin.control.supervisor import SafetySupervisor
from exopin.errors import ConfigError
from exopin.io.config import load_config
from exopin.scenario import build_world, make_controller
from exopin.simulation.log import RunLog
from exopin.simulation.loop import run
from exopin.simulation.metrics import effort_metrics, safety_metrics

# ---------------------------------------------------------------- motion limits


def _limits():
    return MotionLimits(np.radians([-10.0, 0.0]), np.radians([30.0, 60.0]), np.radians(5.0))


def test_reference_outside_the_range_is_clipped_with_continuous_derivatives():
    """A sinusoid swinging past both limits: clipped inside them, θ̇ and θ̈ are its derivatives."""
    lim = _limits()
    t = np.linspace(0.0, 2.0, 20001)
    dt = t[1] - t[0]
    w = 2.0 * np.pi
    amp = np.radians([30.0, 45.0])
    mid = np.radians([10.0, 30.0])
    q = mid + amp * np.sin(w * t)[:, None]
    qd = amp * w * np.cos(w * t)[:, None]
    qdd = -amp * w**2 * np.sin(w * t)[:, None]
    assert lim.apply(q, qd, qdd)
    assert np.all(q < lim.upper) and np.all(q > lim.lower)
    # The derivatives are those of the clipped position: integrating θ̈ gives θ̇, θ̇ gives θ.
    for f, df in ((q, qd), (qd, qdd)):
        integral = f[0] + cumulative_trapezoid(df, dx=dt, axis=0, initial=0.0)
        # trapezoid at 0.1 ms: measured 1.2e-7 rad and 2.3e-5 rad/s (4.4× under 1e-4); a wrong
        # chain rule: O(1)
        np.testing.assert_allclose(integral, f, atol=1e-4)
    # Continuity: no jump in any derivative anywhere (steps bounded by their rate times dt).
    # 1.01: the sampled max rate may miss the true one by O(dt²); measured ratios 1.000001.
    for sig, bound in ((q, np.abs(qd).max() * dt), (qd, np.abs(qdd).max() * dt)):
        assert np.max(np.abs(np.diff(sig, axis=0))) <= 1.01 * bound


def test_reference_inside_the_band_is_unchanged_bit_for_bit():
    lim = _limits()
    q = np.radians([10.0, 30.0])
    before = q.copy()
    qd, qdd = np.array([1.0, -2.0]), np.array([3.0, 4.0])
    assert not lim.apply(q, qd, qdd)
    assert np.array_equal(q, before) and qd[0] == 1.0 and qdd[1] == 4.0


def test_motion_limits_check_their_input():
    with pytest.raises(ConfigError, match="lower < upper"):
        MotionLimits(np.array([1.0]), np.array([0.0]), 0.1)
    with pytest.raises(ConfigError, match="half"):
        MotionLimits(np.array([0.0]), np.array([0.1]), 0.1)


# ---------------------------------------------------------------- smooth start


def test_smoothstep_is_c2_with_flat_ends():
    s, ds, dds = smoothstep(np.array([0.0, 1.0]))
    np.testing.assert_array_equal(s, [0.0, 1.0])
    np.testing.assert_array_equal(ds, [0.0, 0.0])
    np.testing.assert_array_equal(dds, [0.0, 0.0])
    x = np.linspace(0, 1, 10001)
    s, ds, dds = smoothstep(x)
    # np.gradient is a central difference at h = 1e-4: error h²/6·|s⁽³⁾| ≤ 1e-8·60/6 = 1e-7,
    # measured 1.0e-7 and 6.0e-7 (for ds, |s⁽⁴⁾| ≤ 360); 10× and 17× under the bounds
    np.testing.assert_allclose(np.gradient(s, x)[1:-1], ds[1:-1], atol=1e-6)
    np.testing.assert_allclose(np.gradient(ds, x)[1:-1], dds[1:-1], atol=1e-5)


def _quiet(**extra):
    base = {
        "scenario.duration": 1.2,
        "scenario.uncertainty": 0.0,
        "disturbance.amplitude": 0.0,
        "noise.encoder_std_deg": 0.0,
        "noise.encoder_counts": 0,
        "noise.cuff_std": 0.0,
    }
    base.update(extra)
    return load_config(overrides=base)


def test_smooth_start_begins_at_the_measured_posture_without_a_torque_rate_jump():
    """With the blend the initial error is zero: CTC's first torque is its feed-forward alone.

    True-state feedback, exact model: CTC's τ_0 = M(θ_0)θ̈_r(0) + h(θ_0, θ̇_0) (one RNEA) with
    the blend, since e(0) = ė(0) = 0 and θ̈_r(0) = θ̈_d(0) (b̈(0) = 0); without it the error-driven
    term saturates the drives at the first tick.
    """
    import pinocchio as pin

    logs = {}
    for blend in (0.0, 0.5):
        config = _quiet(
            **{
                "limits.smooth_start_s": blend,
                "patient.model": "passive",
                "scenario.ideal_sensing": True,
            }
        )
        world = build_world(config)
        logs[blend] = run(world, make_controller("ctc", world.robot, config))
    smooth, abrupt = logs[0.5], logs[0.0]
    np.testing.assert_array_equal(smooth.q_r[0], smooth.q[0])  # starts at the measured posture
    np.testing.assert_array_equal(smooth.qd_r[0], smooth.qd[0])
    # without the blend the start is off by the configured initial offset (measured 4°)
    assert np.max(np.abs(abrupt.q_r[0] - abrupt.q[0])) > np.radians(1.0)
    np.testing.assert_array_equal(smooth.q_r[600:], smooth.q_d[600:])  # blend over by 0.5 s
    # Derivatives consistent: θ̇_r is the derivative of θ_r through the blend.
    integral = smooth.q_r[0] + cumulative_trapezoid(smooth.qd_r, dx=smooth.dt, axis=0, initial=0)
    # trapezoid at 1 ms: measured 7.4e-6 rad (13× under 1e-4); a wrong θ̇_r: O(δ) = 0.07
    np.testing.assert_allclose(integral, smooth.q_r, atol=1e-4)
    model = world.robot.model
    ff = pin.rnea(model, model.createData(), smooth.q[0], smooth.qd[0], smooth.qdd_d[0])
    # the same RNEA call: measured identical; 1e-9 N·m on torques of 20 to 45 N·m is slack for
    # CTC computing it along another path
    np.testing.assert_allclose(smooth.tau[0], ff, rtol=1e-9, atol=1e-9)
    assert np.max(np.abs(abrupt.tau[0] - ff)) > 10.0  # measured 194 N·m (the error term)
    rate_s = safety_metrics(smooth)["torque_rate_peak_first_second"]
    rate_a = safety_metrics(abrupt)["torque_rate_peak_first_second"]
    print(f"first-second peak torque rate [N·m/s]: smooth {rate_s}, abrupt {rate_a}")
    assert max(rate_s) < max(rate_a)  # measured 2.7e3 against 1.6e4 N·m/s


def test_smooth_start_checks_its_duration():
    with pytest.raises(ConfigError, match="positive"):
        SmoothStart(0.0)


# ---------------------------------------------------------------- supervisor


def _resisting(mode="damping", torque=80.0, start=0.75):
    config = _quiet(
        **{
            "scenario.duration": 1.3,
            "patient.resist_torque": {"knee": torque, "default": 0.0},
            "patient.resist_start": start,
            "patient.resist_duration": 0.4,
            "safety.stop_mode": mode,
        }
    )
    world = build_world(config)
    return config, world


@pytest.mark.parametrize("mode", ["damping", "ramp"])
def test_a_patient_pushing_past_the_threshold_triggers_the_stop_at_the_configured_time(mode):
    config, world = _resisting(mode)
    log = run(world, make_controller("asmc", world.robot, config))
    limit = config["safety"]["interaction_limit"]["knee"]
    hold = int(round(config["safety"]["interaction_time"] / log.dt))
    over = np.abs(log.tau_e[:, 2]) > limit  # cuff noise is off: measured = true
    k0 = int(np.argmax(over))
    assert over[k0 : k0 + hold].all(), "the scripted push must stay above the threshold"
    stops = log.stops
    assert (
        len(stops) == 1
        and stops[0]["kind"] == "interaction"
        and stops[0]["joint"] == "knee_flexion"
    )
    # the tick's own time stamp (measured equal); 1e-12 s of slack, ≪ one 1 ms tick
    assert stops[0]["time"] == pytest.approx(log.t[k0 + hold - 1], abs=1e-12)
    k_stop = k0 + hold - 1
    after = slice(k_stop + 1, None)
    if mode == "damping":
        B = np.array([40.0, 40.0, 5.0])  # default.toml, each below its cap ¼·ω0·I (240, 75, 7.4)
        # one product: measured identical; 1e-12 ≈ 5e3 ulp of slack
        np.testing.assert_allclose(log.tau_cmd[after], -B * log.z2[after], rtol=1e-12)
    else:
        ramp = log.tau_cmd[k_stop + 1 : k_stop + 1 + int(0.2 / log.dt)]
        # never grows (1e-12 N·m rounding slack); measured: falls by ≥ 0.09 N·m every tick
        assert np.all(np.diff(np.abs(ramp), axis=0) <= 1e-12)
        assert np.all(log.tau_cmd[k_stop + 1 + int(0.2 / log.dt) :] == 0.0)
    m = safety_metrics(log)
    assert m["safety_stops"] == 1 and m["first_stop_joint"] == "knee_flexion"


def test_no_stop_when_the_push_is_over_the_threshold_for_less_than_its_time_and_events_round_trip(
    tmp_path,
):
    # A 30 N·m push takes |τ_e| at the knee to 48 N·m, over the 45 N·m threshold, but for 82
    # ticks in a row (measured), less than the 0.1 s interaction_time: no stop.
    config, world = _resisting(torque=30.0)
    log = run(world, make_controller("asmc", world.robot, config))
    over = np.abs(log.tau_e[:, 2]) > config["safety"]["interaction_limit"]["knee"]
    longest, length = 0, 0
    for o in over:
        length = length + 1 if o else 0
        longest = max(longest, length)
    hold = int(round(config["safety"]["interaction_time"] / log.dt))
    assert 0 < longest < hold
    assert log.stops == []
    config, world = _resisting()
    log = run(world, make_controller("asmc", world.robot, config))
    log.save(tmp_path / "r.npz")
    assert RunLog.load(tmp_path / "r.npz").events == log.events


def test_range_of_motion_and_saturation_stops():
    names = ("a", "b")
    sup = SafetySupervisor(
        names,
        tau_e_limit=np.inf,
        tau_e_time=0.1,
        rom_lower=np.array([-1.0, -1.0]),
        rom_upper=np.array([1.0, 1.0]),
        saturation_time=0.005,
        effort_limit=np.array([10.0, 10.0]),
        stop_mode="ramp",
        ramp_time=0.0,
    )
    sup.reset(0.001)
    zero = np.zeros(2)
    for k in range(4):  # saturated for 4 ticks: not yet 5 ms
        assert sup.step(k * 1e-3, zero, zero, zero, np.array([0.0, 12.0]))[1] == 12.0
    out = sup.step(4e-3, zero, zero, zero, np.array([0.0, 12.0]))
    assert sup.stopped and sup.events[0].kind == "saturation" and sup.events[0].joint == "b"
    np.testing.assert_array_equal(out, zero)
    sup.reset(0.001)
    sup.step(0.0, np.array([1.2, 0.0]), zero, zero, zero)
    assert sup.events[0].kind == "range_of_motion" and sup.events[0].joint == "a"
    with pytest.raises(ConfigError, match="stop_mode"):
        SafetySupervisor(
            names, tau_e_limit=1.0, tau_e_time=0.1, rom_lower=-1.0, rom_upper=1.0,
            saturation_time=1.0, effort_limit=1.0, stop_mode="brake",
        )  # fmt: skip


# ---------------------------------------------------------------- saturation window, chattering

DT = 1e-3
LIMIT = 10.0


def _one_joint(**kwargs):
    """A 1-joint supervisor that watches only the command (no interaction, no range of motion)."""
    options = {"saturation_time": 0.2, "chattering_limit": np.inf}
    options.update(kwargs)
    sup = SafetySupervisor(
        ("j",), tau_e_limit=np.inf, tau_e_time=0.1, rom_lower=-np.inf, rom_upper=np.inf,
        effort_limit=LIMIT, stop_mode="ramp", ramp_time=0.0, **options,
    )  # fmt: skip
    sup.reset(DT)
    return sup


def _drive(sup, commands):
    """Feed the commands tick by tick; the tick of the first stop, or None."""
    zero = np.zeros(1)
    for k, tau in enumerate(commands):
        out = sup.step(k * DT, zero, zero, zero, np.array([tau]))
        if sup.stopped:
            assert out[0] == 0.0  # ramp over 0 s: the torque is off from the stop tick on
            return k
        assert out[0] == tau  # untouched before the stop
    return None


def _bang_bang_through_zero(ticks):
    """+L, 0, −L, 0, +L, ...: at the limit every other tick, never two ticks in a row."""
    return [(0.0, LIMIT, 0.0, -LIMIT)[(k + 1) % 4] for k in range(ticks)]


def test_the_saturation_window_catches_a_bang_bang_command_that_crosses_zero():
    """Saturated every other tick: the 200th saturated tick (t_sat/dt = 200) is tick 2·199 = 398.

    The count within the 0.5 s window (500 ticks) grows by one every two ticks and nothing has
    left the window yet at tick 398, so the stop fires at t = 0.398 s (≈ 2·t_sat). With the window
    equal to t_sat (the old "200 ticks in a row" rule) the same command never stops: at most one
    saturated tick in a row, and at most 100 within any 200.
    """
    commands = _bang_bang_through_zero(2000)
    sup = _one_joint(saturation_window=0.5)
    assert _drive(sup, commands) == 398
    # 398 ticks of 1 ms; approx's default rel 1e-6 for k·dt rounding (measured exact)
    assert sup.events[0].kind == "saturation" and sup.stop_time == pytest.approx(0.398)
    assert abs(sup.events[0].value) == LIMIT
    assert _drive(_one_joint(saturation_window=0.2), commands) is None
    # ±L at every tick: at the limit at every tick, so the 200th tick (k = 199) stops, as before.
    flipping = [LIMIT * (-1) ** k for k in range(1000)]
    assert _drive(_one_joint(saturation_window=0.5), flipping) == 199
    assert _drive(_one_joint(saturation_window=0.2), flipping) == 199


def test_short_saturation_bursts_below_the_window_threshold_do_not_stop():
    """60-tick bursts every 250 ticks: 120 saturated ticks in any 500 (< 200); none stops.

    Over the 3 s run 720 ticks are saturated (12 bursts), so a count that never forgets would
    stop. The same bursts every 120 ticks (50 % duty) stop: 60 per burst, the 200th saturated
    tick is the 20th of the fourth burst (which starts at 360), tick 379 (all within the window).
    """
    sparse = [LIMIT if k % 250 < 60 else 0.5 * LIMIT for k in range(3000)]
    assert sum(abs(t) >= LIMIT for t in sparse) == 720
    assert _drive(_one_joint(), sparse) is None
    dense = [LIMIT if k % 120 < 60 else 0.5 * LIMIT for k in range(3000)]
    assert _drive(_one_joint(), dense) == 379


def test_the_chattering_watch_stops_a_limit_to_limit_command_and_not_a_gait_sinusoid():
    """Σ|Δτ| over the 0.2 s window against c·L·0.2 s = 300·10·0.2 = 600 N·m, checked every 20 ticks.

    ±L at every tick from zero: Σ|Δτ| after tick k is L + 2L·k; 390 N·m at the end of the first
    block (k = 19), 790 N·m > 600 at the second (k = 39): a stop at t = 0.039 s with a mean rate of
    790 / 0.2 = 3950 N·m/s. Flipping every 5 ticks: L + 2L·⌊k/5⌋ exceeds 600 from k = 150 on, the
    block ending at k = 159 sees 630 N·m. A sinusoid at the gait rate (T = 1.1 s) with 0.9 L
    amplitude has a mean rate of 4·0.9 L / T = 33 N·m/s, far below 3000.
    """
    sup = _one_joint(saturation_time=np.inf, chattering_limit=300.0)
    assert _drive(sup, [LIMIT * (-1) ** k for k in range(1000)]) == 39
    event = sup.events[0]
    assert event.kind == "chattering" and event.joint == "j" and event.stop
    assert event.value == pytest.approx(3950.0, rel=1e-12)  # sums of ±10: exact (measured)
    sup = _one_joint(saturation_time=np.inf, chattering_limit=300.0)
    assert _drive(sup, [LIMIT * (-1) ** (k // 5) for k in range(1000)]) == 159
    assert sup.events[0].value == pytest.approx(630.0 / 0.2, rel=1e-12)
    # A command far beyond the limits counts as the drive's saturated torque: the same stop.
    sup = _one_joint(saturation_time=np.inf, chattering_limit=300.0)
    assert _drive(sup, [1e4 * LIMIT * (-1) ** k for k in range(1000)]) == 39
    t = np.arange(10000) * DT
    smooth = 0.9 * LIMIT * np.sin(2.0 * np.pi * t / 1.1)
    assert _drive(_one_joint(chattering_limit=300.0), smooth.tolist()) is None


def test_window_and_chattering_settings_are_checked():
    with pytest.raises(ConfigError, match="saturation_window"):
        _one_joint(saturation_window=0.1)  # shorter than saturation_time = 0.2 s
    with pytest.raises(ConfigError, match="chattering_limit"):
        _one_joint(chattering_limit=0.0)
    with pytest.raises(ConfigError, match="inertia"):
        _one_joint(inertia=0.0)


# ---------------------------------------------------------------- the damping stop on a light joint


def _foot():
    """A 1 kg foot on a horizontal hinge: a point mass at 0.1 m plus 1e-3 kg·m² about the axis.

    I = 1·0.1² + 0.001 = 0.011 kg·m²; no gravity, so the damper alone acts: the stopped velocity
    should decay as (1 − B·dt/I)^k, without ever changing sign.
    """
    import pinocchio as pin

    model = pin.Model()
    j = model.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), "ankle")
    inertia = pin.Inertia(1.0, np.array([0.0, 0.0, -0.1]), np.diag([1e-3, 1e-3, 1e-3]))
    model.appendBodyToJoint(j, inertia, pin.SE3.Identity())
    model.gravity.linear[:] = 0.0
    return model


def _stopped_foot(supervisor, ticks=400, v0=2.0):
    """The closed loop of exopin.simulation.loop on the foot, stopped at tick 0: true velocities."""
    from exopin.control.observer import ExtendedStateObserver, nominal_b0
    from exopin.model.plant import Plant

    model = _foot()
    plant = Plant(model, dt=DT, substeps=1, effort_limit=20.0)
    plant.reset(np.zeros(1), np.array([v0]))
    observer = ExtendedStateObserver(nominal_b0(model), 200.0, 0.005, DT)
    observer.reset(np.zeros(1), np.array([v0]))
    supervisor.reset(DT)
    zero, v = np.zeros(1), []
    for k in range(ticks):
        q = plant.q.copy()
        v.append(float(plant.v[0]))
        command = np.array([25.0 if k == 0 else 0.0])  # saturated at tick 0: stop (t_sat = 1 ms)
        tau = supervisor.step(k * DT, q, observer.z2, zero, command)
        observer.update(q, plant.step(tau, zero, zero).copy())
    assert supervisor.stopped and supervisor.stop_time == 0.0
    return np.array(v)


def _foot_supervisor(**kwargs):
    return SafetySupervisor(
        ("ankle",), tau_e_limit=np.inf, tau_e_time=0.1, rom_lower=-np.inf, rom_upper=np.inf,
        saturation_time=1e-3, effort_limit=20.0, damping=20.0, **kwargs,
    )  # fmt: skip


def test_the_damping_stop_is_capped_by_the_inertia_and_decays_without_ringing():
    """B = 20 N·m·s/rad on I = 0.011 kg·m²: B·dt/I = 1.8 and B/I = 9 ω0, the velocity rings.

    Capped at ¼·ω0·I = 0.25·200·0.011 = 0.55 N·m·s/rad (B·dt/I = 0.05), it decays monotonically
    at about B/I = 50 /s: below 2·e^{−50·0.3} ≈ 6e-7 rad/s after 0.3 s; measured 5.4e-7, so the
    bound is 1e-6 (was 1e-4), and a rate of 45 /s (B 10 % low) would already give 2.7e-6.
    """
    from exopin.control.observer import nominal_b0

    inertia = 1.0 / nominal_b0(_foot())
    assert inertia[0] == pytest.approx(0.011, rel=1e-9)  # measured 3e-16 relative: rounding
    ringing = _stopped_foot(_foot_supervisor())  # today's rule: no cap
    assert np.count_nonzero(np.diff(np.sign(ringing)) != 0) >= 2, "B = 20 must ring here"
    # swings back by more than 0.5 % of v0 = 2 rad/s (measured −0.149 rad/s, 7 %)
    assert ringing.min() < -0.01
    sup = _foot_supervisor(inertia=inertia, velocity_bandwidth=200.0)
    with pytest.warns(UserWarning, match="ankle 20 > 0.55"):
        v = _stopped_foot(sup)
    assert sup.damping_applied[0] == pytest.approx(0.55, rel=1e-9)  # measured 2e-16 relative
    assert np.all(v > 0.0), "no sign change"
    assert np.all(np.diff(v) <= 0.0), "monotonic decay"
    assert v[300] < 1e-6  # see the docstring


def test_the_default_leg_keeps_its_configured_damping():
    """The 3-DOF leg's B = (40, 40, 5) is below ¼·ω0·I = 50·(4.805, 1.501, 0.1487) ≈ (240, 75, 7.4)
    (I: the effective inertias of exopin.model.scales, cycle means along the natural gait)."""
    config = _quiet()
    world = build_world(config)
    sup = world.supervisor
    # the docstring's values to four figures: measured ≤ 1.1e-4 relative off
    np.testing.assert_allclose(sup.damping_cap(world.dt), [240.2, 75.04, 7.436], rtol=1e-3)
    sup.reset(world.dt)
    np.testing.assert_array_equal(sup.damping_applied, [40.0, 40.0, 5.0])


# ---------------------------------------------------------------- effort metrics


def test_effort_metrics_closed_form():
    """τ_e = sin, θ̇ = sin over whole cycles: patient work per cycle = T/2 per unit amplitude."""
    T, dt = 1.0, 1e-4
    t = np.arange(int(2 * T / dt)) * dt
    s = np.sin(2 * np.pi * t)[:, None]
    z = np.zeros_like(s)
    log = RunLog(
        controller="x", joint_names=("j",), period=T, t=t, q=z, qd=s, q_d=z, qd_d=z, qdd_d=z,
        q_r=z, qd_r=z, q_h=z, tau=-s, tau_cmd=-s, tau_e=s, tau_d=z, z1=z, z2=z, z3=z,
        effort_limit=np.array([10.0]),
    )  # fmt: skip
    m = effort_metrics(log)
    # ∫sin² over whole cycles sampled evenly: exact for the rectangle rule (measured 0 off);
    # rel 1e-6 for the rounding of 20000 terms
    assert m["patient_work_per_cycle_j"][0] == pytest.approx(0.5, rel=1e-6)
    assert m["robot_work_per_cycle_j"][0] == pytest.approx(-0.5, rel=1e-6)
    assert m["robot_assist_fraction"][0] == 0.0
    # P_r = −sin²: resisting wherever sin² > ε = 0.01, i.e. all but 2 arcsin(0.1)/π of the time.
    expected = 1.0 - 2.0 * np.arcsin(0.1) / np.pi
    # a count of ticks: quantised to 1/20000 = 5e-5, measured 3.1e-5 off; 1e-3 = 20 ticks
    assert m["robot_resist_fraction"][0] == pytest.approx(expected, abs=1e-3)


@pytest.mark.parametrize("name", ["ctc", "imp-ctc"])
def test_in_the_loop_the_tracked_reference_stays_in_the_clinical_range(name):
    """A knee range of motion of 40° (the gait flexes it to about 60°): θ_r < 40° throughout."""
    from exopin.scenario import build_impedance, impedance_table

    config = _quiet(**{"limits.rom_upper_deg": {"knee": 40.0, "default": 180.0},
                       "safety.enabled": False})  # fmt: skip
    world = build_world(config)
    table = None
    if name.startswith("imp-"):
        design = build_impedance(config, world.robot, world.period)
        table = impedance_table(design, world.period, world.dt)
    log = run(world, make_controller(name, world.robot, config, table))
    assert np.degrees(log.q_d[:, 2].max()) > 50.0  # the gait does go past 40° (measured 59.2°)
    assert np.degrees(log.q_r[:, 2].max()) < 40.0  # the limit itself (measured 39.9994°)
    if name == "ctc":  # the hip joints stay far from their limits: untouched, bit for bit
        np.testing.assert_array_equal(log.q_r[:, :2], log.q_d[:, :2])
