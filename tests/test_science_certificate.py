r"""The certificate's verdicts at their thresholds, its report, and the α search vs closed forms.

Written for the mutants of ``exopin.impedance.certificate`` that the older tests let through
(``docs/mutation.md``):

- each verdict exactly at its threshold: a margin equal to its requirement is met ("each must
  reach the required margin"), a Floquet radius of exactly 1 is not stability (multipliers on
  the unit circle are marginal, not asymptotic, stability), a profile with a zero eigenvalue is
  not positive definite, one with λ_min = 0.5 is;
- what ``failures()`` and ``summary()`` say (which condition, which verdict);
- the documented default design grid (200 points, as the ``[impedance]`` table's ``grid``);
- :func:`best_alpha` against the closed-form optimum of a constant scalar impedance, against an
  independent dense check (:func:`condition_margins`) on a brute-force α scan, and at the index
  boundaries of its refinement (optimum left or right of the best scan point, best scan point
  first or last).

The constant impedance used throughout, M = 0.5 I, C = 20 I, K = 200 I at α = 5 1/s, has by
hand (32') αM − C = −17.5 I, (33') −2αK = −2000 I, (μ) K + αC − α²M = 287.5 I.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from conftest import random_spd_coefficients

from exopin.impedance import (
    ImpedanceProfile,
    Margins,
    PeriodicMatrixProfile,
    certify,
    condition_margins,
)
from exopin.impedance.certificate import best_alpha, dense_phase
from exopin.impedance.profiles import ImpedanceSamples
from exopin.impedance.settings import DesignSettings

PERIOD, ALPHA = 1.1, 5.0
PROFILE = ImpedanceProfile.constant(0.5 * np.eye(2), 20 * np.eye(2), 200 * np.eye(2), ("a", "b"))
#: condition key → (its Margins field, its Certificate field)
FIELD = {
    "32": ("eps_32", "margin_32"),
    "33": ("eps_33", "margin_33"),
    "mu": ("mu_min", "margin_mu"),
}
#: the label and formula a failure names (the module docstring of exopin.impedance.conditions)
LABEL = {"32": "(32') ½Ṁ_d + αM_d − C_d", "33": "(33') K̇_d + αĊ_d − αM̈_d − 2αK_d",
         "mu": "(μ) K_d + αC_d − α²M_d − αṀ_d"}  # fmt: skip


@pytest.fixture(scope="module")
def base():
    """The certificate of PROFILE with the default margins (certified)."""
    cert = certify(PROFILE, PERIOD, ALPHA)
    assert cert.certified  # the premise of every test below
    return cert


def with_required(base, **required):
    """PROFILE certified again with other required margins (same Floquet radius)."""
    return certify(PROFILE, PERIOD, ALPHA, Margins(**required), floquet=base.floquet_radius)


# --- verdicts at their thresholds ------------------------------------------------------------


def test_hand_computed_margins_of_the_constant_impedance(base):
    # the closed forms of the module docstring above; pytest.approx's default rel 1e-6 (the
    # spline of equal coefficients reproduces them to an ulp: measured ≤ 3.4e-16 relative off)
    assert base.margin_32 == pytest.approx(17.5)
    assert base.margin_33 == pytest.approx(2000.0)
    assert base.margin_mu == pytest.approx(287.5)
    assert base.min_eig == pytest.approx({"M_d": 0.5, "C_d": 20.0, "K_d": 200.0})


@pytest.mark.parametrize("key", ["32", "33", "mu"])
def test_margin_exactly_equal_to_its_requirement_is_met(base, key):
    # require exactly the margin the certificate measured (the same computation, so the same
    # float): ⪯ −ε I and ⪰ μ_min I hold with equality, so the condition is met
    field, attr = FIELD[key]
    margin = getattr(base, attr)
    exact = with_required(base, **{field: margin})
    assert getattr(exact, attr) == margin
    assert exact.lmi_ok and exact.certified and exact.failures() == []


@pytest.mark.parametrize("key", ["32", "33", "mu"])
def test_margin_one_ulp_below_its_requirement_fails_and_is_named(base, key):
    field, attr = FIELD[key]
    above = with_required(base, **{field: float(np.nextafter(getattr(base, attr), np.inf))})
    assert not above.lmi_ok and not above.certified
    failures = above.failures()
    assert len(failures) == 1 and failures[0].startswith(LABEL[key] + " misses its margin")


def test_paper_margin_exactly_equal_to_its_requirement_is_met(base):
    # M_d constant: the printed (32) Ṁ_d + αM_d − C_d is the corrected (32') here
    margin = base.paper_margin_32
    exact = with_required(base, eps_32=margin)
    assert exact.paper_margin_32 == margin and exact.paper_ok
    assert "(paper conditions fail)" not in exact.summary()
    above = with_required(base, eps_32=float(np.nextafter(margin, np.inf)))
    assert not above.paper_ok and "(paper conditions fail)" in above.summary()


def test_floquet_radius_of_exactly_one_is_not_stability(base):
    # ρ = 1 is a multiplier on the unit circle (e.g. an undamped oscillator): bounded, but not the
    # asymptotic stability the certificate claims; the conditions all hold here
    marginal = certify(PROFILE, PERIOD, ALPHA, floquet=1.0)
    assert marginal.lmi_ok and not marginal.floquet_ok and not marginal.certified
    assert [f.startswith("Floquet radius 1.000000") for f in marginal.failures()] == [True]
    inside = certify(PROFILE, PERIOD, ALPHA, floquet=float(np.nextafter(1.0, 0.0)))
    assert inside.floquet_ok and inside.certified


def test_inertia_below_one_is_still_positive_definite(base):
    # λ_min(M_d) = 0.5 kg·m² > 0: positive definite, nothing fails (the threshold is 0, not 1)
    assert base.min_eig["M_d"] == pytest.approx(0.5)  # default rel 1e-6; measured 3.4e-16 off
    assert base.certified and base.failures() == []


@pytest.mark.parametrize("value", [0.0, -1e-3])
def test_a_profile_with_a_nonpositive_eigenvalue_is_not_certified(base, value):
    # the conditions and the Floquet test may hold while K_d touches 0 at a phase (the conditions
    # bound combinations of M_d, C_d, K_d, not K_d itself): the certificate checks each profile
    touching = dataclasses.replace(base, min_eig={**base.min_eig, "K_d": value})
    assert touching.lmi_ok and touching.floquet_ok
    assert not touching.certified
    assert touching.failures() == [
        f"K_d is not positive definite at phase {base.min_eig_phase['K_d']:.3f}"
    ]
    assert touching.summary().splitlines()[0].endswith(": NOT CERTIFIED")


# --- the report ------------------------------------------------------------------------------


def test_summary_of_a_certified_profile(base):
    lines = base.summary().splitlines()
    assert lines[0] == "certificate at T = 1.1 s, α = 5 1/s (2000-point dense grid): CERTIFIED"
    # the phase where a constant margin binds is wherever rounding puts its minimum: any φ
    assert re.fullmatch(
        r"  paper \(32\) margin 17\.5 at φ = \d\.\d{3}, \(33\) margin 2000 at φ = \d\.\d{3}",
        lines[4],
    )
    assert lines[5] == "  λ_min: M_d 0.5, C_d 20, K_d 200"
    assert re.fullmatch(r"  Floquet spectral radius 0\.\d{6} \(stable\)", lines[6])
    # a constant profile: its Bernstein bounds are the margins themselves, proven at once
    assert lines[7] == (
        "  for every instant (bernstein-subdivision, 1 part(s) per knot span): (32') ≥ 17.5, "
        f"(33') ≥ 2000, (μ) ≥ {base.margin_mu:.4g}: PROVEN"
    )
    assert base.everywhere.margin_mu == base.margin_mu  # exactly: nothing lost to rounding


def test_summary_of_a_failing_profile(base):
    cert = certify(PROFILE, PERIOD, ALPHA, Margins(eps_32=100.0), floquet=1.5)
    lines = cert.summary().splitlines()
    assert lines[0].endswith("(2000-point dense grid): NOT CERTIFIED")
    assert lines[4].startswith("  paper (32) margin 17.5 at φ = ")
    assert lines[4].endswith("  (paper conditions fail)")
    assert lines[6] == "  Floquet spectral radius 1.500000 (UNSTABLE)"
    assert lines[7].endswith(": NOT PROVEN")  # (32') cannot reach a margin of 100 anywhere


# --- documented defaults ---------------------------------------------------------------------


def test_default_design_grid_is_the_documented_200_points():
    # the [impedance] table documents grid = 200 and dense_factor = 10 (DesignSettings): a
    # certificate without a grid is made on the 2000-point grid of that design
    settings = DesignSettings()
    assert (settings.grid, settings.dense_factor) == (200, 10)
    cert = certify(PROFILE, PERIOD, ALPHA)
    assert cert.n_dense == settings.grid * settings.dense_factor == 2000
    assert cert == certify(PROFILE, PERIOD, ALPHA, grid=200)


# --- the α search ----------------------------------------------------------------------------


def scalar_samples(m: float, c: float, k: float) -> ImpedanceSamples:
    """One instant of a constant 1-joint impedance (zero derivatives)."""
    z = np.zeros((1, 1, 1))
    v = lambda x: np.full((1, 1, 1), x)  # noqa: E731
    return ImpedanceSamples(Md=v(m), dMd=z, ddMd=z, Cd=v(c), dCd=z, Kd=v(k), dKd=z)


# M = 1, C = 20, K = 200 with margins (0.5, 5, 10): the normalised margins are
#   (32') (20 − α)/0.5 = 40 − 2α,  (33') 2·200α/5 = 80α,  (μ) (200 + 20α − α²)/10,
# and the largest of their minimum is where (32') meets (μ) (there (33') ≈ 470 does not bind):
#   α² − 40α + 200 = 0  →  α* = 20 − 10√2 ≈ 5.858,  score* = 40 − 2α* = 20√2 ≈ 28.28.
CLOSED = scalar_samples(1.0, 20.0, 200.0)
CLOSED_MARGINS = Margins(0.5, 5.0, 10.0)
ALPHA_STAR, SCORE_STAR = 20.0 - 10.0 * np.sqrt(2.0), 20.0 * np.sqrt(2.0)
# the refinement stops within xatol = 1e-3 in ln α: α to rel 2e-3 (2× that), and the score, whose
# slopes at α* are −2 and +0.83 per 1/s, to 2 · 5.86 · 2e-3 ≈ 0.024 (rel 1e-3 of 28.3);
# measured at most 2.2e-4 (α) and 3.7e-5 (score) relative over the four scans used below
ALPHA_REL, SCORE_REL = 2e-3, 1e-3


def normalised(alpha: float) -> float:
    """The closed form above, at α."""
    return min(40.0 - 2.0 * alpha, 80.0 * alpha, (200.0 + 20.0 * alpha - alpha**2) / 10.0)


def test_best_alpha_finds_the_closed_form_optimum_with_the_default_scan():
    alpha, score = best_alpha(CLOSED, CLOSED_MARGINS)
    assert alpha == pytest.approx(ALPHA_STAR, rel=ALPHA_REL)
    assert score == pytest.approx(SCORE_STAR, rel=SCORE_REL)
    assert score == pytest.approx(normalised(alpha), rel=1e-12)  # rounding of 3 terms


@pytest.mark.parametrize(
    "alphas",
    [
        pytest.param([1.0, 4.0, 8.0, 64.0], id="optimum-right-of-best-scan-point"),  # best: 4
        pytest.param([1.0, 7.0, 16.0, 64.0], id="optimum-left-of-best-scan-point"),  # best: 7
        pytest.param([5.0, 50.0, 500.0], id="best-scan-point-is-the-first"),
    ],
)
def test_best_alpha_refines_between_the_neighbours_of_the_best_scan_point(alphas):
    # the optimum α* ≈ 5.86 lies between the best scan point and one of its neighbours: the
    # refinement must search on that side (scan values: 21.9, 26.4, 24, <0 / 21.9, 26, 8, <0 /
    # 27.5, <0, <0, all below score* ≈ 28.28 by more than 0.7)
    scan = max(normalised(a) for a in alphas)
    assert scan < SCORE_STAR - 0.7
    alpha, score = best_alpha(CLOSED, CLOSED_MARGINS, np.array(alphas))
    assert alpha == pytest.approx(ALPHA_STAR, rel=ALPHA_REL)
    assert score == pytest.approx(SCORE_STAR, rel=SCORE_REL)


def test_best_alpha_when_the_best_scan_point_is_the_last():
    # scores rise over the whole scan (α* ≈ 5.86 > 4.5): the refinement is bounded by the last
    # two points, and the answer is never worse than the scan's best, (4.5, 26.975)
    alphas = np.array([0.5, 1.0, 2.0, 4.5])
    alpha, score = best_alpha(CLOSED, CLOSED_MARGINS, alphas)
    assert 2.0 <= alpha <= 4.5
    assert score >= normalised(4.5) == 26.975
    assert score == pytest.approx(normalised(alpha), rel=1e-12)  # rounding of 3 terms


def test_best_alpha_matches_a_brute_force_scan_of_the_dense_check():
    # a varying 2-joint profile; the normalised margin is computed independently from
    # condition_margins (the certificate's dense eigenvalue check) on 2001 α in [1e-2, 1e3]
    rng = np.random.default_rng(0)
    profile = ImpedanceProfile(
        PeriodicMatrixProfile(random_spd_coefficients(rng, 8, 2, 0.6, 0.4), "M_d"),
        PeriodicMatrixProfile(random_spd_coefficients(rng, 8, 2, 25.0, 1.5), "C_d"),
        PeriodicMatrixProfile(random_spd_coefficients(rng, 8, 2, 200.0, 3.0), "K_d"),
        ("a", "b"),
    )
    samples = profile.evaluate_phase(dense_phase(20), PERIOD)
    margins = Margins(0.5, 5.0, 20.0)

    def dense(a):
        c = condition_margins(samples, a)
        return min(c["32"].min() / 0.5, c["33"].min() / 5.0, c["mu"].min() / 20.0)

    alpha, score = best_alpha(samples, margins)
    # the same eigenvalues by another path: rounding only (measured 0; 1e-10 allows for a
    # different BLAS summation order)
    assert score == pytest.approx(dense(alpha), rel=1e-10)
    brute = max(dense(a) for a in np.geomspace(1e-2, 1e3, 2001))
    # the maximum is smooth ((μ) binds alone, at α ≈ 9.97). The brute-force scan (steps of
    # 0.58 % in α) misses it by 3.1e-6 (relative, measured); best_alpha's refinement misses it
    # by 1.1e-8 (measured against a Brent run to xatol 1e-10). So best_alpha must not fall below
    # the brute force by more than 1e-6 (90× its own miss), nor exceed it by more than 1e-4
    # (30× the brute force's miss)
    assert brute * (1 - 1e-6) <= score <= brute * (1 + 1e-4)
    assert 17.0 < score and certify(profile, PERIOD, alpha, margins, grid=20).certified
