r"""The Theorem-2 stability conditions, as printed (32)–(33) and corrected (32')–(33')–(μ).

Impedance dynamics with τ_e = 0 (eq 31, e = θ_r − θ_d): M_d ë + C_d ė + K_d e = 0. The paper's
Lyapunov function (eq 34) is V = ½ yᵀM_d y + ½ eᵀμe with y = ė + αe and
μ = K_d + αC_d − α²M_d − αṀ_d. Differentiating along solutions, the cross terms in e and ė cancel
and (docs/method/impedance.md#derivation)

.. math::

    \dot V = \dot e^T(\tfrac12 \dot M_d + α M_d − C_d)\dot e
            + \tfrac12 e^T(\dot K_d + α\dot C_d − α\ddot M_d − 2αK_d)e .

So the conditions this V proves are, for all t (**the default, "corrected"**)::

    (32')  ½Ṁ_d + αM_d − C_d ⪯ −ε₃₂ I
    (33')  K̇_d + αĊ_d − αM̈_d − 2αK_d ⪯ −ε₃₃ I
    (μ)    K_d + αC_d − α²M_d − αṀ_d ⪰ μ_min I

**Departure from the printed paper:** its eq 36–37 carry algebra errors (eq 37 is off from the true
V̇ by −½[ėᵀṀ_d ė + (α²+2α) eᵀṀ_d e]), which yields the printed conditions, kept here as
``"paper"``::

    (32)   Ṁ_d + αM_d − C_d ⪯ −ε₃₂ I
    (33)   (α²+2α)Ṁ_d − αM̈_d + αĊ_d + K̇_d − 2αK_d ⪯ −ε₃₃ I

The printed (33) is also not dimensionally homogeneous (α² + 2α adds 1/s² to 1/s), so its verdict
depends on the unit of time; exopin evaluates it with t in seconds and α in 1/s.

Neither set implies the other over a cycle (docs/method/impedance.md#comparing-the-two-sets);
both are only sufficient, and the Floquet test of :mod:`exopin.impedance.certificate` is the
exact one. With constant M_d both sets reduce to
Kronander & Billard's (IEEE T-RO 2016): αM_d − C_d ⪯ 0 and K̇_d + αĊ_d − 2αK_d ⪯ 0.

Every condition is a polynomial in α with matrix coefficients that are linear in the profiles,
cond(α) = A₀ + αA₁ + α²A₂. Each is stored once, as a table of terms (:data:`CONDITIONS`), and that
table drives both the numerical checks here and the cvxpy constraints of the design.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from exopin.errors import ConfigError, ImpedanceError
from exopin.impedance.profiles import ImpedanceSamples

#: The two condition sets; "corrected" is the default.
CONDITION_SETS = ("corrected", "paper")


@dataclass(frozen=True)
class Term:
    """One term ``coeff · α^power · d^order X/dt^order`` of a condition matrix.

    Attributes:
        power: power of α (0, 1 or 2).
        coeff: constant factor.
        profile: ``"M"``, ``"C"`` or ``"K"``.
        order: time-derivative order (0, 1 or 2).
    """

    power: int
    coeff: float
    profile: str
    order: int

    @property
    def field(self) -> str:
        """The :class:`ImpedanceSamples` field this term reads."""
        return {0: "", 1: "d", 2: "dd"}[self.order] + self.profile + "d"


@dataclass(frozen=True)
class Condition:
    """One matrix inequality of Theorem 2.

    Attributes:
        key: short key (``"32"``, ``"33"``, ``"mu"``).
        label: the equation label, e.g. ``"(32')"``.
        sense: ``"nsd"`` (must be ⪯ −margin·I) or ``"psd"`` (must be ⪰ margin·I).
        margin: which :class:`Margins` field bounds it.
        formula: the matrix, for messages.
        terms: the terms of the matrix.
        relax: what a user can change when it binds.
    """

    key: str
    label: str
    sense: str
    margin: str
    formula: str
    terms: tuple[Term, ...]
    relax: str


_RELAX_32 = (
    "raise the damping C_d or lower the inertia M_d there, or let M_d grow more slowly "
    "(the bound α ≤ (λ_min(C_d) − ½λ_max(Ṁ_d))/λ_max(M_d) of (32') caps α)"
)
_RELAX_33 = (
    "make the stiffness K_d (or the damping C_d) rise more slowly or less there, raise its lowest "
    "value, or allow a larger deviation from the target (tolerance.K_d); (33') needs "
    "λ_max(K̇_d) ≤ α(2λ_min(K_d) − λ_max(Ċ_d) + λ_min(M̈_d)), and α is capped by (32')"
)
_RELAX_MU = "raise K_d or C_d, or lower M_d there (V must stay positive definite)"

#: The condition sets, as tables of terms (docs/method/impedance.md#the-corrected-conditions).
CONDITIONS: dict[str, tuple[Condition, ...]] = {
    "corrected": (
        Condition(
            "32", "(32')", "nsd", "eps_32", "½Ṁ_d + αM_d − C_d",
            (Term(0, 0.5, "M", 1), Term(1, 1.0, "M", 0), Term(0, -1.0, "C", 0)),
            _RELAX_32,
        ),
        Condition(
            "33", "(33')", "nsd", "eps_33", "K̇_d + αĊ_d − αM̈_d − 2αK_d",
            (Term(0, 1.0, "K", 1), Term(1, 1.0, "C", 1), Term(1, -1.0, "M", 2),
             Term(1, -2.0, "K", 0)),
            _RELAX_33,
        ),
        Condition(
            "mu", "(μ)", "psd", "mu_min", "K_d + αC_d − α²M_d − αṀ_d",
            (Term(0, 1.0, "K", 0), Term(1, 1.0, "C", 0), Term(2, -1.0, "M", 0),
             Term(1, -1.0, "M", 1)),
            _RELAX_MU,
        ),
    ),
    "paper": (
        Condition(
            "32", "(32)", "nsd", "eps_32", "Ṁ_d + αM_d − C_d",
            (Term(0, 1.0, "M", 1), Term(1, 1.0, "M", 0), Term(0, -1.0, "C", 0)),
            _RELAX_32,
        ),
        Condition(
            "33", "(33)", "nsd", "eps_33", "(α²+2α)Ṁ_d − αM̈_d + αĊ_d + K̇_d − 2αK_d",
            (Term(2, 1.0, "M", 1), Term(1, 2.0, "M", 1), Term(1, -1.0, "M", 2),
             Term(1, 1.0, "C", 1), Term(0, 1.0, "K", 1), Term(1, -2.0, "K", 0)),
            _RELAX_33,
        ),
    ),
}  # fmt: skip


def check_conditions(conditions: str) -> str:
    """Return ``conditions`` if it names a condition set, else raise ConfigError."""
    if conditions not in CONDITIONS:
        raise ConfigError(
            f"conditions must be one of {', '.join(CONDITION_SETS)}, got {conditions!r}"
        )
    return conditions


@dataclass(frozen=True)
class Margins:
    """The strictness margins of the conditions: "≤ 0" alone proves no convergence.

    See docs/method/impedance.md#the-corrected-conditions.

    Attributes:
        eps_32: ε of (32)/(32') [N·m·s/rad].
        eps_33: ε of (33)/(33') [N·m/(rad·s)].
        mu_min: μ_min of (μ) [N·m/rad].
    """

    eps_32: float = 0.5
    eps_33: float = 5.0
    mu_min: float = 5.0

    def __post_init__(self) -> None:
        for name in ("eps_32", "eps_33", "mu_min"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ImpedanceError(f"margin {name} must be a positive number, got {value}")

    def scaled(self, factor: float) -> Margins:
        """The margins multiplied by ``factor``."""
        return Margins(self.eps_32 * factor, self.eps_33 * factor, self.mu_min * factor)


def coefficient_matrices(
    samples: ImpedanceSamples, condition: Condition
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The matrices (A₀, A₁, A₂), each (k, n, n), with condition(α) = A₀ + αA₁ + α²A₂."""
    shape = samples.Md.shape
    parts = [np.zeros(shape), np.zeros(shape), np.zeros(shape)]
    for term in condition.terms:
        parts[term.power] = parts[term.power] + term.coeff * getattr(samples, term.field)
    return parts[0], parts[1], parts[2]


def condition_matrices(
    samples: ImpedanceSamples, alpha: float, conditions: str = "corrected"
) -> dict[str, np.ndarray]:
    """The condition matrices at each sample, keyed by condition key, each (k, n, n)."""
    out = {}
    for cond in CONDITIONS[check_conditions(conditions)]:
        a0, a1, a2 = coefficient_matrices(samples, cond)
        out[cond.key] = a0 + alpha * a1 + alpha**2 * a2
    return out


def condition_margins(
    samples: ImpedanceSamples, alpha: float, conditions: str = "corrected"
) -> dict[str, np.ndarray]:
    """Signed margin of each condition at each sample, shape (k,): positive where it holds.

    −λ_max for a ⪯ condition ((32), (33)), λ_min for a ⪰ one ((μ)). The condition holds with its
    margin where this value is at least the margin.
    """
    out = {}
    mats = condition_matrices(samples, alpha, conditions)
    for cond in CONDITIONS[conditions]:
        eig = np.linalg.eigvalsh(mats[cond.key])
        out[cond.key] = -eig[:, -1] if cond.sense == "nsd" else eig[:, 0]
    return out


def lyapunov(e: ArrayLike, de: ArrayLike, samples: ImpedanceSamples, alpha: float) -> np.ndarray:
    """V = ½ yᵀM_d y + ½ eᵀμe (eq 34), y = ė + αe, μ = K_d + αC_d − α²M_d − αṀ_d; shape (k,).

    Args:
        e: impedance deviations θ_r − θ_d [rad], shape (k, n).
        de: their rates [rad/s], shape (k, n).
        samples: the impedance at the same k instants.
        alpha: the constant α [1/s].
    """
    e, de = np.atleast_2d(e), np.atleast_2d(de)
    y = de + alpha * e
    mu = samples.Kd + alpha * samples.Cd - alpha**2 * samples.Md - alpha * samples.dMd
    return 0.5 * np.einsum("ki,kij,kj->k", y, samples.Md, y) + 0.5 * np.einsum(
        "ki,kij,kj->k", e, mu, e
    )


def lyapunov_rate(
    e: ArrayLike,
    de: ArrayLike,
    samples: ImpedanceSamples,
    alpha: float,
    form: str = "corrected",
) -> np.ndarray:
    """V̇ along solutions of M_d ë + C_d ė + K_d e = 0, shape (k,).

    ``form="corrected"`` is the derivation in docs/method/impedance.md#derivation (true along
    solutions); ``form="paper"`` is the printed eq 37, kept to show that it is not.
    """
    e, de = np.atleast_2d(e), np.atleast_2d(de)
    s = samples
    if form == "corrected":
        q_de = 0.5 * s.dMd + alpha * s.Md - s.Cd
        q_e = 0.5 * (s.dKd + alpha * s.dCd - alpha * s.ddMd - 2.0 * alpha * s.Kd)
    elif form == "paper":
        q_de = s.dMd + alpha * s.Md - s.Cd
        q_e = (alpha**2 / 2 + alpha) * s.dMd - alpha / 2 * s.ddMd
        q_e = q_e + alpha / 2 * s.dCd + s.dKd / 2 - alpha * s.Kd
    else:
        raise ConfigError(f"form must be 'corrected' or 'paper', got {form!r}")
    return np.einsum("ki,kij,kj->k", de, q_de, de) + np.einsum("ki,kij,kj->k", e, q_e, e)


def _scalar_bound_coefficients(samples: ImpedanceSamples, condition: Condition) -> np.ndarray:
    """Per-sample scalar polynomial g(α) = s₀ + s₁α + s₂α² that bounds the condition (k, 3).

    By Weyl's (triangle) inequality λ_max(ΣX_i) ≤ Σλ_max(X_i), so g ≤ 0 (⪯ conditions, for the
    margin-free condition) is sufficient; for the ⪰ condition (μ) g is a lower bound of λ_min
    and g ≥ 0 is sufficient. For (32') and (33') this is the bracket of
    docs/method/impedance.md#bounds-on-alpha.
    """
    k = samples.Md.shape[0]
    s = np.zeros((k, 3))
    for term in condition.terms:
        eig = np.linalg.eigvalsh(getattr(samples, term.field))
        lo, hi = eig[:, 0], eig[:, -1]
        c = term.coeff
        if condition.sense == "nsd":
            s[:, term.power] += c * (hi if c > 0 else lo)
        else:
            s[:, term.power] += c * (lo if c > 0 else hi)
    return s


def alpha_bracket(
    samples: ImpedanceSamples,
    conditions: str = "corrected",
    alphas: ArrayLike | None = None,
) -> tuple[float, float] | None:
    """The range of α for which the eigenvalue bounds certify the sampled profile.

    The bounds are those of docs/method/impedance.md#bounds-on-alpha.

    For the corrected set this is α ≤ min_t (λ_min(C_d) − ½λ_max(Ṁ_d))/λ_max(M_d) from (32')
    (eq 40 with its sign typo fixed) and λ_max(K̇_d) ≤ α(2λ_min(K_d) − λ_max(Ċ_d) + λ_min(M̈_d))
    from (33') (the corrected eq 42), plus the upper bound that (μ) > 0 implies. For the paper's
    set the same triangle inequality is applied to (32) and (33). These are sufficient
    conditions, and the design moves the profiles, so the bracket only guides the α search.

    Args:
        samples: the profile on a grid.
        conditions: ``"corrected"`` or ``"paper"``.
        alphas: candidate α values [1/s] (default: 400 log-spaced values in [1e-3, 1e4]).

    Returns:
        (α_lo, α_hi), the smallest and largest candidate that satisfies every bound at every
        sample, or None if none does.
    """
    alphas = np.logspace(-3, 4, 400) if alphas is None else np.asarray(alphas, dtype=float)
    ok = np.ones(alphas.shape, dtype=bool)
    powers = np.stack([np.ones_like(alphas), alphas, alphas**2])  # (3, a)
    for cond in CONDITIONS[check_conditions(conditions)]:
        g = _scalar_bound_coefficients(samples, cond) @ powers  # (k, a)
        ok &= np.all(g <= 0.0, axis=0) if cond.sense == "nsd" else np.all(g >= 0.0, axis=0)
    if not ok.any():
        return None
    return float(alphas[ok].min()), float(alphas[ok].max())
