"""Tests of the patient models (docs/method/patient.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exopin.errors import ConfigError
from exopin.human.patient import (
    DEFAULT_AMPLITUDE_SCALE,
    DEFAULT_LAG_FRACTION,
    ActivePatient,
    PassivePatient,
    PatientIntent,
    SpasticPatient,
)

PERIOD = 1.1


class Sinusoids:
    """A stand-in for a gait trajectory: θ_j(t) = m_j + A_j sin(ωt + φ_j) + a 2nd harmonic."""

    period = PERIOD

    def __init__(self):
        self.mean = np.array([0.05, 0.2, 0.6])
        self.amp = np.array([0.08, 0.4, 0.5])
        self.phase = np.array([0.3, 0.0, -1.0])
        self.amp2 = np.array([0.01, 0.05, 0.1])

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)[..., None]
        w = 2 * math.pi / self.period
        a1, a2 = w * t + self.phase, 2 * (w * t + self.phase)
        q = self.mean + self.amp * np.sin(a1) + self.amp2 * np.sin(a2)
        qd = w * (self.amp * np.cos(a1) + 2 * self.amp2 * np.cos(a2))
        qdd = -(w**2) * (self.amp * np.sin(a1) + 4 * self.amp2 * np.sin(a2))
        return q, qd, qdd


class ScalarOnly(Sinusoids):
    """The same trajectory, but evaluate accepts only a scalar time (exercises the fallback)."""

    def evaluate(self, t):
        if np.ndim(t) != 0:
            raise TypeError("scalar times only")
        q, qd, qdd = super().evaluate(t)
        return q, qd, qdd


def test_intent_default_lag_and_amplitude():
    base = Sinusoids()
    intent = PatientIntent(base)
    # default rel 1e-6 of pytest.approx: the same product, measured exact
    assert intent.lag_s == pytest.approx(DEFAULT_LAG_FRACTION * PERIOD)
    t = np.linspace(0.0, 3 * PERIOD, 33001)
    q_d = base.evaluate(t)[0]
    q_h = intent.evaluate(t)[0]
    one = t < PERIOD
    # Amplitude (peak to peak) ratio per joint.
    ratio = np.ptp(q_h[one], axis=0) / np.ptp(q_d[one], axis=0)
    # A peak sampled on the 0.1 ms grid is low by at most (ω·dt/2)²/2 ≈ 4e-9 relative; measured
    # 1.2e-16 (the lag is 440 grid steps). Another scale is ≥ 1e-2 away.
    np.testing.assert_allclose(ratio, DEFAULT_AMPLITUDE_SCALE, rtol=1e-6)
    # The cycle mean is kept: means over the same 11000 samples of one period, measured 2e-15
    # apart on means of 0.05 to 0.6 rad; 1e-6 rad is far above rounding and far below a shift
    # of the mean by any scale factor (≥ 1e-3 rad).
    np.testing.assert_allclose(q_h[one].mean(axis=0), q_d[one].mean(axis=0), atol=1e-6)
    # The peak is shifted by the lag (grid step 0.1 ms).
    window = (t > PERIOD) & (t < 2 * PERIOD)
    shift = t[window][np.argmax(q_h[window], axis=0)] - t[window][np.argmax(q_d[window], axis=0)]
    shift = np.mod(shift, PERIOD)
    # each argmax is exact to one grid step (1e-4 s), so the difference to two; measured 2e-16
    np.testing.assert_allclose(shift, intent.lag_s, atol=2e-4)


def test_intent_derivatives_are_consistent():
    intent = PatientIntent(Sinusoids(), amplitude_scale=(1.2, 0.7, 0.5), lag_s=0.05)
    t, h = 0.37, 1e-6
    q_plus, qd_plus, _ = intent.evaluate(t + h)
    q_minus, qd_minus, _ = intent.evaluate(t - h)
    _, qd, qdd = intent.evaluate(t)
    # Central differences at h = 1e-6: truncation h²/6·|θ⃛| ≈ 1e-11, rounding ε|θ|/h ≈ 1e-10;
    # measured ≤ 5.2e-11 rad/s (θ̇ ~ 0.9) and ≤ 3.2e-10 rad/s² (θ̈ ~ 12). The bounds (≈ 1e-7 and
    # ≈ 1e-5 with the rtol terms) still catch a wrong derivative factor, which is O(1).
    np.testing.assert_allclose((q_plus - q_minus) / (2 * h), qd, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose((qd_plus - qd_minus) / (2 * h), qdd, rtol=1e-6, atol=1e-7)


def test_active_patient_torque_closed_form():
    intent = PatientIntent(Sinusoids())
    K_h, B_h = np.array([150.0, 120.0, 80.0]), np.array([5.0, 4.0, 3.0])
    patient = ActivePatient(intent, K_h, B_h)
    rng = np.random.default_rng(0)
    for t in rng.uniform(0, 3, 5):
        q, qd = rng.normal(size=3), rng.normal(size=3)
        q_h, qd_h, _ = intent.evaluate(t)
        expected = K_h * (q_h - q) + B_h * (qd_h - qd)
        # the same two products and a sum: measured identical; 1e-14 ≈ 50 ulp of slack
        np.testing.assert_allclose(patient.torque(t, q, qd), expected, rtol=1e-14)


def test_active_patient_is_silent_on_its_own_intent():
    intent = PatientIntent(Sinusoids())
    patient = ActivePatient(intent)
    for t in (0.0, 0.4, 1.7):
        q_h, qd_h, _ = intent.evaluate(t)
        np.testing.assert_array_equal(patient.torque(t, q_h, qd_h), np.zeros(3))
        # ... and not silent elsewhere.
        assert np.all(np.abs(patient.torque(t, q_h + 0.01, qd_h)) > 0)


@pytest.mark.parametrize("base", [Sinusoids(), ScalarOnly()])
def test_prepared_lookup_matches_direct_evaluation(base):
    patient = ActivePatient(PatientIntent(base))
    grid = np.arange(200) * 1e-3
    patient.prepare(grid)
    rng = np.random.default_rng(1)
    out = np.zeros(3)
    for k in (0, 57, 199):
        q, qd = rng.normal(size=3), rng.normal(size=3)
        direct = patient.torque(grid[k], q, qd)
        # a table of the same θ_h(t) values: measured identical; 1e-12 of torques of order 100
        # N·m allows for the lookup's vectorised evaluation rounding otherwise
        np.testing.assert_allclose(patient.torque_at(k, q, qd), direct, rtol=1e-12, atol=1e-12)
        assert patient.torque_at(k, q, qd, out=out) is out
        np.testing.assert_allclose(out, direct, rtol=1e-12, atol=1e-12)


def test_passive_patient_is_zero():
    patient = PassivePatient(3)
    patient.prepare(np.arange(10) * 1e-3)
    q, qd = np.ones(3), -np.ones(3)
    np.testing.assert_array_equal(patient.torque(0.3, q, qd), np.zeros(3))
    out = np.full(3, 7.0)
    np.testing.assert_array_equal(patient.torque_at(4, q, qd, out=out), np.zeros(3))


def test_spastic_patient_resists_fast_motion_only():
    patient = SpasticPatient(B_s=(2.0, 3.0, 5.0), threshold=1.0)
    np.testing.assert_array_equal(patient.torque(0.0, np.zeros(3), np.full(3, 0.9)), 0.0)
    qd = np.array([1.5, -2.0, 3.0])
    # −B_s (θ̇ − sign(θ̇)·threshold) by hand; default rtol 1e-7, measured exact
    np.testing.assert_allclose(patient.torque(0.0, np.zeros(3), qd), [-1.0, 3.0, -10.0])


def test_patient_inputs_are_checked():
    with pytest.raises(ConfigError):
        ActivePatient(PatientIntent(Sinusoids()), K_h=(150.0, -1.0, 80.0))
    with pytest.raises(ConfigError):
        ActivePatient(PatientIntent(Sinusoids()), B_h=(1.0, 2.0))

    class NoPeriod(Sinusoids):
        period = None

    with pytest.raises(ConfigError, match="period"):
        PatientIntent(NoPeriod())
    with pytest.raises(ConfigError):
        PatientIntent(Sinusoids(), amplitude_scale=0.0)
