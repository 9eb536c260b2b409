"""The extended state observer, one Euler step worked by hand, and its gains from its poles.

Numbers: ω0 = (100, 50) rad/s, h = 0.01 rad, dt = 1 ms, b0 = (2, 4) /(kg·m²), so
β1 = 3ω0 = (300, 150), β2 = 3ω0² h^½ = (3000, 750), β3 = ω0³ h^¾ = (31622.78, 3952.85).
Output errors ε = ẑ1 − y = (0.04, −0.004): joint 0 outside fal's linear region (|ε| > h),
joint 1 inside it, so both branches of fal are exercised:
fal(0.04, ½) = 0.2, fal(0.04, ¼) = 0.04^¼ = 0.447214; fal(−0.004, ½) = −0.004/0.1 = −0.04,
fal(−0.004, ¼) = −0.004/0.01^¾ = −0.126491.
Tolerances: float rounding of a few operations, rel = 1e-12.
"""

from __future__ import annotations

import numpy as np
import pytest

from exopin.control.observer import (
    DEFAULT_H,
    DEFAULT_OMEGA0,
    ExtendedStateObserver,
    fal,
    nominal_b0,
)

REL = 1e-12  # float rounding only


def _observer():
    return ExtendedStateObserver(b0=[2.0, 4.0], omega0=[100.0, 50.0], h=0.01, dt=1e-3)


def test_gains_by_hand():
    obs = _observer()
    np.testing.assert_allclose(obs.beta1, [300.0, 150.0], rtol=REL)
    np.testing.assert_allclose(obs.beta2, [3000.0, 750.0], rtol=REL)
    np.testing.assert_allclose(obs.beta3, [1e6 * 0.01**0.75, 125000.0 * 0.01**0.75], rtol=REL)


def test_linear_region_poles_are_a_triple_pole_at_minus_omega0():
    """Inside |ε| ≤ h the gains seen are β2/h^½ and β3/h^¾: s³ + β1 s² + β2' s + β3' = (s + ω0)³."""
    obs = _observer()
    h = 0.01
    for j, w0 in enumerate([100.0, 50.0]):
        poly = [1.0, obs.beta1[j], obs.beta2[j] / h**0.5, obs.beta3[j] / h**0.75]
        np.testing.assert_allclose(poly, np.poly([-w0, -w0, -w0]), rtol=REL)


def test_one_update_by_hand():
    obs = _observer()
    obs.reset([1.0, 2.0], [0.5, -0.25], [10.0, -20.0])
    y = np.array([1.0 - 0.04, 2.0 + 0.004])  # ε = (0.04, −0.004)
    tau = np.array([3.0, -5.0])
    obs.update(y, tau)
    dt = 1e-3
    fal_half = np.array([0.2, -0.04])
    fal_quarter = np.array([0.04**0.25, -0.004 / 0.01**0.75])
    eps = np.array([0.04, -0.004])
    beta1, beta2, beta3 = obs.beta1, obs.beta2, obs.beta3
    # ẑ1 += dt(ẑ2 − β1 ε); ẑ2 += dt(ẑ3 − β2 fal(ε, ½) + b0 τ); ẑ3 −= dt β3 fal(ε, ¼)
    z1 = np.array([1.0, 2.0]) + dt * (np.array([0.5, -0.25]) - beta1 * eps)
    z2 = np.array([0.5, -0.25]) + dt * (
        np.array([10.0, -20.0]) - beta2 * fal_half + np.array([2.0, 4.0]) * tau
    )
    z3 = np.array([10.0, -20.0]) - dt * beta3 * fal_quarter
    # Written out: ẑ1 = (1 + 1e-3(0.5 − 12), 2 + 1e-3(−0.25 + 0.6)) = (0.9885, 2.00035).
    np.testing.assert_allclose(obs.z1, [0.9885, 2.00035], rtol=REL)
    np.testing.assert_allclose(obs.z1, z1, rtol=REL)
    # ẑ2 = (0.5 + 1e-3(10 − 600 + 6), −0.25 + 1e-3(−20 + 30 − 20)) = (−0.084, −0.26).
    np.testing.assert_allclose(obs.z2, [-0.084, -0.26], rtol=REL)
    np.testing.assert_allclose(obs.z2, z2, rtol=REL)
    np.testing.assert_allclose(obs.z3, z3, rtol=REL)


def test_reset_defaults_to_zero_velocity_and_zero_lumped_term():
    obs = _observer()
    obs.reset([0.3, 0.4], [1.0, 1.0], [5.0, 5.0])
    obs.reset([0.1, 0.2])
    np.testing.assert_array_equal(obs.z1, [0.1, 0.2])
    np.testing.assert_array_equal(obs.z2, [0.0, 0.0])
    np.testing.assert_array_equal(obs.z3, [0.0, 0.0])


def test_fal_by_hand_on_both_sides_and_both_branches():
    # σ = ½, h = 0.01: x = ±0.04 → ±0.2; x = ±0.004 → ±0.04; x = ±h → ±0.1 (continuity).
    got = fal([0.04, -0.04, 0.004, -0.004, 0.01, -0.01], 0.5, 0.01)
    np.testing.assert_allclose(got, [0.2, -0.2, 0.04, -0.04, 0.1, -0.1], rtol=REL)
    np.testing.assert_allclose(fal([0.0081], 0.25, 0.0001), [0.3], rtol=REL)  # 0.0081^¼ = 0.3
    assert fal(0.5, 1.0, 0.01) == pytest.approx(0.5, rel=REL)  # σ = 1 is the identity


def test_nominal_b0_locked_joints_is_one_over_the_diagonal(leg):
    import pinocchio as pin

    model = leg.model
    q = np.array([0.1, -0.4, 0.7])
    mass = pin.crba(model, model.createData(), q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    np.testing.assert_allclose(nominal_b0(model, q, coupled=False), 1.0 / np.diag(mass), rtol=REL)
    np.testing.assert_allclose(nominal_b0(model, q), np.diag(np.linalg.inv(mass)), rtol=REL)
    # Coupling raises every joint's input gain: (M⁻¹)_jj ≥ 1/M_jj for an SPD M.
    assert np.all(nominal_b0(model, q) >= nominal_b0(model, q, coupled=False))


def test_documented_defaults():
    assert DEFAULT_OMEGA0 == 200.0 and DEFAULT_H == 0.005
    obs = ExtendedStateObserver([1.0])
    assert obs.dt == 1e-3 and obs.omega0[0] == 200.0 and obs.h[0] == 0.005


def test_bandwidth_just_below_one_over_dt_is_accepted():
    ExtendedStateObserver([1.0], omega0=999.0, dt=1e-3)  # ω0·dt = 0.999 < 1
    with pytest.raises(Exception, match="too high"):
        ExtendedStateObserver([1.0], omega0=1000.0, dt=1e-3)  # = 1: refused
