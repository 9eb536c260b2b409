import numpy as np
import pytest
from conftest import random_spd_coefficients

from exopin.errors import ImpedanceError
from exopin.impedance.profiles import ImpedanceProfile, PeriodicMatrixProfile, bspline_basis


@pytest.fixture
def profile():
    rng = np.random.default_rng(7)
    return ImpedanceProfile(
        PeriodicMatrixProfile(random_spd_coefficients(rng, 10, 3, 1.0, 0.4), "M_d"),
        PeriodicMatrixProfile(random_spd_coefficients(rng, 10, 3, 20.0, 2.0), "C_d"),
        PeriodicMatrixProfile(random_spd_coefficients(rng, 10, 3, 300.0, 8.0), "K_d"),
        ("a", "b", "c"),
    )


def test_basis_is_a_partition_of_unity():
    phase = np.linspace(-0.3, 1.7, 517)
    b = bspline_basis(9, phase)
    assert np.all(b >= 0.0)
    # a sum of 4 nonzero terms of order 1: measured 4.4e-16 off
    np.testing.assert_allclose(b.sum(axis=1), 1.0, atol=1e-13)
    for nu in (1, 2):
        # terms up to 6 and 161: measured 1.8e-15 and 2.8e-14; 1e-9 ≪ any single term
        np.testing.assert_allclose(bspline_basis(9, phase, nu).sum(axis=1), 0.0, atol=1e-9)


def test_phase_derivatives_match_finite_differences(profile):
    phase = np.linspace(0.0, 1.0, 37, endpoint=False) + 0.013
    h = 1e-5
    # Central differences at h = 1e-5 of a cubic spline: the first has truncation h²/6·|x⃛|,
    # measured 8.3e-9 of the scale; the second differentiates a quadratic, exact up to rounding
    # (measured 4.5e-12). The bounds (1e-6 of the scale, plus rtol) leave ≥ 100×.
    for x in (profile.M_d, profile.C_d, profile.K_d):
        fd1 = (x(phase + h) - x(phase - h)) / (2 * h)
        np.testing.assert_allclose(x(phase, 1), fd1, rtol=1e-6, atol=1e-6 * np.abs(fd1).max())
        fd2 = (x(phase + h, 1) - x(phase - h, 1)) / (2 * h)
        np.testing.assert_allclose(x(phase, 2), fd2, rtol=1e-5, atol=1e-6 * np.abs(fd2).max())


def test_time_derivatives_scale_with_the_period(profile):
    period = 0.8
    t = np.linspace(0.0, 2.0 * period, 41) + 0.0123  # off the knots (d³M jumps there)
    s = profile.evaluate(t, period)
    h = 1e-6
    plus, minus = profile.evaluate(t + h, period), profile.evaluate(t - h, period)
    for value, deriv in (("Md", "dMd"), ("Cd", "dCd"), ("Kd", "dKd"), ("dMd", "ddMd")):
        fd = (getattr(plus, value) - getattr(minus, value)) / (2 * h)
        scale = np.abs(fd).max()
        # h = 1e-6 s: measured ≤ 3.2e-10 of the scale; a wrong 1/T factor is off by ≥ 25 %
        np.testing.assert_allclose(getattr(s, deriv), fd, atol=1e-6 * scale)


def test_profiles_are_periodic_and_c2_across_the_cycle_end(profile):
    x = profile.M_d
    for nu in (0, 1, 2):
        # one cycle apart: rounding only, measured ≤ 1.4e-13 (values up to 122)
        np.testing.assert_allclose(x([0.3], nu), x([1.3], nu), atol=1e-10)
        # 2e-9 apart in phase: the value moves by 2e-9·|x^(ν+1)|, measured 1.4e-8, 2.4e-7 and
        # 2.7e-6 for ν = 0, 1, 2 (3.7× under 1e-5); a jump in x'' would be of order 100
        np.testing.assert_allclose(x([-1e-9], nu), x([1e-9], nu), atol=1e-5)
    s = profile.evaluate(np.array([0.25, 0.25 + 3 * 1.1]), 1.1)
    # three periods apart: rounding of t / T, measured 2.6e-13 on values of order 300
    np.testing.assert_allclose(s.Kd[0], s.Kd[1], atol=1e-9)


def test_convex_hull_bounds_hold_at_every_phase():
    rng = np.random.default_rng(3)
    coef = random_spd_coefficients(rng, 12, 2, 5.0, 1.0)
    eig = np.linalg.eigvalsh(coef)
    x = PeriodicMatrixProfile(coef)
    values = np.linalg.eigvalsh(x(np.linspace(0, 1, 3001)))
    # 1e-12: eigvalsh rounding slack on values of order 5 (measured margins 0.28 and 3.9)
    assert values.min() >= eig.min() - 1e-12
    assert values.max() <= eig.max() + 1e-12


def test_cycle_mean_is_the_integral_over_the_cycle(profile):
    phase = (np.arange(20000) + 0.5) / 20000
    # midpoint rule on 20000 points of a periodic C² spline: measured 6.7e-15 relative; 1e-8
    # is far below the spread of K_d over the cycle (measured 0.73 of its largest entry)
    np.testing.assert_allclose(profile.K_d.mean(), profile.K_d(phase).mean(axis=0), rtol=1e-8)
    mean = profile.cycle_mean()
    s = mean.evaluate(np.linspace(0.0, 1.1, 9), 1.1)
    # a constant profile evaluated: measured 5.7e-14 on values of order 300
    np.testing.assert_allclose(s.Kd, np.broadcast_to(profile.K_d.mean(), s.Kd.shape), atol=1e-9)


def test_constant_profile_has_exactly_zero_derivatives():
    p = ImpedanceProfile.constant(np.eye(2), 10 * np.eye(2), 100 * np.eye(2), ("x", "y"))
    s = p.evaluate(np.linspace(0, 3, 50), 1.1)
    for name in ("dMd", "ddMd", "dCd", "dKd"):
        assert np.all(getattr(s, name) == 0.0)
    # the partition of unity times 100: measured 2.8e-14 (2 ulp of 100)
    np.testing.assert_allclose(s.Kd, 100.0 * np.broadcast_to(np.eye(2), s.Kd.shape), atol=1e-12)


def test_bad_profiles_are_refused():
    with pytest.raises(ImpedanceError, match="not symmetric"):
        PeriodicMatrixProfile(np.tile([[1.0, 2.0], [0.0, 1.0]], (5, 1, 1)))
    with pytest.raises(ImpedanceError, match="at least 4"):
        PeriodicMatrixProfile(np.ones((3, 1, 1)))
    with pytest.raises(ImpedanceError, match="joint names"):
        ImpedanceProfile.constant(np.eye(2), np.eye(2), np.eye(2), ("only_one",))
    with pytest.raises(ImpedanceError, match="period"):
        ImpedanceProfile.constant(np.eye(1), np.eye(1), np.eye(1), ("j",)).evaluate([0.0], 0.0)
