r"""The certificate of a profile, independent of the solver: a dense check and the Floquet test.

*Dense check.* The continuous profile is evaluated on a grid at least 10× finer than the design
grid; for each condition the worst eigenvalue over the cycle and the phase where it occurs are
reported, for the corrected set (which decides) and for the paper's (for comparison).

*Floquet test (exact).* With τ_e = 0 the impedance dynamics are the T-periodic linear system

.. math::

    \dot x = A(t) x, \qquad x = \begin{bmatrix} e \\ \dot e \end{bmatrix}, \qquad
    A(t) = \begin{bmatrix} 0 & I \\ -M_d^{-1}K_d & -M_d^{-1}C_d \end{bmatrix},

asymptotically (indeed exponentially) stable if and only if every eigenvalue of the monodromy
matrix Φ(T) (the state-transition matrix over one period) has modulus < 1. Φ(T) is integrated by
fixed-step RK4 on the certification grid, or by :func:`scipy.integrate.solve_ivp` for
cross-checks (:mod:`.floquet`).

*For every instant* (:mod:`.everywhere`). The piecewise-cubic conditions are bounded on every
knot span by their Bernstein coefficients (the convex-hull property), spans subdivided until the
bounds meet the margins: a proof that the conditions hold at every t ∈ [0, T], which the dense
grid only samples.

"Certified" means the corrected conditions are proven with their margins for every instant and
hold on the dense grid, the profiles are positive definite there, and the Floquet radius is below
1 (docs/method/certificate.md#certified). The dense grid and the Floquet test stay as independent
confirmations; the three are reported side by side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from exopin.errors import ConfigError
from exopin.impedance.conditions import (
    CONDITIONS,
    Margins,
    check_conditions,
    coefficient_matrices,
    condition_margins,
)
from exopin.impedance.everywhere import METHOD, Everywhere, prove_everywhere
from exopin.impedance.floquet import floquet_radius
from exopin.impedance.profiles import ImpedanceProfile, ImpedanceSamples

#: The smallest ratio of certification grid to design grid.
MIN_DENSE_FACTOR = 10


@dataclass(frozen=True)
class Certificate:
    """The dense check and Floquet test of a profile at one period and one α.

    Margins are signed: −λ_max of a ⪯ condition, λ_min of (μ); each must reach the required
    margin. ``phase_*`` is the phase where the margin is smallest (where the condition binds).

    Attributes:
        period: gait period T [s]; alpha: α [1/s]; conditions: the set the design used.
        n_dense: points of the certification grid.
        required: the margins the certificate requires.
        margin_32, margin_33, margin_mu: corrected (32'), (33'), (μ) margins.
        phase_32, phase_33, phase_mu: phases where they bind.
        paper_margin_32, paper_margin_33, paper_phase_32, paper_phase_33: the printed (32), (33).
        min_eig: smallest eigenvalue of M_d, C_d, K_d over the cycle.
        min_eig_phase: phases where they occur.
        floquet_radius: spectral radius of the monodromy matrix.
        everywhere: bounds of the corrected margins valid at every instant (:mod:`.everywhere`).
    """

    period: float
    alpha: float
    conditions: str
    n_dense: int
    required: Margins
    margin_32: float
    phase_32: float
    margin_33: float
    phase_33: float
    margin_mu: float
    phase_mu: float
    paper_margin_32: float
    paper_phase_32: float
    paper_margin_33: float
    paper_phase_33: float
    min_eig: dict[str, float]
    min_eig_phase: dict[str, float]
    floquet_radius: float
    everywhere: Everywhere

    #: The short name of the method that proves the conditions for every instant.
    method = METHOD

    @property
    def certified_for_all_t(self) -> bool:
        """The corrected conditions are proven with their margins at every instant of the period."""
        return self.everywhere.proven

    @property
    def lmi_ok(self) -> bool:
        """The corrected conditions hold with their margins on the dense grid."""
        r = self.required
        return (
            self.margin_32 >= r.eps_32 and self.margin_33 >= r.eps_33 and self.margin_mu >= r.mu_min
        )

    @property
    def paper_ok(self) -> bool:
        """The paper's (32)–(33) hold with their margins on the dense grid."""
        return (
            self.paper_margin_32 >= self.required.eps_32
            and self.paper_margin_33 >= self.required.eps_33
        )

    @property
    def floquet_ok(self) -> bool:
        """Every Floquet multiplier lies inside the unit circle."""
        return self.floquet_radius < 1.0

    @property
    def certified(self) -> bool:
        """Proven for all t, met on the dense grid, positive definite, Floquet radius < 1."""
        return (
            self.certified_for_all_t
            and self.lmi_ok
            and self.floquet_ok
            and min(self.min_eig.values()) > 0.0
        )

    def failures(self) -> list[str]:
        """What fails, one sentence each (empty when certified)."""
        out = []
        r = self.required
        for cond, margin, need, phase in (
            (CONDITIONS["corrected"][0], self.margin_32, r.eps_32, self.phase_32),
            (CONDITIONS["corrected"][1], self.margin_33, r.eps_33, self.phase_33),
            (CONDITIONS["corrected"][2], self.margin_mu, r.mu_min, self.phase_mu),
        ):
            if not margin >= need:
                out.append(
                    f"{cond.label} {cond.formula} misses its margin at phase {phase:.3f} "
                    f"(margin {margin:.4g} < {need:.4g}, α = {self.alpha:.4g}, T = "
                    f"{self.period:.4g} s)"
                )
        for name, value in self.min_eig.items():
            if not value > 0.0:
                out.append(
                    f"{name} is not positive definite at phase {self.min_eig_phase[name]:.3f}"
                )
        if self.lmi_ok and not self.certified_for_all_t:
            e = self.everywhere
            out.append(
                "the corrected conditions are not proven between the grid points: the bounds for "
                f"every instant ((32') {e.margin_32:.4g}, (33') {e.margin_33:.4g}, (μ) "
                f"{e.margin_mu:.4g}, {e.subdivisions} parts per knot span) miss the margins "
                f"({r.eps_32:g}, {r.eps_33:g}, {r.mu_min:g})"
            )
        if not self.floquet_ok:
            out.append(
                f"Floquet radius {self.floquet_radius:.6f} ≥ 1 at T = {self.period:.4g} s: "
                "the impedance dynamics are unstable"
            )
        return out

    def summary(self) -> str:
        """A few lines for a report."""
        lines = [
            f"certificate at T = {self.period:.4g} s, α = {self.alpha:.4g} 1/s "
            f"({self.n_dense}-point dense grid): "
            + ("CERTIFIED" if self.certified else "NOT CERTIFIED"),
            f"  (32')  margin {self.margin_32:9.4g} N·m·s/rad   (need {self.required.eps_32:g})"
            f"  binds at φ = {self.phase_32:.3f}",
            f"  (33')  margin {self.margin_33:9.4g} N·m/(rad·s) (need {self.required.eps_33:g})"
            f"  binds at φ = {self.phase_33:.3f}",
            f"  (μ)    margin {self.margin_mu:9.4g} N·m/rad     (need {self.required.mu_min:g})"
            f"  binds at φ = {self.phase_mu:.3f}",
            f"  paper (32) margin {self.paper_margin_32:.4g} at φ = {self.paper_phase_32:.3f}, "
            f"(33) margin {self.paper_margin_33:.4g} at φ = {self.paper_phase_33:.3f}"
            + ("" if self.paper_ok else "  (paper conditions fail)"),
            "  λ_min: " + ", ".join(f"{k} {v:.4g}" for k, v in self.min_eig.items()),
            f"  Floquet spectral radius {self.floquet_radius:.6f}"
            + (" (stable)" if self.floquet_ok else " (UNSTABLE)"),
            f"  for every instant ({self.method}, {self.everywhere.subdivisions} part(s) per knot "
            f"span): (32') ≥ {self.everywhere.margin_32:.4g}, (33') ≥ "
            f"{self.everywhere.margin_33:.4g}, (μ) ≥ {self.everywhere.margin_mu:.4g}: "
            + ("PROVEN" if self.certified_for_all_t else "NOT PROVEN"),
        ]
        return "\n".join(lines)


def dense_phase(grid: int, dense_factor: int = MIN_DENSE_FACTOR) -> np.ndarray:
    """The certification grid: dense_factor × grid phases, the design grid among them."""
    if int(dense_factor) != dense_factor or dense_factor < MIN_DENSE_FACTOR:
        raise ConfigError(
            f"dense_factor must be an integer >= {MIN_DENSE_FACTOR}, got {dense_factor}"
        )
    k = int(grid) * int(dense_factor)
    return np.arange(k) / k


def _worst(margin: np.ndarray, phase: np.ndarray) -> tuple[float, float]:
    i = int(np.argmin(margin))
    return float(margin[i]), float(phase[i])


def certify(
    profile: ImpedanceProfile,
    period: float,
    alpha: float,
    margins: Margins | None = None,
    conditions: str = "corrected",
    grid: int = 200,
    dense_factor: int = MIN_DENSE_FACTOR,
    floquet_steps: int | None = None,
    floquet: float | None = None,
) -> Certificate:
    """Certify a profile at gait period T [s] and α [1/s] (the dense check and Floquet).

    Args:
        profile: the impedance.
        period: gait period T [s].
        alpha: α [1/s] of the conditions.
        margins: the required margins (default :class:`Margins`).
        conditions: the set the design used (recorded; the corrected set always decides).
        grid: the design grid size N.
        dense_factor: the certification grid has dense_factor × N points (≥ 10).
        floquet_steps: RK4 steps (default: the certification grid size).
        floquet: a Floquet radius already computed for this profile and period (it does not
            depend on α); computed when None.
    """
    check_conditions(conditions)
    margins = Margins() if margins is None else margins
    phase = dense_phase(grid, dense_factor)
    samples = profile.evaluate_phase(phase, period)
    corr = condition_margins(samples, alpha, "corrected")
    paper = condition_margins(samples, alpha, "paper")
    min_eig, min_phase = {}, {}
    for name, values in (("M_d", samples.Md), ("C_d", samples.Cd), ("K_d", samples.Kd)):
        min_eig[name], min_phase[name] = _worst(np.linalg.eigvalsh(values)[:, 0], phase)
    m32, p32 = _worst(corr["32"], phase)
    m33, p33 = _worst(corr["33"], phase)
    mmu, pmu = _worst(corr["mu"], phase)
    q32, r32 = _worst(paper["32"], phase)
    q33, r33 = _worst(paper["33"], phase)
    if floquet is None:
        floquet = floquet_radius(profile, period, floquet_steps or len(phase))
    everywhere = prove_everywhere(profile, period, alpha, margins)
    return Certificate(
        float(period), float(alpha), conditions, len(phase), margins,
        m32, p32, m33, p33, mmu, pmu, q32, r32, q33, r33, min_eig, min_phase, float(floquet),
        everywhere,
    )  # fmt: skip


def _normalised_margin(
    parts: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]], alpha: float, margins: Margins
) -> float:
    worst = np.inf
    for cond in CONDITIONS["corrected"]:
        a0, a1, a2 = parts[cond.key]
        eig = np.linalg.eigvalsh(a0 + alpha * a1 + alpha**2 * a2)
        margin = -eig[:, -1] if cond.sense == "nsd" else eig[:, 0]
        worst = min(worst, float(margin.min()) / getattr(margins, cond.margin))
    return worst


def best_alpha(
    samples: ImpedanceSamples, margins: Margins, alphas: np.ndarray | None = None
) -> tuple[float, float]:
    """The α that maximises the smallest normalised corrected margin of a fixed profile.

    A log-spaced scan (by default 41 values of α from 1e-2 to 1e3 1/s: the Lyapunov decay rates
    a gait impedance can have, from a hundredth of the gait rate to the control rate) followed by
    a bounded Brent refinement (golden section with parabolic steps,
    :func:`scipy.optimize.minimize_scalar`) between the best scan point's neighbours.

    Returns:
        (α, its smallest normalised margin min_c margin_c/required_c: ≥ 1 means the conditions
        hold with their margins).
    """
    parts = {c.key: coefficient_matrices(samples, c) for c in CONDITIONS["corrected"]}
    alphas = np.logspace(-2, 3, 41) if alphas is None else np.asarray(alphas, dtype=float)
    scores = np.array([_normalised_margin(parts, a, margins) for a in alphas])
    i = int(np.argmax(scores))
    lo, hi = np.log(alphas[max(i - 1, 0)]), np.log(alphas[min(i + 1, len(alphas) - 1)])
    res = minimize_scalar(
        lambda x: -_normalised_margin(parts, float(np.exp(x)), margins),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-3},
    )
    if -res.fun > scores[i]:
        return float(np.exp(res.x)), float(-res.fun)
    return float(alphas[i]), float(scores[i])
