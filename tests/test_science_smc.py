"""SMC against a second algorithm (CRBA and nonLinearEffects) and its switching term by hand.

τ = M̂(θ̈_r − Λ_s ė) + Ĉθ̇ + Ĝ − K sgn(s), s = ė + Λ_s e, exact sign with sgn(0) = 0.
Tolerance: RNEA and CRBA agree to ~1e-12 relative on this leg; 1e-9 leaves a margin of 1000.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from exopin.control.base import Measurement
from exopin.control.smc import SMC, UNCERTAINTY_BOUND, UNCERTAINTY_BOUND_BY_ROLE, SMCGains
from exopin.errors import ConfigError

RTOL = 1e-9  # see the module docstring


def _measurement(n, e, ed, rng):
    m = Measurement(n)
    # References on a grid of 2^-10, so that θ − θ_r recovers the dyadic e exactly.
    m.q_ref[:] = np.round(rng.uniform(-0.5, 0.5, n) * 1024) / 1024
    m.qd_ref[:] = np.round(rng.uniform(-1.0, 1.0, n) * 1024) / 1024
    m.qdd_ref[:] = rng.uniform(-3.0, 3.0, n)
    m.q[:] = m.q_ref + e
    m.qd[:] = m.qd_ref + ed
    return m


def _model_part(model, m, lam):
    data = model.createData()
    mass = pin.crba(model, data, m.q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    bias = pin.nonLinearEffects(model, data, m.q, m.qd)
    return mass @ (m.qdd_ref - lam * (m.qd - m.qd_ref)) + bias


def test_smc_is_the_model_part_minus_k_sign_s(leg):
    model = leg.model
    lam, k = np.array([4.0, 16.0, 16.0]), np.array([3.0, 7.0, 11.0])
    ctrl = SMC(model, SMCGains(Lambda_s=lam, K=k))
    ctrl.reset(1e-3)
    # e, ė dyadic, so that s = ė + Λ e has each sign and one exact zero:
    # s = (0.125 + 4/32, −0.375 + 16/64, 0.5 − 16/32) = (0.25, −0.125, 0).
    e, ed = np.array([1 / 32, 1 / 64, -1 / 32]), np.array([0.125, -0.375, 0.5])
    m = _measurement(3, e, ed, np.random.default_rng(0))
    tau = ctrl.step(m)
    np.testing.assert_array_equal(ctrl.s, [0.25, -0.125, 0.0])
    expected = _model_part(model, m, lam) - k * np.array([1.0, -1.0, 0.0])
    np.testing.assert_allclose(tau, expected, rtol=RTOL, atol=1e-9)


def test_smc_on_the_exact_model_accelerates_along_the_surface(leg):
    """K ≈ 0 (1e-12 N·m; K must be > 0) and the exact model: ë = −Λ_s ė, i.e. ṡ = 0."""
    model = leg.model
    ctrl = SMC(model, SMCGains(Lambda_s=25.0, K=1e-12))
    ctrl.reset(1e-3)
    m = _measurement(
        3, np.array([0.05, -0.1, 0.02]), np.array([0.3, 0.2, -0.4]), np.random.default_rng(1)
    )
    qdd = pin.aba(model, model.createData(), m.q, m.qd, ctrl.step(m))
    np.testing.assert_allclose(qdd - m.qdd_ref, -25.0 * (m.qd - m.qd_ref), rtol=1e-8, atol=1e-8)


def test_smc_gains_rule_and_defaults():
    g = SMCGains.from_bandwidth(10.0, bound=(1.0, 2.0, 3.0))
    assert (g.Lambda_s, g.K) == (10.0, (1.0, 2.0, 3.0))
    assert SMCGains.from_bandwidth(7.0).K == UNCERTAINTY_BOUND
    assert (SMCGains().Lambda_s, SMCGains().K) == (25.0, (20.0, 50.0, 30.0))


def test_smc_reset_clears_s_and_refuses_a_bad_period(leg):
    ctrl = SMC(leg.model)
    ctrl.reset(1e-3)
    ctrl.step(_measurement(3, np.full(3, 0.1), np.full(3, 0.1), np.random.default_rng(2)))
    assert np.any(ctrl.s != 0.0)
    ctrl.reset(1e-3)
    np.testing.assert_array_equal(ctrl.s, 0.0)
    with pytest.raises(ConfigError, match="control period"):
        ctrl.reset(float("nan"))
    with pytest.raises(ConfigError, match="pinocchio.Model"):
        SMC(None)


def test_uncertainty_bound_by_role_is_the_documented_table():
    # Hip abduction, hip flexion, knee: the adult leg's bounds (20, 50, 30) N·m; ankles 3 N·m
    # (0.4 + 0.5 + 1 ≈ 2 N·m × 1.5, rounded); hip rotation: the abduction joint's.
    assert UNCERTAINTY_BOUND_BY_ROLE == {
        "hip_abduction": 20.0,
        "hip_flexion": 50.0,
        "knee_flexion": 30.0,
        "ankle_flexion": 3.0,
        "ankle_inversion": 3.0,
        "hip_rotation": 20.0,
    }
