"""ASTSM term by term: the torque against CRBA + bias forces, v and α by hand (Shtessel 2012).

Dyadic numbers so that s = ė + Λe is exact: Λ = (4, 16, 16), e = (1/32, 1/64, −1/32),
ė = (0.125, −0.375, 0.5) → s = (0.25, −0.125, 0): one joint of each sign and one exact zero.
α(0) = (2, 3, 5), α_m = (1, 3, 1) (joint 1 starts *at* its floor), ε = (0.5, 1, 2), λ = 1,
ω1 = 20, γ1 = 2 (rate ω1 √(γ1/2) = 20 /s), μ = 0.2 rad/s, η = 5 /s, dt = 0.01 s.
Tolerances: RNEA vs CRBA agree to ~1e-12 relative; 1e-9 leaves a margin of 1000; the
hand-computed v and α are exact to rounding (rel 1e-12).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from exopin.control.astsm import ASTSM, ASTSMGains
from exopin.control.base import Measurement
from exopin.errors import ConfigError

RTOL = 1e-9  # RNEA vs CRBA, see the module docstring
REL = 1e-12  # rounding only
DT = 0.01
LAM = np.array([4.0, 16.0, 16.0])
E = np.array([1 / 32, 1 / 64, -1 / 32])
ED = np.array([0.125, -0.375, 0.5])
S = np.array([0.25, -0.125, 0.0])


def _gains(**kw):
    base = {
        "Lambda": tuple(LAM),
        "alpha0": (2.0, 3.0, 5.0),
        "alpha_min": (1.0, 3.0, 1.0),
        "epsilon": (0.5, 1.0, 2.0),
        "lam": 1.0,
        "omega1": 20.0,
        "gamma1": 2.0,
        "mu": 0.2,
        "eta": 5.0,
    }
    base.update(kw)
    return ASTSMGains(**base)


def _measurement():
    m = Measurement(3)
    m.q_ref[:] = [0.25, -0.5, 0.75]
    m.qd_ref[:] = [0.5, 0.25, -0.125]
    m.qdd_ref[:] = [1.0, -2.0, 0.5]
    m.q[:] = m.q_ref + E
    m.qd[:] = m.qd_ref + ED
    return m


def _by_crba(model, m, w):
    data = model.createData()
    mass = pin.crba(model, data, m.q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    return mass @ (m.qdd_ref - LAM * ED + w) + pin.nonLinearEffects(model, data, m.q, m.qd)


def test_two_steps_by_hand(leg):
    ctrl = ASTSM(leg.model, _gains())
    ctrl.reset(DT)
    m = _measurement()
    tau1 = ctrl.step(m).copy()
    np.testing.assert_array_equal(ctrl.s, S)
    # w = −α|s|^½ sgn(s) + v with v = 0: (−2·0.5, +3·√0.125, 0).
    w1 = np.array([-1.0, 3.0 * math.sqrt(0.125), 0.0])
    np.testing.assert_allclose(tau1, _by_crba(leg.model, m, w1), rtol=RTOL, atol=1e-9)
    # v ← v − dt β sgn(s), β = 2εα + λ + 4ε² = (2 + 1 + 1, 6 + 1 + 4, 20 + 1 + 16) = (4, 11, 37).
    np.testing.assert_allclose(ctrl.v, [-0.04, 0.11, 0.0], rtol=REL, atol=1e-15)
    # α: |s| − μ = (0.05, −0.075, −0.2) → α ± dt·20; joint 1 sits at α_m → + dt η = +0.05.
    np.testing.assert_allclose(ctrl.alpha, [2.2, 3.05, 4.8], rtol=REL)
    tau2 = ctrl.step(m).copy()
    # w2 = −α(1)|s|^½ sgn(s) + v(1).
    w2 = np.array([-2.2 * 0.5 - 0.04, 3.05 * math.sqrt(0.125) + 0.11, 0.0])
    np.testing.assert_allclose(tau2, _by_crba(leg.model, m, w2), rtol=RTOL, atol=1e-9)
    # v(2) = v(1) − dt(2εα(1) + λ + 4ε²) sgn(s): (−0.04 − 0.01·4.2, 0.11 + 0.01·(6.1 + 5), 0).
    np.testing.assert_allclose(ctrl.v, [-0.082, 0.221, 0.0], rtol=REL, atol=1e-15)
    # α(2): joint 1 is now above α_m (3.05 > 3): −dt·20 → 2.85.
    np.testing.assert_allclose(ctrl.alpha, [2.4, 2.85, 4.6], rtol=REL)


def test_on_the_exact_model_the_twisting_term_is_the_sliding_acceleration(leg):
    """ṡ = ë + Λė = w: the super-twisting term is what the surface sees (exact model)."""
    model = leg.model
    ctrl = ASTSM(model, _gains())
    ctrl.reset(DT)
    m = _measurement()
    qdd = pin.aba(model, model.createData(), m.q, m.qd, ctrl.step(m))
    w1 = np.array([-1.0, 3.0 * math.sqrt(0.125), 0.0])
    np.testing.assert_allclose(qdd - m.qdd_ref + LAM * ED, w1, rtol=0, atol=1e-8)


def test_reset_restores_alpha_and_clears_v_and_s(leg):
    ctrl = ASTSM(leg.model, _gains())
    ctrl.reset(DT)
    ctrl.step(_measurement())
    ctrl.reset(DT)
    np.testing.assert_array_equal(ctrl.alpha, [2.0, 3.0, 5.0])
    np.testing.assert_array_equal(ctrl.v, 0.0)
    np.testing.assert_array_equal(ctrl.s, 0.0)
    with pytest.raises(ConfigError, match="control period"):
        ctrl.reset(-1.0)
    with pytest.raises(ConfigError, match="pinocchio.Model"):
        ASTSM(object())


def test_from_bandwidth_by_hand():
    # L = (100, 400): α(0) = 1.5√L = (15, 30); ε = 1.1 L/(2α(0)) = (110/30, 440/60); α_m = α(0)/10.
    g = ASTSMGains.from_bandwidth(10.0, (100.0, 400.0), mu=0.1)
    assert g.Lambda == 10.0 and g.mu == 0.1
    assert g.alpha0 == pytest.approx((15.0, 30.0), rel=REL)
    assert g.epsilon == pytest.approx((110 / 30, 440 / 60), rel=REL)
    assert g.alpha_min == pytest.approx((1.5, 3.0), rel=REL)


def test_the_defaults_are_the_documented_rule():
    g = ASTSMGains()
    rule = ASTSMGains.from_bandwidth(25.0, (23.8, 190.0, 1152.0))
    # L is printed to 3–4 significant digits (23.8: ±0.05, i.e. 2e-3 relative; α ∝ √L, ε ∝ √L):
    # rel 2e-3.
    assert g.alpha0 == pytest.approx(rule.alpha0, rel=2e-3)
    assert g.epsilon == pytest.approx(rule.epsilon, rel=2e-3)
    assert g.alpha_min == pytest.approx(tuple(a / 10 for a in g.alpha0), rel=REL)
    assert (g.Lambda, g.lam, g.omega1, g.gamma1, g.mu, g.eta) == (25.0, 1.0, 20.0, 2.0, 0.05, 5.0)
    # "up at ω1 √(γ1/2) = 20 per second"
    assert g.omega1 * math.sqrt(g.gamma1 / 2) == 20.0


def test_adaptation_rate_is_omega1_sqrt_gamma1_over_two(leg):
    # γ1 = 8, ω1 = 5: rate 5·√4 = 10 /s (with γ1 = 2 the square root is 1 and hides its use).
    ctrl = ASTSM(leg.model, _gains(omega1=5.0, gamma1=8.0))
    ctrl.reset(DT)
    ctrl.step(_measurement())
    # |s| − μ = (0.05, −0.075, −0.2): α = (2 + 0.1, 3 + dt η = 3.05 (at α_m), 5 − 0.1).
    np.testing.assert_allclose(ctrl.alpha, [2.1, 3.05, 4.9], rtol=REL)


@pytest.mark.parametrize("name", ["lam", "omega1", "gamma1", "eta"])
def test_scalar_gains_must_be_positive(name):
    with pytest.raises(ConfigError):
        _gains(**{name: -1.0})
