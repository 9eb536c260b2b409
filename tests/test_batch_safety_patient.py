"""Batches of the loop's non-controller components: supervisor, patients, actuator, shaping.

For each component (the batch protocol of exopin.control.base.Controller): (a) a stacked batch
of members with different per-run
parameters against each member alone as ``stack([m])``, bit for bit, every tick; (b) the stacked
batch of one against the unstacked member on (n,) arrays, bit for bit; (c) a NaN row leaves the
other rows alone; (d) ``stack`` refuses what is not per run with a ConfigError; (e) the batched
step obeys the component's law on a hand-computed example.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from exopin.control.shaping import MotionLimits, SmoothStart
from exopin.control.supervisor import SafetySupervisor
from exopin.errors import ConfigError
from exopin.human.patient import (
    ActivePatient,
    PassivePatient,
    Patient,
    PatientIntent,
    ResistingPatient,
    SpasticPatient,
)
from exopin.model.actuator import Actuator

DT = 1e-3
NAMES = ("hip_abd", "hip_flex", "knee")
N = 3


def assert_bits(actual, expected, what=""):
    """Bit for bit: equal values and the same sign of every zero (-0.0 is not 0.0 here)."""
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    np.testing.assert_array_equal(actual, expected, err_msg=what)
    np.testing.assert_array_equal(np.signbit(actual), np.signbit(expected), err_msg=what)


# ====================================================================== the safety supervisor

#: What each run of the supervisor's batch does (and the stop it must end with).
SCRIPT = ("interaction", "saturation", "chattering", "range_of_motion", "quiet_fast", "quiet")
K_SUP = 400


def _supervisor(b: int, mode: str, **overrides) -> SafetySupervisor:
    """Member b: its own thresholds (effort limit, interaction limit, ROM, damping, inertia)."""
    effort = np.array([40.0, 50.0, 30.0]) * (1.0 + 0.1 * b)
    options = {
        "tau_e_limit": np.array([25.0, 30.0, 20.0]) + 2.0 * b,
        "tau_e_time": 0.02,  # 20 ticks
        "rom_lower": np.array([-0.8, -0.5, -0.1]) - 0.05 * b,
        "rom_upper": np.array([0.8, 1.6, 1.9]) + 0.05 * b,
        "saturation_time": 0.03,  # 30 ticks
        "saturation_window": 0.08,
        "effort_limit": effort,
        "velocity_limit": None if b == 5 else np.array([3.0, 3.5, 4.0]) + 0.1 * b,
        "stop_mode": mode,
        "ramp_time": 0.05,
        "damping": np.array([10.0 + b, 12.0, 3.0 + 10.0 * b]),  # the knee capped in runs 1, 2, 5
        "chattering_limit": 300.0,
        "chattering_window": 0.04,  # blocks of 4 ticks
        "inertia": None if b == 4 else np.array([4.8, 1.5, 0.15]) * (1.0 + 0.2 * b),
        "velocity_bandwidth": None if b == 3 else 200.0 + 10.0 * b,
    }
    options.update(overrides)
    return SafetySupervisor(NAMES, **options)


def _supervisor_inputs(members, seed=0):
    """(K, B, n) inputs: a quiet random gait-like signal, plus each run's scripted incident."""
    rng = np.random.default_rng(seed)
    B = len(members)
    k = np.arange(K_SUP)[:, None, None]
    q = 0.3 + 0.2 * np.sin(2 * np.pi * k * DT / 1.1) + 0.01 * rng.standard_normal((K_SUP, B, N))
    qd = 0.5 * np.cos(2 * np.pi * k * DT / 1.1) + 0.2 * rng.standard_normal((K_SUP, B, N))
    tau_e = 3.0 * rng.standard_normal((K_SUP, B, N))
    tau_cmd = 8.0 * np.sin(2 * np.pi * k * DT / 1.1 + np.arange(N)) + rng.standard_normal(
        (K_SUP, B, N)
    )
    for b, what in enumerate(SCRIPT[:B]):
        sup = members[b]
        if what == "interaction":  # above τ̄_e on the hip flexion from tick 90 on
            tau_e[90:, b, 1] = -1.5 * sup.tau_e_limit[1]
            tau_e[40:50, b, 2] = 2.0 * sup.tau_e_limit[2]  # 10 ticks: counted, no stop
            qd[300, b, 0] = 9.0  # a velocity report after the stop
        elif what == "saturation":  # at the knee's limit 6 ticks in 10 from tick 60 on
            on = np.arange(60, K_SUP) % 10 < 6
            tau_cmd[60:, b, 2] = np.where(on, 1.0, 0.9) * sup.effort_limit[2]
        elif what == "chattering":  # ±0.9 L every tick from tick 150: never saturated
            tau_cmd[150:, b, 0] = 0.9 * sup.effort_limit[0] * (-1.0) ** np.arange(K_SUP - 150)
        elif what == "range_of_motion":  # the knee past its upper limit at tick 230
            q[230:, b, 2] = sup.rom_upper[2] + 0.01
        elif what == "quiet_fast":  # short bursts that count but never stop, a fast joint
            tau_e[100:115, b, 0] = 3.0 * sup.tau_e_limit[0]
            tau_cmd[120:145, b, 1] = 2.0 * sup.effort_limit[1]
            qd[200:210, b, 2] = 10.0
    return q, qd, tau_e, tau_cmd


def _drive_supervisor(sup, q, qd, tau_e, tau_cmd, row=None):
    """Reset and step over the grid; the outputs (K, ...) and stopped flags per tick."""
    sup.reset(DT)
    outs, stopped = [], []
    for k in range(len(q)):
        args = [x[k] if row is None else x[k, row] for x in (q, qd, tau_e, tau_cmd)]
        if row is not None and sup.batch is not None:
            args = [a[None, :] for a in args]  # a batch of one: (1, n)
        outs.append(np.array(sup.step(k * DT, *args), copy=True))
        stopped.append(np.array(sup.stopped, copy=True))
        # The saturation window's count is that of its ring, for the stopped runs too (zero).
        np.testing.assert_array_equal(sup._count_sat, sup._sat_ring.sum(axis=0))
    return np.array(outs), np.array(stopped)


@pytest.mark.parametrize("mode", ["damping", "ramp"])
def test_supervisor_rows_stop_for_their_own_reasons_bit_for_bit_as_alone(mode):
    members = [_supervisor(b, mode) for b in range(len(SCRIPT))]
    q, qd, tau_e, tau_cmd = _supervisor_inputs(members)
    stacked = SafetySupervisor.stack(members)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the damping cap of some members
        out, stopped = _drive_supervisor(stacked, q, qd, tau_e, tau_cmd)
    assert stacked.batch == len(SCRIPT) and out.shape == (K_SUP, len(SCRIPT), N)
    kinds = [next((e.kind for e in events if e.stop), None) for events in stacked.events]
    assert kinds == ["interaction", "saturation", "chattering", "range_of_motion", None, None]
    ticks = [int(np.argmax(stopped[:, b])) for b in range(4)]
    # interaction: the 20th tick above from 90; saturation: the 30th saturated tick, the 6th of
    # the 5th burst (60 + 40 + 5); chattering: Σ|Δτ| > 300·L·0.04 s = 12 L at the end of a
    # block of 4 ticks (the blocks end at k ≡ 3 mod 4): 1.8 L per tick from tick 150, ~2.6 L by
    # tick 151, ~9.8 L by 155, ~17 L by 159; range of motion: at once.
    assert ticks == [109, 105, 159, 230]
    assert not stopped[:, 4:].any()
    fast = [(e.kind, e.joint, e.stop, e.time) for e in stacked.events[4]]
    assert fast == [("velocity_limit", "knee", False, 0.2)]  # reported once, no stop
    assert stacked.events[0][-1].kind == "velocity_limit"  # reported after the stop too
    for b, member in enumerate(members):
        alone = SafetySupervisor.stack([member])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            out1, stopped1 = _drive_supervisor(alone, q, qd, tau_e, tau_cmd, row=b)
            out0, stopped0 = _drive_supervisor(member, q, qd, tau_e, tau_cmd, row=b)
        # (a) the batch's row b is the member alone as a batch of one, every tick and event
        assert_bits(out[:, b], out1[:, 0], f"run {b}")
        np.testing.assert_array_equal(stopped[:, b], stopped1[:, 0])
        assert stacked.event_dicts()[b] == alone.event_dicts()[0]
        np.testing.assert_array_equal(stacked.stop_time[b], alone.stop_time[0])
        np.testing.assert_array_equal(stacked.damping_applied[b], alone.damping_applied[0])
        # (b) ... and the unstacked member on (n,) arrays, with today's scalars and flat lists
        assert_bits(out[:, b], out0, f"run {b} unstacked")
        assert isinstance(member.stopped, bool) and member.stopped == bool(stopped[-1, b])
        assert member.event_dicts() == stacked.event_dicts()[b]
        assert all(not isinstance(e, list) for e in member.events)
        np.testing.assert_array_equal(member.stop_time, stacked.stop_time[b])
        np.testing.assert_array_equal(member.damping_applied, stacked.damping_applied[b])
    # The running rows get the controller's torque itself, untouched.
    np.testing.assert_array_equal(out[:, 4:], tau_cmd[:, 4:])
    np.testing.assert_array_equal(out[:109, 0], tau_cmd[:109, 0])


def test_supervisor_stop_torque_by_hand_on_one_row():
    """Row 1 of 3 pushed above τ̄_e: stops after t_e; ramp: τ_stop·(1 − (t − t_s)/t_ramp)."""
    members = [
        _supervisor(b, "ramp", velocity_limit=None, chattering_limit=np.inf) for b in range(3)
    ]
    sup = SafetySupervisor.stack(members)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        sup.reset(DT)
    zero = np.zeros((3, N))
    limit = sup.tau_e_limit[1, 0]  # 27 N·m for run 1
    tau_cmd = np.tile([1.0, -2.0, 3.0], (3, 1))
    for k in range(100):
        tau_e = zero.copy()
        tau_e[1, 0] = limit + 1.0 if k >= 10 else limit  # equal to the limit: not above
        out = sup.step(k * DT, zero, zero, tau_e, tau_cmd)
        t = k * DT
        if k < 29:  # 20 ticks above (10 … 29): the stop at tick 29
            assert out is tau_cmd and not sup.stopped.any()
            continue
        np.testing.assert_array_equal(sup.stopped, [False, True, False])
        assert sup.stop_time[1] == pytest.approx(0.029, abs=1e-15)
        fraction = max(1.0 - (t - 29 * DT) / 0.05, 0.0)
        np.testing.assert_array_equal(out[1], np.array([1.0, -2.0, 3.0]) * fraction)
        np.testing.assert_array_equal(out[[0, 2]], tau_cmd[[0, 2]])
    assert out[1].tolist() == [0.0, 0.0, 0.0]  # the ramp is over after 50 ms
    (event,) = sup.events[1]
    assert (event.kind, event.joint, event.value) == ("interaction", "hip_abd", limit + 1.0)
    assert event.time == pytest.approx(0.029, abs=1e-15) and event.stop
    assert sup.events[0] == [] and sup.events[2] == []
    # The damping mode: −B_s θ̂̇ on the stopped row only.
    members = [_supervisor(b, "damping", inertia=None) for b in range(3)]
    sup = SafetySupervisor.stack(members)
    sup.reset(DT)
    qd = np.array([[0.1, 0.2, 0.3], [0.4, -0.5, 0.6], [0.7, 0.8, -0.9]])
    q = np.zeros((3, N))
    q[2, 1] = sup.rom_lower[2, 1] - 1e-3  # run 2 out of its range of motion: stops at once
    out = sup.step(0.0, q, qd, zero, tau_cmd)
    np.testing.assert_array_equal(out[2], -qd[2] * sup.damping[2])
    np.testing.assert_array_equal(out[:2], tau_cmd[:2])
    assert sup.events[2][0].kind == "range_of_motion" and sup.events[2][0].joint == "hip_flex"


def test_supervisor_nan_row_leaves_the_others_alone():
    members = [_supervisor(b, "damping") for b in range(len(SCRIPT))]
    q, qd, tau_e, tau_cmd = _supervisor_inputs(members, seed=3)
    clean = SafetySupervisor.stack(members)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        ref, ref_stopped = _drive_supervisor(clean, q, qd, tau_e, tau_cmd)
    for x in (q, qd, tau_e, tau_cmd):
        x[80:, 1] = np.nan  # run 1 diverges before its saturation stop (tick 105)...
    tau_cmd[250:, 4, 1] = np.inf  # ... and run 4's controller returns inf: a saturation stop
    dirty = SafetySupervisor.stack(members)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        warnings.simplefilter("error", RuntimeWarning)  # nor a numpy warning from that row
        out, stopped = _drive_supervisor(dirty, q, qd, tau_e, tau_cmd)
    others = [0, 2, 3, 5]
    np.testing.assert_array_equal(out[:, others], ref[:, others])
    np.testing.assert_array_equal(stopped[:, others], ref_stopped[:, others])
    for b in others:
        assert dirty.event_dicts()[b] == clean.event_dicts()[b]
    assert ref_stopped[-1, 1] and not stopped[:, 1].any() and np.isnan(out[80:, 1]).all()
    assert not ref_stopped[:, 4].any() and int(np.argmax(stopped[:, 4])) == 279
    assert dirty.events[4][-1].kind == "saturation" and dirty.events[4][-1].value == np.inf


@pytest.mark.parametrize(
    "option, value",
    [
        ("tau_e_time", 0.03),
        ("saturation_time", 0.04),
        ("saturation_window", 0.09),
        ("chattering_limit", 200.0),
        ("chattering_window", 0.05),
        ("stop_mode", "ramp"),
        ("ramp_time", 0.1),
    ],
)
def test_supervisor_stack_refuses_shared_options_that_differ(option, value):
    members = [_supervisor(0, "damping"), _supervisor(1, "damping", **{option: value})]
    with pytest.raises(ConfigError, match=option.replace("tau_e_time", "interaction_time")):
        SafetySupervisor.stack(members)
    other = SafetySupervisor(
        ("a", "b", "c"), tau_e_limit=10.0, tau_e_time=0.02, rom_lower=-1.0, rom_upper=1.0,
        saturation_time=0.03, saturation_window=0.08, effort_limit=10.0, chattering_window=0.04,
        ramp_time=0.05,
    )  # fmt: skip
    with pytest.raises(ConfigError, match="joint names"):
        SafetySupervisor.stack([_supervisor(0, "damping"), other])
    with pytest.raises(ConfigError):
        SafetySupervisor.stack([])


def test_supervisor_batch_keeps_the_per_run_parameters_and_warns_per_run():
    members = [_supervisor(b, "damping") for b in range(len(SCRIPT))]
    stacked = SafetySupervisor.stack(members)
    assert stacked.tau_e_limit.shape == (6, N) and stacked.damping.shape == (6, N)
    np.testing.assert_array_equal(stacked.velocity_limit[5], np.inf)  # none: never reported
    np.testing.assert_array_equal(stacked.inertia[4], np.inf)  # none: no cap
    assert isinstance(stacked.stopped, np.ndarray) and stacked.stopped.shape == (6,)
    assert np.isnan(stacked.stop_time).all() and stacked.events == [[] for _ in range(6)]
    capped = r"run 1: knee 13 > 9.45, run 2: knee 23 > 11.5, run 5: knee 53 > 18.8 N"
    with pytest.warns(UserWarning, match=capped):
        stacked.reset(DT)
    assert stacked.damping_applied[1, 2] == pytest.approx(0.25 * 210.0 * 0.18, rel=1e-12)
    assert stacked.damping_applied[3, 2] == 33.0  # its cap ¼·(1/dt)·I = 60 is above it
    for b, member in enumerate(members):
        np.testing.assert_array_equal(stacked.damping_cap(DT)[b], member.damping_cap(DT))
    # The members are not modified by the stack nor by its run.
    assert members[0].batch is None and members[0].tau_e_limit.shape == (N,)


# ====================================================================== the patients


class Sine:
    """θ_d = c + A sin(ωt + φ), a stand-in for a gait trajectory (one per run)."""

    def __init__(self, phase: float, period: float = 1.1):
        self.period = period
        self.phase = phase

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)[..., None]
        w = 2 * math.pi / self.period
        a = np.array([0.1, 0.4, 0.6])
        c = np.array([0.0, 0.2, 0.5])
        x = w * t + self.phase + np.arange(3)
        return c + a * np.sin(x), a * w * np.cos(x), -a * w * w * np.sin(x)


def _active(b: int) -> ActivePatient:
    intent = PatientIntent(Sine(0.3 * b), amplitude_scale=0.7 + 0.05 * b, lag_s=0.01 * b)
    return ActivePatient(intent, K_h=np.array([150.0, 120.0, 80.0]) + 10 * b, B_h=2.0 + b)


def _resisting(b: int, base: Patient | None = None) -> ResistingPatient:
    base = _active(b) if base is None else base
    torque = np.array([0.0, 10.0 * b, -30.0 - b])
    return ResistingPatient(base, torque, start=0.02 + 0.01 * b, duration=0.05, rise=0.004 * b)


def _patients(kind: str, B: int = 5) -> list[Patient]:
    if kind == "active":
        return [_active(b) for b in range(B)]
    if kind == "passive":
        return [PassivePatient(N) for _ in range(B)]
    if kind == "spastic":
        return [SpasticPatient(B_s=(1.0 + b, 0.0, 5.0), threshold=0.2 * b) for b in range(B)]
    if kind == "resisting":
        return [_resisting(b) for b in range(B)]
    if kind == "resisting-spastic":
        return [_resisting(b, SpasticPatient(B_s=2.0 + b, threshold=0.5)) for b in range(B)]
    raise AssertionError(kind)


GRID = np.arange(120) * DT


def _states(B: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    return rng.normal(0.3, 0.3, (len(GRID), B, N)), rng.normal(0.0, 1.5, (len(GRID), B, N))


def _drive_patient(patient, q, qd, row=None):
    patient.reset()
    patient.prepare(GRID)
    out = np.zeros((N,) if patient.batch is None else (patient.batch if row is None else 1, N))
    taus = []
    for k in range(len(GRID)):
        qk, qdk = (q[k], qd[k]) if row is None else (q[k, row], qd[k, row])
        if row is not None and patient.batch is not None:
            qk, qdk = qk[None, :], qdk[None, :]
        assert patient.torque_at(k, qk, qdk, out) is out
        taus.append(out.copy())
        np.testing.assert_array_equal(patient.torque_at(k, qk, qdk), out)  # without out=
    return np.array(taus)


@pytest.mark.parametrize("kind", ["active", "passive", "spastic", "resisting", "resisting-spastic"])
def test_patient_rows_are_bit_identical_to_each_member_alone(kind):
    members = _patients(kind)
    q, qd = _states(len(members))
    stacked = type(members[0]).stack(members)
    assert stacked.batch == 5
    taus = _drive_patient(stacked, q, qd)
    assert taus.shape == (len(GRID), 5, N)
    if kind != "passive":
        assert np.all(np.abs(np.diff(taus, axis=1)).max(axis=(0, 2)) > 0)  # the rows differ
    for b, member in enumerate(members):
        alone = type(member).stack([member])
        assert_bits(taus[:, b], _drive_patient(alone, q, qd, row=b)[:, 0], f"run {b}")
        assert_bits(taus[:, b], _drive_patient(member, q, qd, row=b), f"run {b} unstacked")
        for k in (0, 33, 77):  # the direct evaluation, too
            direct = stacked.torque(GRID[k], q[k], qd[k])[b]
            assert_bits(direct, member.torque(GRID[k], q[k, b], qd[k, b]))
    if kind == "resisting-spastic":  # signed zeros below the threshold: bits, not just values
        assert np.signbit(taus[taus == 0.0]).any() and not np.signbit(taus[taus == 0.0]).all()


@pytest.mark.parametrize("kind", ["active", "passive", "spastic", "resisting", "resisting-spastic"])
def test_a_batch_of_prepared_patients_is_prepared(kind):
    """Members prepared on one grid: the batch uses their tables, no prepare() needed."""
    members = _patients(kind)
    for m in members:
        m.prepare(GRID)
    adopted = type(members[0]).stack(members)
    fresh = type(members[0]).stack(_patients(kind))
    fresh.prepare(GRID)
    q, qd = _states(5, seed=12)
    for k in range(len(GRID)):
        assert_bits(adopted.torque_at(k, q[k], qd[k]), fresh.torque_at(k, q[k], qd[k]))
    members[1].prepare(GRID[:50])  # another grid: the batch is left unprepared
    if kind in ("active", "resisting"):
        with pytest.raises(IndexError):
            type(members[0]).stack(members).torque_at(0, q[0], qd[0])


def test_resisting_batch_pulses_per_run_by_hand():
    """Run b's pulse acts on [t_0,b, t_0,b + T_r) only: τ_e − τ_e,base = r_b(t) τ_r,b."""
    members = _patients("resisting")
    stacked = ResistingPatient.stack(members)
    base = ActivePatient.stack([m.base for m in members])
    q, qd = _states(5, seed=4)
    taus = _drive_patient(stacked, q, qd)
    base_taus = _drive_patient(base, q, qd)
    for b, m in enumerate(members):
        for k, t in enumerate(GRID):
            r = 0.0
            if m.start <= t < m.start + m.duration:
                r = 1.0 if m.rise == 0.0 else min((t - m.start) / m.rise, 1.0)
            expected = base_taus[k, b] + r * m.torque_r if r else base_taus[k, b]
            np.testing.assert_allclose(taus[k, b], expected, rtol=1e-14, atol=1e-14)
    assert stacked.torque_r.shape == (5, N) and stacked.start.shape == (5, 1)


def test_active_batch_torque_by_hand():
    """Row 2: τ_e = K_h(θ_h − θ) + B_h(θ̇_h − θ̇), θ_h = c + a(θ_d(t − t_lag) − c)."""
    members = _patients("active")
    stacked = ActivePatient.stack(members)
    stacked.prepare(GRID)
    q, qd = np.full((5, N), 0.2), np.full((5, N), -0.3)
    k = 50
    tau = stacked.torque_at(k, q, qd)
    m = members[2]
    q_d, qd_d, _ = Sine(0.6).evaluate(GRID[k] - 0.02)
    a, c = 0.8, m.intent.mean
    q_h, qd_h = c + a * (q_d - c), a * qd_d
    np.testing.assert_allclose(
        tau[2], m.K_h * (q_h - 0.2) + m.B_h * (qd_h + 0.3), rtol=1e-12, atol=1e-12
    )
    assert stacked._qh.shape == (len(GRID), 5, N)


def test_spastic_batch_by_hand():
    stacked = SpasticPatient.stack(_patients("spastic"))
    stacked.prepare(GRID)
    qd = np.tile([1.5, -2.0, 0.1], (5, 1))
    tau = stacked.torque_at(0, np.zeros((5, N)), qd)
    # row 1: B_s = (2, 0, 5), θ̇_th = 0.2: −B_s sgn(θ̇)(|θ̇| − 0.2)⁺
    np.testing.assert_allclose(tau[1], [-2.0 * 1.3, 0.0, 0.0], rtol=1e-15)


@pytest.mark.parametrize("kind", ["active", "spastic", "resisting", "resisting-spastic"])
def test_patient_nan_row_leaves_the_others_alone(kind):
    members = _patients(kind)
    q, qd = _states(5, seed=2)
    ref = _drive_patient(type(members[0]).stack(members), q, qd)
    q[60:, 3], qd[30:, 3] = np.nan, np.inf
    with warnings.catch_warnings():
        # 0·inf in that row (a zero B_s against an infinite θ̇) may warn, as the member alone
        # would; it must not raise nor reach the other rows.
        warnings.simplefilter("ignore", RuntimeWarning)
        out = _drive_patient(type(members[0]).stack(members), q, qd)
    np.testing.assert_array_equal(np.delete(out, 3, axis=1), np.delete(ref, 3, axis=1))
    assert not np.isfinite(out[60:, 3]).any()


def test_patient_stack_refuses_mixed_models():
    with pytest.raises(ConfigError, match="patient model"):
        ActivePatient.stack([_active(0), PassivePatient(N)])
    with pytest.raises(ConfigError, match="joint counts"):
        PassivePatient.stack([PassivePatient(3), PassivePatient(2)])
    with pytest.raises(ConfigError, match="patient model"):  # the bases differ
        ResistingPatient.stack([_resisting(0), _resisting(1, PassivePatient(N))])
    with pytest.raises(ConfigError, match="at least one"):
        SpasticPatient.stack([])

    class Custom(Patient):  # a Patient without stack()
        n = 3

        def torque(self, t, q, qd):
            return np.zeros(3)

    with pytest.raises(ConfigError, match="cannot run in a batch"):
        Custom.stack([Custom()])


# ====================================================================== the actuator

BANDWIDTHS = (0.0, 5.0, 20.0, 80.0, 0.0)


def _drive_actuator(act, u, row=None):
    act.reset()
    outs, ys = [], []
    for k in range(len(u)):
        uk = u[k] if row is None else u[k, row]
        if row is not None and act.batch is not None:
            uk = uk[None, :]
        outs.append(act.step(uk).copy())
        ys.append(act.y.copy())
    return np.array(outs), np.array(ys)


@pytest.mark.parametrize("delay", [0, 3])
def test_actuator_rows_are_bit_identical_to_each_member_alone(delay):
    members = [Actuator(N, DT, delay_ticks=delay, bandwidth_hz=f) for f in BANDWIDTHS]
    u = np.random.default_rng(5).normal(0.0, 20.0, (150, 5, N))
    stacked = Actuator.stack(members)
    out, y = _drive_actuator(stacked, u)
    assert not stacked.identity and stacked.bandwidth_hz.shape == (5, 1)
    for b, member in enumerate(members):
        out1, y1 = _drive_actuator(Actuator.stack([member]), u, row=b)
        out0, y0 = _drive_actuator(member, u, row=b)
        np.testing.assert_array_equal(out[:, b], out1[:, 0])
        np.testing.assert_array_equal(y[:, b], y1[:, 0])
        np.testing.assert_array_equal(out[:, b], out0)
        np.testing.assert_array_equal(y[:, b], y0)
    # The law by hand: no lag = the command d ticks late; a lag's first tick from y = 0.
    np.testing.assert_array_equal(out[delay:, 0], u[: len(u) - delay, 0])
    np.testing.assert_array_equal(out[:delay], 0.0)
    wdt = 2 * math.pi * 20.0 * DT
    first = u[0, 2] * (1.0 - (1.0 - math.exp(-wdt)) / wdt)
    np.testing.assert_allclose(out[delay, 2], first, rtol=1e-14)
    np.testing.assert_allclose(y[delay, 2], u[0, 2] * (1.0 - math.exp(-wdt)), rtol=1e-14)


def test_actuator_identity_nan_row_and_refusals():
    assert Actuator.stack([Actuator(N, DT), Actuator(N, DT)]).identity
    assert not Actuator.stack([Actuator(N, DT), Actuator(N, DT, bandwidth_hz=5.0)]).identity
    members = [Actuator(N, DT, delay_ticks=2, bandwidth_hz=f) for f in BANDWIDTHS]
    u = np.random.default_rng(6).normal(0.0, 20.0, (60, 5, N))
    ref, _ = _drive_actuator(Actuator.stack(members), u)
    u[20:, 2] = np.nan
    u[30:, 4] = np.inf  # a run without a lag: inf goes through
    out, _ = _drive_actuator(Actuator.stack(members), u)
    np.testing.assert_array_equal(out[:, [0, 1, 3]], ref[:, [0, 1, 3]])
    assert np.isnan(out[22:, 2]).all() and np.isinf(out[32:, 4]).all()
    for other, what in (
        (Actuator(N, DT, delay_ticks=1), "delay_ticks"),
        (Actuator(N, 2 * DT, delay_ticks=2), "control period"),
        (Actuator(2, DT, delay_ticks=2), "joint count"),
    ):
        with pytest.raises(ConfigError, match=what):
            Actuator.stack([members[0], other])


# ====================================================================== motion limits


def _limits(b: int) -> MotionLimits:
    lower = np.radians([-20.0, -10.0, 0.0]) - 0.02 * b
    upper = np.radians([20.0, 90.0, 60.0]) + 0.03 * b
    return MotionLimits(lower, upper, np.radians(4.0 + b), velocity=None if b else [5.0] * 3)


def _reference(K: int, B: int, seed: int = 7):
    """A reference swinging through both bands of every joint, (K, B, n) (θ, θ̇, θ̈)."""
    rng = np.random.default_rng(seed)
    t = np.arange(K)[:, None, None] * 0.01
    mid, amp = np.radians([0.0, 40.0, 30.0]), np.radians([25.0, 55.0, 35.0])
    amp = amp * np.linspace(0.6, 1.1, B)[:, None]  # run 0 never reaches a band, the last often
    phase = rng.uniform(0, 2 * np.pi, (B, N))
    q = mid + amp * np.sin(2 * t + phase)
    return q, 2 * amp * np.cos(2 * t + phase), -4 * amp * np.sin(2 * t + phase)


def test_motion_limits_batch_grids_and_ticks_bit_identical_to_each_member():
    members = [_limits(b) for b in range(6)]  # 18 entries a tick: numpy's test
    stacked = MotionLimits.stack(members)
    assert stacked.lower.shape == (6, N) and stacked.band.shape == (6, 1)
    assert stacked.velocity.shape == (6, N) and np.isinf(stacked.velocity[1:]).all()
    q, qd, qdd = _reference(400, 6)
    grid = [x.copy() for x in (q, qd, qdd)]
    assert stacked.active(grid[0]) and stacked.apply(*grid)  # (K, B, n)
    assert not np.array_equal(grid[0], q)
    for b, member in enumerate(members):
        alone = [x[:, b].copy() for x in (q, qd, qdd)]  # (K, n)
        member.apply(*alone)
        for x, y in zip(grid, alone, strict=True):
            np.testing.assert_array_equal(x[:, b], y)
        one = [x[:, b : b + 1].copy() for x in (q, qd, qdd)]  # (K, 1, n) for stack([m])
        MotionLimits.stack([member]).apply(*one)
        for x, y in zip(grid, one, strict=True):
            np.testing.assert_array_equal(x[:, b], y[:, 0])
    # Tick by tick on (B, n), as an impedance controller's reference filter.
    seen = set()
    for k in range(0, 400, 7):
        tick = [x[k].copy() for x in (q, qd, qdd)]
        changed = stacked.apply(*tick)
        assert changed == stacked.active(q[k])
        for x, y in zip(tick, grid, strict=True):
            np.testing.assert_array_equal(x, y[k])
        rows = [members[b].active(q[k, b]) for b in range(6)]
        assert changed == any(rows)
        seen.add(tuple(rows))
    assert any(r[-1] and not r[0] for r in seen)  # a batch active by another row than 0
    # An unstacked instance clips (B, n) runs with its one set of limits, as each row alone.
    shared = [x[5].copy() for x in (q, qd, qdd)]
    members[0].apply(*shared)
    for b in range(6):
        row = [x[5, b].copy() for x in (q, qd, qdd)]
        members[0].apply(*row)
        for x, y in zip(shared, row, strict=True):
            np.testing.assert_array_equal(x[b], y)


def test_motion_limits_batch_law_by_hand_nan_row_and_refusals():
    members = [_limits(b) for b in range(3)]
    stacked = MotionLimits.stack(members)
    w = np.radians(5.0)  # run 1's band
    hi = members[1].upper[2]
    q = np.tile(np.radians([0.0, 40.0, 30.0]), (3, 1))
    q[1, 2] = hi - 0.5 * w  # halfway into run 1's knee band (inside runs 0 and 2's ranges)
    qd, qdd = np.full((3, N), 0.5), np.full((3, N), 2.0)
    before = [x.copy() for x in (q, qd, qdd)]
    assert stacked.apply(q, qd, qdd)
    u = (before[0][1, 2] - (hi - w)) / w  # 0.5 but for rounding
    assert u == pytest.approx(0.5, rel=1e-12)
    np.testing.assert_allclose(q[1, 2], hi - w + w * math.tanh(u), rtol=1e-15)
    c1 = 1.0 - math.tanh(u) ** 2
    np.testing.assert_allclose(qd[1, 2], c1 * 0.5, rtol=1e-15)
    np.testing.assert_allclose(qdd[1, 2], c1 * 2.0 - 2 * c1 * math.tanh(u) / w * 0.25, rtol=1e-14)
    changed = np.zeros((3, N), dtype=bool)
    changed[1, 2] = True
    for x, y in zip((q, qd, qdd), before, strict=True):
        np.testing.assert_array_equal(x[~changed], y[~changed])  # the rest bit for bit
    # A NaN row: the others clip as before, no warning.
    q, qd, qdd = _reference(100, 3, seed=8)
    ref = [x.copy() for x in (q, qd, qdd)]
    stacked.apply(*ref)
    q[:, 1] = np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        stacked.apply(q, qd, qdd)
    for x, y in zip((q, qd, qdd), ref, strict=True):
        np.testing.assert_array_equal(x[:, [0, 2]], y[:, [0, 2]])
    # A NaN joint hides no other joint's band, alone or in a batch of one.
    for limits in (members[1], MotionLimits.stack([members[1]])):
        q = np.array([np.nan, 0.5, hi - 0.5 * w]).reshape(limits.lower.shape)
        qd, qdd = np.full_like(q, 0.5), np.full_like(q, 2.0)
        assert limits.active(q) and limits.apply(q, qd, qdd)
        assert q.flat[2] == pytest.approx(hi - w + w * math.tanh(0.5), rel=1e-12)
    with pytest.raises(ConfigError, match="joint count"):
        MotionLimits.stack([members[0], MotionLimits([0.0], [1.0], 0.1)])


# ====================================================================== smooth start

DURATIONS = (0.05, 0.1, 0.02, 0.1, 0.07)


def _blend_inputs(B: int, K: int = 150, seed: int = 9):
    rng = np.random.default_rng(seed)
    grids = [rng.normal(size=(K, B, N)) for _ in range(3)]
    return rng.normal(0.0, 0.1, (B, N)), rng.normal(0.0, 0.1, (B, N)), grids


def test_smooth_start_batch_bit_identical_to_each_member_alone():
    members = [SmoothStart(T) for T in DURATIONS]
    stacked = SmoothStart.stack(members)
    assert stacked.batch == 5 and stacked.duration.shape == (5, 1)
    t = np.arange(150) * DT
    q_m, q_d0, grids = _blend_inputs(5)
    stacked.prepare(t, q_m, q_d0)
    assert stacked.ticks == 100
    whole = [g.copy() for g in grids]
    stacked.apply_grid(*whole)
    ticks = [g.copy() for g in grids]
    for k in range(150):
        stacked.apply(k, *(g[k] for g in ticks))
    for x, y in zip(whole, ticks, strict=True):
        np.testing.assert_array_equal(x, y)
    for b, member in enumerate(members):
        member.prepare(t, q_m[b], q_d0[b])
        alone = [g[:, b].copy() for g in grids]
        member.apply_grid(*alone)
        for x, y in zip(whole, alone, strict=True):
            np.testing.assert_array_equal(x[:, b], y)
        by_tick = [g[:, b].copy() for g in grids]
        for k in range(150):
            member.apply(k, *(g[k] for g in by_tick))
        for x, y in zip(whole, by_tick, strict=True):
            np.testing.assert_array_equal(x[:, b], y)
        one = SmoothStart.stack([member])
        one.prepare(t, q_m[b : b + 1], q_d0[b : b + 1])
        single = [g[:, b : b + 1].copy() for g in grids]
        one.apply_grid(*single)
        for x, y in zip(whole, single, strict=True):
            np.testing.assert_array_equal(x[:, b], y[:, 0])
    # The law by hand: θ_ref(0) = θ_d(0) + δ (b(0) = 1); from T_b on, θ_d untouched.
    np.testing.assert_array_equal(whole[0][0], grids[0][0] + (q_m - q_d0))
    for b, T in enumerate(DURATIONS):
        kb = int(round(T / DT))
        for x, y in zip(whole, grids, strict=True):
            np.testing.assert_array_equal(x[kb:, b], y[kb:, b])
            assert np.all(x[kb - 1, b] != y[kb - 1, b])


def test_smooth_start_one_duration_for_a_batch_nan_row_and_refusal():
    """An unstacked blend prepared with (B, n) postures: each row as that run alone."""
    blend = SmoothStart(0.05)
    t = np.arange(80) * DT
    q_m, q_d0, grids = _blend_inputs(4, K=80)
    q_m[2] = np.nan
    blend.prepare(t, q_m, q_d0)
    out = [g.copy() for g in grids]
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        blend.apply_grid(*out)
    for b in (0, 1, 3):
        alone = SmoothStart(0.05)
        alone.prepare(t, q_m[b], q_d0[b])
        row = [g[:, b].copy() for g in grids]
        alone.apply_grid(*row)
        for x, y in zip(out, row, strict=True):
            np.testing.assert_array_equal(x[:, b], y)
    assert np.isnan(out[0][:50, 2]).all() and not np.isnan(out[0][50:, 2]).any()
    # Each run its own T_b: a NaN posture spoils its own blend only, not the ticks after it.
    stacked = SmoothStart.stack([SmoothStart(T) for T in (0.05, 0.07, 0.02, 0.01)])
    stacked.prepare(t, q_m, q_d0)
    out = [g.copy() for g in grids]
    stacked.apply_grid(*out)
    assert np.isnan(out[0][:20, 2]).all()
    for x, y in zip(out, grids, strict=True):
        assert_bits(x[20:, 2], y[20:, 2])
        assert_bits(x[10:, 3], y[10:, 3])
    with pytest.raises(ConfigError):
        SmoothStart.stack([SmoothStart(0.1), MotionLimits([0.0], [1.0], 0.1)])


def test_supervisor_chattering_sums_of_one_joint_runs_bit_identical():
    """One joint: a block's Σ|Δτ| must be summed in the same order for a batch and a run alone.

    (A numpy reduction over the block sums pairwise when the block is the only axis left, i.e.
    for one run of one joint, and in tick order otherwise; the event values would then differ
    in the last bits between a run alone and its row of a batch.)
    """
    rng = np.random.default_rng(11)
    options = {"tau_e_limit": np.inf, "tau_e_time": 0.1, "rom_lower": -np.inf}
    options.update(rom_upper=np.inf, saturation_time=np.inf, stop_mode="ramp", ramp_time=0.0)
    members = [
        SafetySupervisor(("j",), effort_limit=10.0 + b, chattering_limit=100.0, **options)
        for b in range(5)
    ]
    K = 600
    tau = rng.uniform(-1.0, 1.0, (K, 5, 1)) * np.linspace(0.5, 12.0, K)[:, None, None]
    zero = np.zeros((K, 5, 1))
    stacked = SafetySupervisor.stack(members)
    out, stopped = _drive_supervisor(stacked, zero, zero, zero, tau)
    assert stopped[-1].all() and len({float(e[0].time) for e in stacked.events}) > 1
    for b, member in enumerate(members):
        out0, _ = _drive_supervisor(member, zero, zero, zero, tau, row=b)
        np.testing.assert_array_equal(out[:, b], out0)
        assert member.event_dicts() == stacked.event_dicts()[b]
