"""The patient models by hand on a sine reference θ_d = c + A sin(2πt/T).

T = 2 s, c = (0.1, −0.2, 0.3), A = (0.4, 0.5, 0.6): the cycle mean is c exactly, so the
intent θ_h = c + a(θ_d(t − t_lag) − c) is written in closed form. Tolerances: float rounding,
rel/abs 1e-12 (the cycle mean of 1000 uniform sine samples is c to ~1e-16).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from exopin.human.patient import (
    DEFAULT_AMPLITUDE_SCALE,
    DEFAULT_B_H,
    DEFAULT_K_H,
    DEFAULT_LAG_FRACTION,
    ActivePatient,
    PassivePatient,
    PatientIntent,
    ResistingPatient,
    SpasticPatient,
)

TOL = 1e-12  # float rounding (see the module docstring)
C = np.array([0.1, -0.2, 0.3])
A = np.array([0.4, 0.5, 0.6])
T = 2.0
W = 2 * math.pi / T


class Sine:
    period = T

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)[..., None]
        return C + A * np.sin(W * t), A * W * np.cos(W * t), -A * W * W * np.sin(W * t)


class ScalarOnly(Sine):
    """A trajectory that refuses arrays: the grid is then evaluated point by point."""

    def evaluate(self, t):
        if np.ndim(t):
            raise TypeError("scalars only")
        q, qd, qdd = super().evaluate(t)
        return q[0] if q.ndim > 1 else q, qd[0] if qd.ndim > 1 else qd, qdd


def test_intent_closed_form():
    a, lag = np.array([0.9, 0.5, 2.0]), 0.3
    intent = PatientIntent(Sine(), amplitude_scale=a, lag_s=lag)
    np.testing.assert_allclose(intent.mean, C, rtol=0, atol=TOL)
    t = 0.7
    q, qd, qdd = intent.evaluate(t)
    s, c = math.sin(W * (t - lag)), math.cos(W * (t - lag))
    np.testing.assert_allclose(q, C + a * A * s, rtol=0, atol=TOL)
    np.testing.assert_allclose(qd, a * A * W * c, rtol=0, atol=TOL)
    np.testing.assert_allclose(qdd, -a * A * W * W * s, rtol=0, atol=TOL)


def test_intent_defaults_and_explicit_period():
    intent = PatientIntent(Sine())
    assert intent.lag_s == pytest.approx(DEFAULT_LAG_FRACTION * T, rel=TOL)
    np.testing.assert_array_equal(intent.amplitude_scale, DEFAULT_AMPLITUDE_SCALE)
    assert DEFAULT_LAG_FRACTION == 0.04 and DEFAULT_AMPLITUDE_SCALE == (0.9, 0.9, 0.8)
    # An explicit period of half the sine's: the mean over [0, 1) s is c + 2A/π (half a wave).
    half = PatientIntent(Sine(), period=1.0, lag_s=0.0)
    assert half.period == 1.0 and half.lag_s == 0.0
    np.testing.assert_allclose(half.mean, C + 2 * A / math.pi, rtol=1e-5)  # 1000-point rule


def test_active_patient_torque_by_hand():
    intent = PatientIntent(Sine(), amplitude_scale=1.0, lag_s=0.0)
    patient = ActivePatient(intent, K_h=(100.0, 200.0, 50.0), B_h=(2.0, 0.0, 4.0))
    t = 0.5  # θ_h = c + A (sin π/2 = 1), θ̇_h = 0
    q, qd = C + A - np.array([0.01, -0.02, 0.03]), np.array([0.5, -1.0, 2.0])
    # τ = K(θ_h − θ) + B(θ̇_h − θ̇) = (100·0.01 − 2·0.5, 200·(−0.02), 50·0.03 − 4·2)
    expected = np.array([0.0, -4.0, -6.5])
    np.testing.assert_allclose(patient.torque(t, q, qd), expected, rtol=0, atol=1e-9)
    patient.prepare(np.array([0.0, 0.25, 0.5]))
    np.testing.assert_allclose(patient.torque_at(2, q, qd), expected, rtol=0, atol=1e-9)
    out = np.full(3, 99.0)
    assert patient.torque_at(2, q, qd, out) is out
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-9)


def test_active_patient_defaults():
    patient = ActivePatient(PatientIntent(Sine()))
    np.testing.assert_array_equal(patient.K_h, DEFAULT_K_H)
    np.testing.assert_array_equal(patient.B_h, DEFAULT_B_H)
    assert DEFAULT_K_H == (150.0, 150.0, 80.0) and DEFAULT_B_H == (5.0, 5.0, 3.0)


def test_a_scalar_only_trajectory_is_tabulated_point_by_point():
    intent = PatientIntent(ScalarOnly(), amplitude_scale=1.0, lag_s=0.0)
    patient = ActivePatient(intent, K_h=1.0, B_h=1.0)
    grid = np.array([0.0, 0.5, 1.5])
    patient.prepare(grid)
    zero = np.zeros(3)
    for k, t in enumerate(grid):
        np.testing.assert_allclose(patient.torque_at(k, zero, zero), patient.torque(t, zero, zero))


def test_spastic_patient_by_hand():
    patient = SpasticPatient(B_s=(2.0, 3.0, 5.0), threshold=1.0)
    # |θ̇| − 1 clipped at 0: (0, 1, 2); τ = −B sgn(θ̇)·that = (0, −3, +10).
    got = patient.torque(0.0, np.zeros(3), np.array([0.5, 2.0, -3.0]))
    np.testing.assert_allclose(got, [0.0, -3.0, 10.0], rtol=0, atol=TOL)
    patient.prepare(np.array([0.0]))
    np.testing.assert_allclose(
        patient.torque_at(0, np.zeros(3), np.array([-1.5, 1.0, 0.0])), [1.0, 0.0, 0.0]
    )


def test_resisting_pulse_by_hand():
    base = PassivePatient(2)
    patient = ResistingPatient(base, torque=(10.0, -4.0), start=1.0, duration=0.5, rise=0.2)
    t = np.array([0.9, 1.0, 1.1, 1.2, 1.49, 1.5, 2.0])
    np.testing.assert_allclose(patient.pulse(t), [0, 0, 0.5, 1, 1, 0, 0], rtol=0, atol=TOL)
    step = ResistingPatient(base, torque=(10.0, -4.0), start=1.0, duration=0.5)
    np.testing.assert_array_equal(step.pulse(t), [0, 1, 1, 1, 1, 0, 0])
    zero = np.zeros(2)
    np.testing.assert_allclose(patient.torque(1.1, zero, zero), [5.0, -2.0], rtol=0, atol=TOL)
    patient.prepare(t)
    patient.reset()
    np.testing.assert_allclose(patient.torque_at(2, zero, zero), [5.0, -2.0], rtol=0, atol=TOL)
    np.testing.assert_array_equal(patient.torque_at(0, zero, zero), [0.0, 0.0])


def test_resisting_adds_to_an_active_base():
    intent = PatientIntent(Sine(), amplitude_scale=1.0, lag_s=0.0)
    base = ActivePatient(intent, K_h=1.0, B_h=0.0)
    patient = ResistingPatient(base, torque=(1.0, 2.0, 3.0), start=0.0, duration=1.0)
    q = np.zeros(3)
    # t = 0.5: θ_h = c + A = (0.5, 0.3, 0.9); τ = θ_h − 0 + (1, 2, 3).
    np.testing.assert_allclose(patient.torque(0.5, q, q), [1.5, 2.3, 3.9], rtol=0, atol=1e-12)
    patient.prepare(np.array([0.5]))
    np.testing.assert_allclose(patient.torque_at(0, q, q), [1.5, 2.3, 3.9], rtol=0, atol=1e-12)


def test_passive_patient_is_zero_and_writes_into_out():
    patient = PassivePatient(3)
    assert np.all(patient.torque(0.0, np.ones(3), np.ones(3)) == 0.0)
    out = np.ones(3)
    assert patient.torque_at(0, np.ones(3), np.ones(3), out) is out
    np.testing.assert_array_equal(out, 0.0)
    np.testing.assert_array_equal(patient.torque_at(0, np.ones(3), np.ones(3)), 0.0)


class BadlyVectorised(Sine):
    """Evaluates arrays with a wrong velocity shape (n,): the grid must be evaluated pointwise."""

    def evaluate(self, t):
        q, qd, qdd = super().evaluate(t)
        if np.ndim(t):
            return q, qd.mean(axis=0), qdd
        return q, qd, qdd


def test_a_wrongly_vectorised_trajectory_is_tabulated_point_by_point():
    intent_like = BadlyVectorised()
    patient = ActivePatient(intent_like, K_h=1.0, B_h=1.0)
    grid = np.array([0.0, 0.5, 1.5])
    patient.prepare(grid)
    zero = np.zeros(3)
    for k, t in enumerate(grid):
        np.testing.assert_allclose(patient.torque_at(k, zero, zero), patient.torque(t, zero, zero))


def test_spastic_defaults():
    # B_s = (0, 3, 5) N·m·s/rad, θ̇_th = 1 rad/s: at θ̇ = 2 rad/s → −B_s·(2 − 1) = (0, −3, −5).
    got = SpasticPatient().torque(0.0, np.zeros(3), np.full(3, 2.0))
    np.testing.assert_allclose(got, [0.0, -3.0, -5.0], rtol=0, atol=TOL)


def test_a_passive_patient_defaults_to_the_shipped_legs_three_joints_and_pushes_nothing():
    patient = PassivePatient()
    assert patient.n == 3  # the shipped 3-DOF leg
    np.testing.assert_array_equal(patient.torque(0.0, np.ones(3), np.ones(3)), np.zeros(3))
