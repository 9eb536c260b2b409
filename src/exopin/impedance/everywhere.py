r"""The Theorem-2 conditions proven at every instant of the period, not at samples.

Each profile is a periodic cubic B-spline of the phase on uniform knots, so on every knot span
M_d, C_d, K_d are cubic polynomials of φ, their time derivatives quadratics and M̈_d a line. For a
fixed α every condition matrix — (32') ½Ṁ_d + αM_d − C_d, (33') K̇_d + αĊ_d − αM̈_d − 2αK_d, (μ)
K_d + αC_d − α²M_d − αṀ_d — is therefore, on each span, a matrix polynomial of degree at most 3
in the local variable u ∈ [0, 1]:

.. math::

    G(u) = \sum_{j=0}^{3} b_j(u)\, G_j, \qquad b_j(u) = \binom{3}{j} u^j (1-u)^{3-j},

with Bernstein coefficient matrices G_j. The weights b_j(u) are non-negative and sum to one, so
G(u) is a convex combination of the G_j: λ_max(G(u)) ≤ max_j λ_max(G_j) and
λ_min(G(u)) ≥ min_j λ_min(G_j) for every u of the span (the convex-hull property). If every
coefficient matrix meets a condition's margin, the condition holds with that margin at every
instant — a proof, where a grid only samples. The G_j of a span come exactly from the matrix at
four phases of it (a fixed 4×4 change of basis), so they are linear in the design's spline
coefficients.

The bound is conservative by O(h²) for a span of width h; splitting every span into ``s`` equal
parts (subdivision) tightens it, and :func:`prove_everywhere` doubles ``s`` until the margins are
proven or ``max_subdivisions`` is reached. Why not sums of squares: the Bernstein form needs no
extra solver, is exact for the piecewise-cubic profiles exopin uses, and its certificate is a
list of eigenvalues anyone can recompute (docs/method/certificate.md#for-every-instant).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exopin.errors import ConfigError
from exopin.impedance.conditions import CONDITIONS, Margins, condition_matrices
from exopin.impedance.profiles import ImpedanceProfile

__all__ = [
    "METHOD",
    "TO_BERNSTEIN",
    "Everywhere",
    "bernstein_coefficients",
    "bernstein_rows",
    "prove_everywhere",
    "span_nodes",
]

#: The short name of the method, recorded in designs (``certificate_method``).
METHOD = "bernstein-subdivision"

#: Local nodes of a span where the matrices are sampled: u = 0, 1/3, 2/3, 1.
_NODES = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0])


def _to_bernstein(values: np.ndarray) -> np.ndarray:
    """Bernstein coefficients (…, 4, n, n) of cubics from their values at :data:`_NODES`.

    The end coefficients are the end values; the inner ones, the inverse of b_j(u_i), written in
    differences from an end so that a constant stays exactly constant (a margin met exactly on
    the grid is then met exactly here too).
    """
    v0, v1, v2, v3 = (values[..., i, :, :] for i in range(4))
    b1 = v0 + (18.0 * (v1 - v0) - 9.0 * (v2 - v0) + 2.0 * (v3 - v0)) / 6.0
    b2 = v3 + (18.0 * (v2 - v3) - 9.0 * (v1 - v3) + 2.0 * (v0 - v3)) / 6.0
    return np.stack([v0, b1, b2, v3], axis=-3)


#: The map from a span's values at :data:`_NODES` to its Bernstein coefficients (the same as
#: :func:`_to_bernstein`, as a matrix: B = TO_BERNSTEIN @ V).
TO_BERNSTEIN = np.array(
    [
        [1.0, 0.0, 0.0, 0.0],
        [-5.0 / 6.0, 3.0, -1.5, 1.0 / 3.0],
        [1.0 / 3.0, -1.5, 3.0, -5.0 / 6.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
)


def span_nodes(n_basis: int) -> np.ndarray:
    """The four phases of :data:`_NODES` on each of the ``n_basis`` uniform knot spans, (4m,)."""
    return (np.arange(n_basis)[:, None] + _NODES[None, :]).ravel() / n_basis


def bernstein_rows(n_basis: int) -> np.ndarray:
    """(4m, 4m): values at :func:`span_nodes` → each span's Bernstein coefficients, span-major.

    Applied to the rows of a basis matrix it gives the design SDP its constraints for every
    instant: a condition imposed on these rows holds on each span's coefficient matrices.
    """
    return np.kron(np.eye(n_basis), TO_BERNSTEIN)


@dataclass(frozen=True)
class Everywhere:
    """Lower bounds of the corrected conditions' margins valid at every phase of the cycle.

    Attributes:
        margin_32, margin_33, margin_mu: bounds of −λ_max of (32') and (33') and of λ_min of (μ)
            over the whole period (each at most the true worst margin).
        phase_32, phase_33, phase_mu: the start of the sub-span where each bound is attained.
        subdivisions: parts per knot span used (1 = the spans themselves).
        spans: sub-spans checked.
        proven: every bound meets the required margin, so the conditions hold for all t.
    """

    margin_32: float
    margin_33: float
    margin_mu: float
    phase_32: float
    phase_33: float
    phase_mu: float
    subdivisions: int
    spans: int
    proven: bool


def _breakpoints(profile: ImpedanceProfile) -> np.ndarray:
    """The phases in [0, 1] where any of the three splines changes polynomial piece."""
    points = [np.arange(p.n_basis + 1) / p.n_basis for p in (profile.M_d, profile.C_d, profile.K_d)]
    return np.unique(np.concatenate(points))


def bernstein_coefficients(
    profile: ImpedanceProfile, period: float, alpha: float, subdivisions: int = 1
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The Bernstein coefficient matrices of every corrected condition on every sub-span.

    Args:
        profile: the impedance.
        period: gait period T [s] (the time derivatives scale with 1/T and 1/T²).
        alpha: α [1/s].
        subdivisions: equal parts per knot span.

    Returns:
        The sub-spans' start phases (S,), and per condition key (``"32"``, ``"33"``, ``"mu"``)
        the coefficients, shape (S, 4, n, n): condition(φ) on sub-span i is Σ_j b_j(u) G[i, j].
    """
    if int(subdivisions) != subdivisions or subdivisions < 1:
        raise ConfigError(f"subdivisions must be a positive integer, got {subdivisions!r}")
    edges = _breakpoints(profile)
    fractions = np.arange(int(subdivisions) + 1) / int(subdivisions)
    parts = edges[:-1, None] + np.diff(edges)[:, None] * fractions[None, :]
    starts, ends = parts[:, :-1].ravel(), parts[:, 1:].ravel()
    # Four phases per sub-span, strictly inside the span's closure: the polynomial piece there.
    phases = starts[:, None] + (ends - starts)[:, None] * _NODES[None, :]
    samples = profile.evaluate_phase(np.clip(phases.ravel(), 0.0, np.nextafter(1.0, 0.0)), period)
    mats = condition_matrices(samples, alpha, "corrected")
    n = profile.n
    out = {}
    for cond in CONDITIONS["corrected"]:
        values = mats[cond.key].reshape(len(starts), 4, n, n)
        out[cond.key] = _to_bernstein(values)
    return starts, out


def _bounds(profile, period, alpha, subdivisions):
    starts, coef = bernstein_coefficients(profile, period, alpha, subdivisions)
    bounds = {}
    for cond in CONDITIONS["corrected"]:
        eig = np.linalg.eigvalsh(coef[cond.key])  # (S, 4, n)
        if cond.sense == "nsd":
            per_span = -eig[..., -1].max(axis=1)
        else:
            per_span = eig[..., 0].min(axis=1)
        worst = int(np.argmin(per_span))
        bounds[cond.key] = (float(per_span[worst]), float(starts[worst]))
    return bounds, len(starts)


def prove_everywhere(
    profile: ImpedanceProfile,
    period: float,
    alpha: float,
    margins: Margins | None = None,
    max_subdivisions: int = 64,
) -> Everywhere:
    """Bound the corrected conditions' margins over the whole period; refine until proven.

    Starting from the knot spans, every span is split in two until each bound meets its required
    margin (proven) or ``max_subdivisions`` parts per span are reached (not proven: the bounds
    returned are those of the finest subdivision; the condition may still hold between samples,
    but it is not proven).

    Args:
        profile: the impedance.
        period: gait period T [s].
        alpha: α [1/s].
        margins: the margins required (default :class:`Margins`).
        max_subdivisions: the finest subdivision tried, parts per knot span.
    """
    margins = Margins() if margins is None else margins
    need = {"32": margins.eps_32, "33": margins.eps_33, "mu": margins.mu_min}
    s = 1
    while True:
        bounds, spans = _bounds(profile, period, alpha, s)
        proven = all(bounds[k][0] >= need[k] for k in need)
        if proven or s >= max_subdivisions:
            break
        s *= 2
    return Everywhere(
        bounds["32"][0], bounds["33"][0], bounds["mu"][0],
        bounds["32"][1], bounds["33"][1], bounds["mu"][1],
        s, spans, proven,
    )  # fmt: skip
