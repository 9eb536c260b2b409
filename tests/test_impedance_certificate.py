import numpy as np
import pytest
from scipy.linalg import expm

from exopin.impedance import (
    ImpedanceProfile,
    Margins,
    PeriodicMatrixProfile,
    certify,
    condition_margins,
    floquet_radius,
    monodromy,
)
from exopin.impedance.certificate import best_alpha, dense_phase

NAMES = ("a", "b")


@pytest.mark.parametrize(
    ("m", "c", "k"),
    [
        (np.diag([1.2, 0.7]), np.array([[20.0, 2.0], [2.0, 9.0]]), np.diag([300.0, 90.0])),
        # stiff: C_d/M_d = 6000 1/s, where a fixed 2000-step explicit RK4 would diverge
        (np.diag([0.05, 1.0]), np.diag([300.0, 10.0]), np.diag([1000.0, 100.0])),
    ],
)
def test_floquet_of_a_constant_system_is_exp_of_its_eigenvalues(m, c, k):
    profile = ImpedanceProfile.constant(m, c, k, NAMES)
    period = 1.1
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(m, k), -np.linalg.solve(m, c)]])
    exact = expm(a * period)
    phi = monodromy(profile, period, steps=2000)
    # RK4's truncation at 2000 steps: measured 2.4e-10 (first case) and 1e-12 (stiff) of the
    # largest entry; 1e-9 leaves 4×, and an integrator that diverged would be off by ≫ 1.
    np.testing.assert_allclose(phi, exact, atol=1e-9 * np.abs(exact).max())
    multipliers = np.exp(np.linalg.eigvals(a) * period)
    radius = floquet_radius(profile, period)
    # measured 1.7e-11 and 9e-13 relative; 1e-6 is far below any stability question (ρ vs 1)
    assert radius == pytest.approx(np.abs(multipliers).max(), rel=1e-6)


def test_rk4_monodromy_agrees_with_solve_ivp_for_a_varying_profile():
    rng = np.random.default_rng(2)

    def spd(base, amp):
        out = np.empty((8, 2, 2))
        for j in range(8):
            x = amp * rng.standard_normal((2, 2))
            out[j] = base * np.eye(2) + x @ x.T
        return out

    profile = ImpedanceProfile(
        PeriodicMatrixProfile(spd(1.0, 0.3)),
        PeriodicMatrixProfile(spd(8.0, 1.0)),
        PeriodicMatrixProfile(spd(150.0, 3.0)),
        NAMES,
    )
    fast = monodromy(profile, 1.1, steps=2000)
    ref = monodromy(profile, 1.1, method="solve_ivp")
    # measured 2.7e-9 of the largest entry (both integrators' truncation); 1e-7 leaves 37×
    np.testing.assert_allclose(fast, ref, atol=1e-7 * np.abs(ref).max())


def test_floquet_finds_parametric_resonance_that_the_corrected_conditions_reject():
    # K_d(t) = K0 (1 + 0.8 cos 2πφ) with √(K0/M) = π/T (first Mathieu tongue), light damping
    period, m, n_basis = 1.0, 1.0, 40
    k0 = (np.pi / period) ** 2 * m
    phase = np.arange(n_basis) / n_basis
    k_d = PeriodicMatrixProfile.fit(
        phase, (k0 * (1 + 0.8 * np.cos(2 * np.pi * phase)))[:, None, None], n_basis
    )
    profile = ImpedanceProfile(
        PeriodicMatrixProfile.constant([[m]]), PeriodicMatrixProfile.constant([[0.2]]), k_d, ("j",)
    )
    radius = floquet_radius(profile, period)
    assert radius > 1.0  # unstable: 1 is the boundary itself (measured 1.68)
    # the corrected conditions are a proof of stability: no α may satisfy them
    samples = profile.evaluate_phase(dense_phase(50), period)
    # margins of 1e-6: as close to the bare conditions (> 0) as the check allows
    _, score = best_alpha(samples, Margins(1e-6, 1e-6, 1e-6))
    assert score < 0.0  # the sign is the verdict (measured −7.6e6)
    cert = certify(profile, period, 1.0, grid=50)
    assert not cert.certified and not cert.floquet_ok
    assert any("Floquet" in f for f in cert.failures())


def test_certificate_rejects_a_violation_between_design_grid_points():
    # a narrow stiffness bump that lies entirely between two nodes of a 50-point design grid
    grid, n_basis, period, alpha = 50, 500, 1.1, 8.0
    k = np.full(n_basis, 300.0)
    # coefficient j peaks at phase (j - 1)/m: put it half-way between nodes 10/50 and 11/50
    j = int(round((10.5 / grid) * n_basis)) + 1
    k[j] += 150.0
    profile = ImpedanceProfile(
        PeriodicMatrixProfile.constant([[1.0]], n_basis),
        PeriodicMatrixProfile.constant([[30.0]], n_basis),
        PeriodicMatrixProfile(k[:, None, None]),
        ("knee",),
    )
    margins = Margins()
    nodes = profile.evaluate_phase(np.arange(grid) / grid, period)
    on_nodes = condition_margins(nodes, alpha)
    # on the nodes every condition holds with the default margins (measured 22, 4800 and 476
    # against 0.5, 5 and 5): the bump is invisible there
    assert on_nodes["32"].min() >= margins.eps_32
    assert on_nodes["33"].min() >= margins.eps_33
    assert on_nodes["mu"].min() >= margins.mu_min
    cert = certify(profile, period, alpha, margins, grid=grid, dense_factor=10)
    assert cert.margin_33 < margins.eps_33  # measured −2.9e4: violated, not merely thin
    assert 10 / grid < cert.phase_33 < 11 / grid  # between the two nodes (measured 0.208)
    assert not cert.lmi_ok and not cert.certified
    assert "(33')" in " ".join(cert.failures())


def test_certificate_figures_match_the_conditions_on_the_dense_grid():
    profile = ImpedanceProfile.constant(np.eye(2), 20 * np.eye(2), 200 * np.eye(2), NAMES)
    cert = certify(profile, 1.1, 5.0, grid=20)
    # constant: (32') = αM − C = −15 I, (33') = −2αK = −2000 I, μ = K + αC − α²M = 275 I
    # (pytest.approx's default rel 1e-6 here: measured ≤ 4.5e-13 off, rounding only)
    assert cert.margin_32 == pytest.approx(15.0)
    assert cert.margin_33 == pytest.approx(2000.0)
    assert cert.margin_mu == pytest.approx(275.0)
    assert cert.paper_margin_32 == pytest.approx(15.0)
    assert cert.min_eig == pytest.approx({"M_d": 1.0, "C_d": 20.0, "K_d": 200.0})
    # ρ < 1 is the stability verdict itself (measured 1.7e-5)
    assert cert.n_dense == 200 and cert.certified and cert.floquet_radius < 1.0
    with pytest.raises(Exception, match="dense_factor"):
        certify(profile, 1.1, 5.0, grid=20, dense_factor=5)
