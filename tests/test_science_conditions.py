r"""The Theorem-2 conditions against hand-built matrices, closed forms and the documented defaults.

Written for the mutants of ``exopin.impedance.conditions`` that the older tests let through
(``docs/mutation.md``): the documented default margins, the sign convention of a ⪯ condition's
margin (−λ_max, not −λ_min), the printed eq 37 (``lyapunov_rate(form="paper")``) at a point
computed on paper and against the discrepancy the module docstring states, and the α bracket's
non-strict thresholds (a bound exactly 0 is met) and its documented default candidates. Every
sample here is an :class:`ImpedanceSamples` built by hand (one instant, scalars that are exact in
binary floating point), so each expected value is a sum of a few exact numbers.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import random_spd_coefficients

import exopin.impedance.settings as impedance_config
from exopin.impedance.conditions import (
    Margins,
    alpha_bracket,
    condition_margins,
    lyapunov_rate,
)
from exopin.impedance.profiles import ImpedanceProfile, ImpedanceSamples, PeriodicMatrixProfile
from exopin.impedance.settings import DesignSettings

FIELDS = ImpedanceSamples._fields  # Md, dMd, ddMd, Cd, dCd, Kd, dKd


def hand_samples(n: int = 1, **values) -> ImpedanceSamples:
    """One instant of an n-joint impedance; fields not given are zero (n×n matrices or scalars)."""
    out = {}
    for name in FIELDS:
        v = np.asarray(values.get(name, 0.0), dtype=float)
        out[name] = (v * np.eye(n) if v.ndim == 0 else v).reshape(1, n, n)
    return ImpedanceSamples(**out)


def rotation(deg: float) -> np.ndarray:
    a = np.deg2rad(deg)
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


# --- documented defaults ---------------------------------------------------------------------


def test_default_margins_are_the_values_documented_in_the_impedance_table_schema():
    # the [impedance.margins] table of exopin.impedance.settings's schema documents the defaults
    # a configuration without that table gets (DesignSettings uses Margins()): read them there
    doc = impedance_config.__doc__
    table = doc[doc.index("[impedance.margins]") : doc.index("[impedance.bounds]")]
    documented = {k: float(v) for k, v in re.findall(r"(eps_32|eps_33|mu_min) = ([0-9.]+)", table)}
    assert documented == {"eps_32": 0.5, "eps_33": 5.0, "mu_min": 5.0}
    for margins in (Margins(), DesignSettings().margins):
        assert (margins.eps_32, margins.eps_33, margins.mu_min) == (
            documented["eps_32"],
            documented["eps_33"],
            documented["mu_min"],
        )


# --- the signed margins ----------------------------------------------------------------------


def test_margin_of_a_negative_semidefinite_condition_is_minus_its_largest_eigenvalue():
    # constant 2-joint impedance with distinct eigenvalues, rotated 30° so that the matrices are
    # full: M = I, C = Q diag(20, 30) Qᵀ, K = Q diag(200, 300) Qᵀ, α = 5. By hand:
    #   (32') αM − C      = Q diag(−15, −25) Qᵀ      → margin −λ_max = 15  (not 25)
    #   (33') −2αK        = Q diag(−2000, −3000) Qᵀ  → margin 2000         (not 3000)
    #   (μ)   K + αC − α²M = Q diag(275, 425) Qᵀ      → margin λ_min = 275
    # and the printed (32), (33) coincide with these when M_d is constant.
    q = rotation(30.0)
    s = hand_samples(
        2, Md=np.eye(2), Cd=q @ np.diag([20.0, 30.0]) @ q.T, Kd=q @ np.diag([200.0, 300.0]) @ q.T
    )
    corr = condition_margins(s, 5.0, "corrected")
    paper = condition_margins(s, 5.0, "paper")
    # entries ≤ 3000 rotated by Q: rounding could reach ~1e-12 absolute (~1e-13 relative;
    # measured 0); rel 1e-10 is far above that and 7e8× below the gap to the wrong eigenvalue
    # (10 of 15, 1000 of 2000)
    assert corr["32"][0] == pytest.approx(15.0, rel=1e-10)
    assert corr["33"][0] == pytest.approx(2000.0, rel=1e-10)
    assert corr["mu"][0] == pytest.approx(275.0, rel=1e-10)
    assert paper["32"][0] == pytest.approx(15.0, rel=1e-10)
    assert paper["33"][0] == pytest.approx(2000.0, rel=1e-10)


def test_margin_sign_tells_which_eigenvalue_violates_a_condition():
    # (32') with C = diag(4, 6), M = I, α = 5: αM − C = diag(1, −1), one eigenvalue on each side
    # of 0, so (32') fails (margin −λ_max = −1), however negative the other eigenvalue is
    s = hand_samples(2, Md=np.eye(2), Cd=np.diag([4.0, 6.0]), Kd=np.diag([100.0, 100.0]))
    assert condition_margins(s, 5.0)["32"][0] == -1.0  # sums of exact binary numbers: exact


# --- the printed eq 37 -----------------------------------------------------------------------

# one instant of a scalar impedance, every value exact in binary, α = 3 [1/s]
POINT = dict(Md=2.0, dMd=3.0, ddMd=5.0, Cd=17.0, dCd=7.0, Kd=13.0, dKd=11.0)
ALPHA = 3.0


def test_printed_lyapunov_rate_at_a_point_computed_by_hand():
    # eq 37 as printed (kept as form="paper"), by hand at POINT:
    #   ė² coefficient  Ṁ + αM − C                              = 3 + 6 − 17              = −8
    #   e² coefficient  (α²/2 + α)Ṁ − α/2 M̈ + α/2 Ċ + K̇/2 − αK = 22.5 − 7.5 + 10.5 + 5.5 − 39
    #                                                            = −8
    s = hand_samples(**POINT)
    rate = lambda e, de: lyapunov_rate([[e]], [[de]], s, ALPHA, "paper")[0]  # noqa: E731
    # every product and sum here is exact in binary floating point: equality is exact
    assert rate(0.0, 1.0) == -8.0
    assert rate(1.0, 0.0) == -8.0
    assert rate(2.0, 1.0) == 4.0 * -8.0 + -8.0


def test_corrected_lyapunov_rate_at_the_same_point_computed_by_hand():
    #   ė² coefficient  ½Ṁ + αM − C                 = 1.5 + 6 − 17            = −9.5
    #   e² coefficient  ½(K̇ + αĊ − αM̈ − 2αK)       = ½(11 + 21 − 15 − 78)    = −30.5
    s = hand_samples(**POINT)
    rate = lambda e, de: lyapunov_rate([[e]], [[de]], s, ALPHA, "corrected")[0]  # noqa: E731
    assert rate(0.0, 1.0) == -9.5  # exact in binary, as above
    assert rate(1.0, 0.0) == -30.5


def test_printed_rate_differs_from_the_true_one_by_the_discrepancy_the_docstring_states():
    # module docstring: eq 37 is off from the true V̇ by −½[ėᵀṀ_d ė + (α²+2α) eᵀṀ_d e], i.e.
    # printed − true = +½[ėᵀṀ_d ė + (α²+2α) eᵀṀ_d e] (the true V̇ is checked against finite
    # differences of V in tests/test_impedance_conditions.py); on a varying 2-joint profile
    rng = np.random.default_rng(4)
    profile = ImpedanceProfile(
        PeriodicMatrixProfile(random_spd_coefficients(rng, 8, 2, 0.6, 0.6), "M_d"),
        PeriodicMatrixProfile(random_spd_coefficients(rng, 8, 2, 8.0, 1.5), "C_d"),
        PeriodicMatrixProfile(random_spd_coefficients(rng, 8, 2, 120.0, 4.0), "K_d"),
        ("a", "b"),
    )
    s = profile.evaluate_phase(np.linspace(0, 1, 37), 0.9)
    e, de = rng.standard_normal((37, 2)), rng.standard_normal((37, 2))
    for alpha in (0.7, 3.0):
        diff = lyapunov_rate(e, de, s, alpha, "paper") - lyapunov_rate(e, de, s, alpha, "corrected")
        quad = lambda x, m: np.einsum("ki,kij,kj->k", x, m, x)  # noqa: E731
        expected = 0.5 * (quad(de, s.dMd) + (alpha**2 + 2 * alpha) * quad(e, s.dMd))
        scale = np.abs(lyapunov_rate(e, de, s, alpha, "paper")).max()
        # two rates of size ~2e3–5e3 subtracted: measured 1.5e-16 of the scale (rounding);
        # 1e-12 leaves ~7000× while a wrong coefficient (α/2 ↔ 2α, α²/2 ↔ α²...) is off by
        # O(1) of the discrepancy, itself 0.039 and 0.094 of the scale (measured)
        np.testing.assert_allclose(diff, expected, atol=1e-12 * scale)
        assert np.abs(expected).max() > 1e-2 * scale  # the discrepancy is not negligible here


# --- the α bracket ---------------------------------------------------------------------------


def test_alpha_bracket_keeps_a_candidate_where_the_32_bound_is_exactly_zero():
    # M = 1, C = 4, K = 10 (constant): the (32') bound α·1 − 4 is exactly 0 at α = 4, +1 at 5;
    # (33') −2αK < 0 and (μ) 10 + 4α − α² ≥ 5 > 0 on all three candidates. "≤ 0" is the bound
    # (docs/method/impedance.md#bounds-on-alpha: α ≤ (λ_min(C) − ½λ_max(Ṁ))/λ_max(M) = 4), so
    # α = 4 is in, α = 5 out.
    s = hand_samples(Md=1.0, Cd=4.0, Kd=10.0)
    assert alpha_bracket(s, "corrected", [1.0, 4.0, 5.0]) == (1.0, 4.0)
    assert alpha_bracket(s, "paper", [1.0, 4.0, 5.0]) == (1.0, 4.0)


def test_alpha_bracket_keeps_a_candidate_where_the_mu_bound_is_exactly_zero():
    # M = 1, Ṁ = 2, C = 3.5, K = 1: the (μ) lower bound K + αC − α²M − αṀ is
    #   α = 1: 1 + 3.5 − 1 − 2 = 1.5,   α = 2: 1 + 7 − 4 − 4 = 0 (exactly),   α = 3: −3.5;
    # (32') ½Ṁ + αM − C = α − 2.5 < 0 for α = 1, 2 (and > 0 at 3); (33') −2αK < 0.
    # μ ⪰ 0 is met with equality at α = 2, so the bracket is (1, 2).
    s = hand_samples(Md=1.0, dMd=2.0, Cd=3.5, Kd=1.0)
    assert alpha_bracket(s, "corrected", [1.0, 2.0, 3.0]) == (1.0, 2.0)


def test_alpha_bracket_default_candidates_are_400_log_spaced_values_from_1e_minus_3_to_1e4():
    # a 1-joint profile (the eigenvalue bounds are then exact) whose closed-form bracket
    # [lo_33, hi_32] (tests/test_impedance_conditions.py) lies inside [1e-3, 1e4]: with the
    # documented default candidates the bracket is the first and last of them inside it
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
    hi_32 = np.min((c - 0.5 * dm) / m)
    lo_33 = np.max(np.where(dk > 0, dk / (2 * k - dc + ddm), 0.0))
    documented = 10.0 ** (-3.0 + 7.0 * np.arange(400) / 399.0)
    inside = documented[(documented >= lo_33) & (documented <= hi_32)]
    # neither closed form is within 1e-6 (relative) of a candidate, so rounding cannot move a
    # candidate across it (the grid step is 4 %)
    gap = np.min(np.abs(np.log(documented[:, None] / np.array([lo_33, hi_32])[None, :])))
    assert gap > 1e-6
    assert len(inside) > 10  # a bracket well inside the default range
    lo, hi = alpha_bracket(s, "corrected")
    # the same values up to logspace's rounding (≤ a few ulp): rel 1e-12
    assert lo == pytest.approx(inside[0], rel=1e-12)
    assert hi == pytest.approx(inside[-1], rel=1e-12)
