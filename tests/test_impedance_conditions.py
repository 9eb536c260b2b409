import numpy as np
import pytest
from conftest import random_spd_coefficients
from scipy.integrate import solve_ivp

from exopin.impedance.conditions import (
    alpha_bracket,
    condition_matrices,
    lyapunov,
    lyapunov_rate,
)
from exopin.impedance.profiles import ImpedanceProfile, PeriodicMatrixProfile


@pytest.fixture
def varying():
    """A 2-joint profile whose M_d varies strongly (Ṁ_d of both signs)."""
    rng = np.random.default_rng(11)
    return ImpedanceProfile(
        PeriodicMatrixProfile(random_spd_coefficients(rng, 8, 2, 0.6, 0.6), "M_d"),
        PeriodicMatrixProfile(random_spd_coefficients(rng, 8, 2, 8.0, 1.5), "C_d"),
        PeriodicMatrixProfile(random_spd_coefficients(rng, 8, 2, 120.0, 4.0), "K_d"),
        ("a", "b"),
    )


def test_corrected_lyapunov_rate_matches_finite_differences_of_v(varying):
    period, alpha, n = 0.9, 3.0, 2

    def rhs(t, x):
        s = varying.evaluate([t], period)
        e, de = x[:n], x[n:]
        dde = -np.linalg.solve(s.Md[0], s.Cd[0] @ de + s.Kd[0] @ e)
        return np.concatenate([de, dde])

    sol = solve_ivp(
        rhs,
        (0.0, 2.0),
        [0.3, -0.2, 1.0, 0.5],
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
        dense_output=True,
    )
    t = np.linspace(0.1, 1.9, 60)
    h = 1e-4

    def v(times):
        x = sol.sol(times).T
        return lyapunov(x[:, :n], x[:, n:], varying.evaluate(times, period), alpha)

    fd = (v(t + h) - v(t - h)) / (2 * h)
    x = sol.sol(t).T
    s = varying.evaluate(t, period)
    corrected = lyapunov_rate(x[:, :n], x[:, n:], s, alpha, "corrected")
    printed = lyapunov_rate(x[:, :n], x[:, n:], s, alpha, "paper")
    scale = np.abs(fd).max()
    # central difference at h = 1e-4 on an ODE solved to 1e-12: measured 2.7e-7 of the scale
    # (the O(h²) truncation); 1e-6 leaves 3.7×
    assert np.abs(corrected - fd).max() < 1e-6 * scale
    # the printed eq 37 is not the derivative of V (docs/method/impedance.md#derivation):
    # measured 0.21 of the scale,
    # 1e-2 is 21× below that and 1e4× above the corrected formula's error
    assert np.abs(printed - fd).max() > 1e-2 * scale


def test_constant_inertia_reduces_to_kronander_billard(varying):
    n = 2
    profile = ImpedanceProfile(
        PeriodicMatrixProfile.constant(np.diag([0.8, 1.4]), name="M_d"),
        varying.C_d,
        varying.K_d,
        ("a", "b"),
    )
    s = profile.evaluate(np.linspace(0, 1.1, 50, endpoint=False), 1.1)
    for alpha in (0.5, 4.0):
        kb32 = alpha * s.Md - s.Cd
        kb33 = s.dKd + alpha * s.dCd - 2 * alpha * s.Kd
        kb_mu = s.Kd + alpha * s.Cd - alpha**2 * s.Md
        for conditions in ("corrected", "paper"):
            mats = condition_matrices(s, alpha, conditions)
            # the Ṁ_d terms vanish to rounding: measured 0 for (32') (entries ≤ 10) and
            # 2.3e-13 for (33') (entries up to 2e3, ulp 4.5e-13) and 0 for (μ); the atols
            # leave ~1e3× on the entry sizes and are far below any Ṁ_d term left in
            np.testing.assert_allclose(mats["32"], kb32, atol=1e-12)
            np.testing.assert_allclose(mats["33"], kb33, atol=1e-9)
        np.testing.assert_allclose(condition_matrices(s, alpha)["mu"], kb_mu, atol=1e-9)
    assert s.Md.shape == (50, n, n)


def test_condition_matrices_follow_the_printed_and_corrected_formulas(varying):
    s = varying.evaluate(np.linspace(0, 1, 31), 1.0)
    a = 2.7
    corr = condition_matrices(s, a, "corrected")
    paper = condition_matrices(s, a, "paper")
    # the formulas of docs/method/impedance.md#theorem-2 as written there, term for term (the
    # corrected ones are derived independently in the finite-difference test above); default
    # rtol 1e-7, measured ≤ 6.8e-15
    np.testing.assert_allclose(corr["32"], 0.5 * s.dMd + a * s.Md - s.Cd)
    np.testing.assert_allclose(corr["33"], s.dKd + a * s.dCd - a * s.ddMd - 2 * a * s.Kd)
    np.testing.assert_allclose(corr["mu"], s.Kd + a * s.Cd - a**2 * s.Md - a * s.dMd)
    np.testing.assert_allclose(paper["32"], s.dMd + a * s.Md - s.Cd)
    np.testing.assert_allclose(
        paper["33"],
        (a**2 + 2 * a) * s.dMd - a * s.ddMd + a * s.dCd + s.dKd - 2 * a * s.Kd,
    )


def test_alpha_bracket_reproduces_the_closed_forms_of_method_5():
    # 1 joint: the eigenvalue bounds are exact, so the bracket is the closed form
    rng = np.random.default_rng(5)
    profile = ImpedanceProfile(
        PeriodicMatrixProfile(np.exp(0.3 * rng.standard_normal(10))[:, None, None], "M_d"),
        PeriodicMatrixProfile(20 * np.exp(0.2 * rng.standard_normal(10))[:, None, None], "C_d"),
        PeriodicMatrixProfile(200 * np.exp(0.4 * rng.standard_normal(10))[:, None, None], "K_d"),
        ("j",),
    )
    s = profile.evaluate_phase(np.arange(400) / 400, 1.1)
    m, dm, ddm = s.Md[:, 0, 0], s.dMd[:, 0, 0], s.ddMd[:, 0, 0]
    c, dc, k, dk = s.Cd[:, 0, 0], s.dCd[:, 0, 0], s.Kd[:, 0, 0], s.dKd[:, 0, 0]
    hi_32 = np.min((c - 0.5 * dm) / m)  # (32')
    lo_33 = np.max(np.where(dk > 0, dk / (2 * k - dc + ddm), 0.0))  # (33'), denominators > 0
    assert np.all(2 * k - dc + ddm > 0)
    alphas = np.linspace(0.5 * lo_33, 1.5 * hi_32, 4001)
    lo, hi = alpha_bracket(s, "corrected", alphas)
    # (μ) may cap α below (32'); here it does not
    mu_ok = [np.all(k + a * c - a**2 * m - a * dm > 0) for a in (lo, hi)]
    assert all(mu_ok)
    step = alphas[1] - alphas[0]
    # the bracket is found on the α grid: exact to one grid step
    assert abs(lo - lo_33) <= step and abs(hi - hi_32) <= step
