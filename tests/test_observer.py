"""Tests of Han's extended state observer and fal (docs/method/observer.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from exopin.control.observer import ExtendedStateObserver, fal, nominal_b0
from exopin.errors import ConfigError

URDF = Path(__file__).resolve().parents[1] / "urdf" / "exo_leg_3dof.urdf"


# --- fal -------------------------------------------------------------------------------------


@pytest.mark.parametrize("sigma", [0.5, 0.25])
@pytest.mark.parametrize("h", [1e-3, 0.01, 0.5])
def test_fal_is_continuous_at_the_edge_of_its_linear_region(sigma, h):
    # Both one-sided limits at |x| = h equal ±h^σ (a version dividing by h^σ instead of
    # h^(1−σ), or the paper's σ² factor on one branch only, would fail here).
    eps = 1e-9
    for sign in (1.0, -1.0):
        inside = fal(sign * h * (1 - eps), sigma, h)
        at = fal(sign * h, sigma, h)
        outside = fal(sign * h * (1 + eps), sigma, h)
        target = sign * h**sigma
        # The ±1e-9 steps move a continuous fal by ≤ 1e-9 relative (measured 1.0e-9); either
        # broken version is off by a factor h^(2σ−1) or σ², i.e. O(1).
        np.testing.assert_allclose([inside, at, outside], target, rtol=1e-8)


@pytest.mark.parametrize("sigma", [0.5, 0.25, 1.0])
def test_fal_equals_its_two_branches(sigma):
    h = 0.02
    x = np.random.default_rng(0).uniform(-0.2, 0.2, 1000)
    inside = np.abs(x) <= h
    expected = np.where(inside, x / h ** (1 - sigma), np.abs(x) ** sigma * np.sign(x))
    # the same two formulas evaluated in another order: measured ≤ 2.2e-16, ~500 ulp of slack
    np.testing.assert_allclose(fal(x, sigma, h), expected, rtol=1e-13, atol=0)
    assert inside.any() and (~inside).any()
    assert fal(0.0, sigma, h) == 0.0


def test_fal_rejects_bad_parameters():
    with pytest.raises(ConfigError):
        fal(1.0, 0.0, 0.1)
    with pytest.raises(ConfigError):
        fal(1.0, 1.5, 0.1)
    with pytest.raises(ConfigError):
        fal(1.0, 0.5, 0.0)


# --- the observer on a known double integrator ------------------------------------------------
#
# Plant ÿ = b u + d(t) with y(t) = sin 2t + 0.3 sin 5t and u(t) = cos 3t known, so that
# d = ÿ − b u is known in closed form. With b0 = b the observer's ψ is d. In the linear region
# the error dynamics are ė1 = e2 − 3ω0 e1, ė2 = e3 − 3ω0² e1, ė3 = −ω0³ e1 − ψ̇, whose response
# to a slowly varying ψ̇ is e1 ≈ −ψ̇/ω0³, e2 ≈ −3ψ̇/ω0², e3 ≈ −3ψ̇/ω0: these are the tolerances
# (twice the bound, for the neglected derivatives of ψ̇ and the O(dt) of forward Euler).

B = np.array([0.2, 0.9, 9.5])  # the leg's input gains, 1/(kg·m²)


def _signals(t):
    y = np.sin(2 * t) + 0.3 * np.sin(5 * t)
    yd = 2 * np.cos(2 * t) + 1.5 * np.cos(5 * t)
    ydd = -4 * np.sin(2 * t) - 7.5 * np.sin(5 * t)
    yddd = -8 * np.cos(2 * t) - 37.5 * np.cos(5 * t)
    u = np.cos(3 * t)
    ud = -3 * np.sin(3 * t)
    return y, yd, ydd, yddd, u, ud


def _run(omega0, dt=1e-3, duration=3.0, offset=0.0, h=0.01):
    obs = ExtendedStateObserver(B, omega0, h, dt)
    t = np.arange(int(round(duration / dt))) * dt
    y, yd, ydd, yddd, u, ud = _signals(t)
    psi = ydd[:, None] - B * u[:, None]
    psi_dot = yddd[:, None] - B * ud[:, None]
    obs.reset(np.full(3, y[0] + offset))
    z = np.zeros((t.size, 3, 3))
    for k in range(t.size):
        z[k] = obs.z1, obs.z2, obs.z3
        obs.update(np.full(3, y[k]), np.full(3, u[k]))
    errors = [z[:, 0] - y[:, None], z[:, 1] - yd[:, None], z[:, 2] - psi]
    return t, errors, np.abs(psi_dot).max(axis=0)


def test_observer_converges_on_a_double_integrator_with_known_disturbance():
    omega0 = 100.0
    t, (e1, e2, e3), psi_dot_max = _run(omega0)
    late = t > 1.0
    # Twice the linear lag bounds (see above); measured 0.48, 0.50 and 0.46 of these bounds.
    # The 1e-9 rad is rounding slack next to the e1 bound of 9e-5 rad.
    assert np.all(np.abs(e1[late]) <= 2 * psi_dot_max / omega0**3 + 1e-9)
    assert np.all(np.abs(e2[late]) <= 2 * 3 * psi_dot_max / omega0**2)
    assert np.all(np.abs(e3[late]) <= 2 * 3 * psi_dot_max / omega0)
    # ... and it did have something to converge from: ẑ2(0) = 0 while ẏ(0) = 3.5 rad/s.
    assert abs(e2[0, 0]) > 3.0  # measured 3.5 exactly


def test_observer_converges_from_outside_the_linear_region():
    # A 0.3 rad initial error is 30 h: fal's sub-linear branch is active at first.
    t, (e1, e2, _), _ = _run(100.0, offset=0.3, duration=4.0)
    assert abs(e1[0, 0]) > 0.29  # the 0.3 rad offset (measured 0.3), minus nothing
    late = t > 3.0
    # Back at the linear lag (ψ̇ ≤ 62 here): ψ̇/ω0³ ≈ 6e-5 rad and 3ψ̇/ω0² ≈ 0.019 rad/s;
    # measured 6.8e-5 and 0.0191, so these bounds leave no room for a slower nonlinear tail.
    assert np.max(np.abs(e1[late])) < 1e-4
    assert np.max(np.abs(e2[late])) < 0.02


def test_observer_error_shrinks_as_the_bandwidth_grows():
    # A short step, so that forward Euler's O(dt) error stays below the lag term 3ψ̇/ω0².
    peaks = []
    for omega0 in (50.0, 100.0, 200.0):
        t, errors, _ = _run(omega0, dt=2e-4, duration=2.0)
        late = t > 1.0
        peaks.append([np.max(np.abs(e[late])) for e in errors])
    peaks = np.array(peaks)  # (bandwidth, state)
    assert np.all(np.diff(peaks, axis=0) < 0)
    # Doubling ω0 divides the velocity error by about 4 (e2 ∝ 1/ω0²): measured 4.05 and 4.32;
    # ∝ 1/ω0 would give 2, ∝ 1/ω0³ 8.
    ratio = peaks[:-1, 1] / peaks[1:, 1]
    assert np.all((ratio > 3.0) & (ratio < 5.0))


def test_forward_euler_poles_are_one_minus_omega0_dt_in_the_linear_region():
    omega0, dt = 150.0, 1e-3
    obs = ExtendedStateObserver([1.0], omega0, 0.01, dt)
    # The update is linear in (ẑ1, ẑ2, ẑ3) for |ẑ1 − y| ≤ h: build its matrix column by column.
    columns = []
    for j in range(3):
        state = np.zeros(3)
        state[j] = 1e-4
        obs.z1[:], obs.z2[:], obs.z3[:] = state[0], state[1], state[2]
        obs.update(np.zeros(1), np.zeros(1))
        columns.append(np.array([obs.z1[0], obs.z2[0], obs.z3[0]]) / 1e-4)
    coefficients = np.poly(np.array(columns).T)
    # The update is linear, so probing with 1e-4 is exact up to rounding amplified by 1e4
    # (~1e-12); measured 6.2e-15 on coefficients of order 1. A pole off by 1 % moves them ≥ 1e-3.
    np.testing.assert_allclose(coefficients, np.poly([1 - omega0 * dt] * 3), atol=1e-10)


def test_observer_rejects_bad_parameters():
    with pytest.raises(ConfigError):
        ExtendedStateObserver([1.0, -1.0], 100.0, 0.01, 1e-3)
    with pytest.raises(ConfigError):
        ExtendedStateObserver([1.0, 1.0], [100.0, 100.0, 100.0], 0.01, 1e-3)
    with pytest.raises(ConfigError, match="too high"):
        ExtendedStateObserver([1.0], 1000.0, 0.01, 1e-3)
    with pytest.raises(ConfigError):
        ExtendedStateObserver([1.0], 100.0, 0.0, 1e-3)


# --- b0 from the nominal model ----------------------------------------------------------------


def test_nominal_b0_against_pinocchio_inverse_inertia():
    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    for q in (pin.neutral(model), np.array([0.2, 0.6, 1.1])):
        minv = pin.computeMinverse(model, data, q)
        minv = np.triu(minv) + np.triu(minv, 1).T
        # one Pinocchio call each side: measured 2.4e-15 relative; 1e-10 for another BLAS
        np.testing.assert_allclose(nominal_b0(model, q), np.diag(minv), rtol=1e-10)
        inertia = pin.crba(model, data, q)
        # default rtol 1e-7: measured identical (1/M_jj either way)
        np.testing.assert_allclose(nominal_b0(model, q, coupled=False), 1 / np.diag(inertia))
    # The shank's coupling makes the knee's true input gain much larger than 1/M_33 (measured
    # 4.78×; 4 is the claim "much larger").
    assert nominal_b0(model)[2] > 4 * nominal_b0(model, coupled=False)[2]
