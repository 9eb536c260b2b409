r"""Smooth periodic impedance profiles M_d(φ), C_d(φ), K_d(φ) of the gait phase.

See docs/method/impedance.md#smooth-periodic-profiles.

Each profile is an n×n symmetric matrix function of the gait phase φ = (t mod T)/T ∈ [0, 1),
written as a uniform periodic cubic B-spline with matrix coefficients:

.. math::

    X(φ) = \sum_{j=0}^{m-1} B_j(φ)\, X_j, \qquad X_j = X_j^T \in \mathbb{R}^{n×n},

with B_j the periodic cubic B-spline on the knots j/m (scipy's :class:`~scipy.interpolate.BSpline`
evaluates it and its derivatives). A cubic spline is C², as Theorem 2 needs for M_d (M̈_d appears
in (33)) and more than the C¹ that C_d and K_d need. Three properties of the basis are used
throughout exopin:

- *Exact derivatives.* dX/dφ and d²X/dφ² are splines of degree 2 and 1 whose coefficients are
  differences of the X_j; time derivatives follow by the chain rule, Ẋ = X'(φ)/T and
  Ẍ = X''(φ)/T², so a profile's certificate holds for one gait period T only.
- *Convex hull.* The B_j are non-negative and sum to one, so X(φ) is a convex combination of the
  X_j: bounds a I ⪯ X_j ⪯ b I on the coefficients hold for X(φ) at every phase, not only on a grid.
- *Exact cycle mean.* Each periodic B_j integrates to 1/m over the cycle, so the mean of X over
  one cycle is the mean of its coefficients.

The design (:mod:`exopin.impedance.design`) uses :func:`bspline_basis`: the profile values on a grid
are a linear map of the coefficients, which is what makes the Theorem-2 conditions LMIs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import BSpline

from exopin.errors import ImpedanceError

#: Degree of the B-spline basis (cubic: M_d is C²).
DEGREE = 3

#: Name of the basis in saved files.
BASIS_NAME = "uniform-periodic-cubic-bspline"

_SYMMETRY_RTOL = 1e-9


def _knots(n_basis: int) -> np.ndarray:
    """Knot vector of the uniform periodic cubic B-spline with ``n_basis`` functions on [0, 1)."""
    return np.arange(-DEGREE, n_basis + DEGREE + 1, dtype=float) / n_basis


def _fold(n_basis: int) -> np.ndarray:
    """Matrix (m+3, m) mapping the m periodic coefficients to the m+3 of the extended spline."""
    fold = np.zeros((n_basis + DEGREE, n_basis))
    fold[np.arange(n_basis + DEGREE), np.arange(n_basis + DEGREE) % n_basis] = 1.0
    return fold


def _check_n_basis(n_basis: int) -> None:
    if int(n_basis) != n_basis or n_basis < DEGREE + 1:
        raise ImpedanceError(
            f"a periodic cubic B-spline profile needs at least {DEGREE + 1} basis functions "
            f"(knots), got {n_basis}: use knots >= {DEGREE + 1}"
        )


def bspline_basis(n_basis: int, phase: ArrayLike, nu: int = 0) -> np.ndarray:
    """Values of the periodic basis functions (or their phase derivatives) at the given phases.

    Args:
        n_basis: number m of basis functions (uniform knots j/m).
        phase: gait phases φ (any real; taken modulo 1), shape (k,).
        nu: derivative order with respect to φ (0, 1 or 2).

    Returns:
        Array (k, m): entry (i, j) is d^ν B_j/dφ^ν at phase[i].
    """
    _check_n_basis(n_basis)
    phase = np.mod(np.asarray(phase, dtype=float).ravel(), 1.0)
    spline = BSpline(_knots(n_basis), _fold(n_basis), DEGREE, extrapolate="periodic")
    return spline(phase, nu=nu)


def coefficient_phase(j: int, n_basis: int) -> float:
    """The phase where the j-th periodic basis function peaks (its knot span's centre)."""
    return ((j - 1) % n_basis) / n_basis


def _check_symmetric(values: np.ndarray, name: str) -> np.ndarray:
    """Return the symmetric part of ``values`` (..., n, n); raise if it is not symmetric."""
    if values.ndim < 2 or values.shape[-1] != values.shape[-2]:
        raise ImpedanceError(f"{name} must be square n×n matrices, got shape {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ImpedanceError(f"{name} contains NaN or infinite entries")
    asym = np.abs(values - np.swapaxes(values, -1, -2)).max(initial=0.0)
    scale = max(np.abs(values).max(initial=0.0), 1.0)
    if asym > _SYMMETRY_RTOL * scale:
        raise ImpedanceError(
            f"{name} is not symmetric (largest |X - X^T| = {asym:.3g}): impedance matrices must "
            "be symmetric; give X_ij = X_ji"
        )
    return 0.5 * (values + np.swapaxes(values, -1, -2))


class PeriodicMatrixProfile:
    """An n×n symmetric matrix function of the gait phase, a periodic cubic B-spline.

    Args:
        coefficients: the matrix coefficients X_j, shape (m, n, n), each symmetric; m ≥ 4.
        name: a label for messages (``"K_d"``...).
    """

    def __init__(self, coefficients: ArrayLike, name: str = "X"):
        coef = np.array(coefficients, dtype=float)
        if coef.ndim != 3:
            raise ImpedanceError(f"{name} coefficients must have shape (m, n, n), got {coef.shape}")
        _check_n_basis(coef.shape[0])
        coef = _check_symmetric(coef, f"{name} coefficients")
        coef.setflags(write=False)
        self._coef = coef
        self.name = name
        m, n, _ = coef.shape
        extended = coef[np.arange(m + DEGREE) % m].reshape(m + DEGREE, n * n)
        spline = BSpline(_knots(m), extended, DEGREE, extrapolate="periodic")
        self._splines = (spline, spline.derivative(1), spline.derivative(2))

    @classmethod
    def constant(cls, matrix: ArrayLike, n_basis: int = DEGREE + 1, name: str = "X"):
        """A constant profile (every coefficient equal): its derivatives are exactly zero."""
        value = np.asarray(matrix, dtype=float)
        if value.ndim != 2:
            raise ImpedanceError(f"{name} must be an n×n matrix, got shape {value.shape}")
        return cls(np.broadcast_to(value, (n_basis, *value.shape)), name=name)

    @classmethod
    def fit(cls, phase: ArrayLike, values: ArrayLike, n_basis: int, name: str = "X"):
        """Least-squares spline fit of sampled symmetric matrices (k, n, n) at phases (k,)."""
        values = _check_symmetric(np.asarray(values, dtype=float), name)
        basis = bspline_basis(n_basis, phase)
        k, n, _ = values.shape
        coef, *_ = np.linalg.lstsq(basis, values.reshape(k, n * n), rcond=None)
        return cls(coef.reshape(n_basis, n, n), name=name)

    @property
    def coefficients(self) -> np.ndarray:
        """The coefficients X_j, shape (m, n, n) (read-only)."""
        return self._coef

    @property
    def n(self) -> int:
        """Matrix size n (number of joints)."""
        return self._coef.shape[1]

    @property
    def n_basis(self) -> int:
        """Number m of basis functions."""
        return self._coef.shape[0]

    @property
    def is_constant(self) -> bool:
        """True when every coefficient is the same matrix (then X' = X'' = 0 exactly)."""
        return bool(np.all(self._coef == self._coef[0]))

    def __call__(self, phase: ArrayLike, nu: int = 0) -> np.ndarray:
        """d^ν X/dφ^ν at the phases (taken modulo 1), shape (k, n, n)."""
        if nu not in (0, 1, 2):
            raise ImpedanceError(f"derivative order must be 0, 1 or 2, got {nu}")
        phase = np.mod(np.asarray(phase, dtype=float).ravel(), 1.0)
        flat = self._splines[nu](phase)
        return flat.reshape(len(phase), self.n, self.n)

    def at_time(self, t: ArrayLike, period: float, nu: int = 0) -> np.ndarray:
        """d^ν X/dt^ν at times t [s] for gait period T [s]: X^(ν)(φ)/T^ν, shape (k, n, n)."""
        period = _check_period(period)
        t = np.asarray(t, dtype=float).ravel()
        return self(t / period, nu) / period**nu

    def mean(self) -> np.ndarray:
        """Mean of X over one gait cycle (exact: the mean of the coefficients), shape (n, n)."""
        return self._coef.mean(axis=0)


def _check_period(period: float) -> float:
    if not np.isfinite(period) or period <= 0.0:
        raise ImpedanceError(f"the gait period must be a positive number of seconds, got {period}")
    return float(period)


class ImpedanceSamples(NamedTuple):
    """Impedance matrices and their time derivatives at k instants, each of shape (k, n, n).

    Units: M_d [kg·m²], C_d [N·m·s/rad], K_d [N·m/rad]; the derivatives per second.
    """

    Md: np.ndarray
    dMd: np.ndarray
    ddMd: np.ndarray
    Cd: np.ndarray
    dCd: np.ndarray
    Kd: np.ndarray
    dKd: np.ndarray


@dataclass(frozen=True)
class ImpedanceProfile:
    """The variable impedance of eq 31: M_d(φ), C_d(φ), K_d(φ) for named joints.

    Attributes:
        M_d: desired inertia [kg·m²].
        C_d: desired damping [N·m·s/rad].
        K_d: desired stiffness [N·m/rad].
        joint_names: the joints, in the order of the matrices' rows.
    """

    M_d: PeriodicMatrixProfile
    C_d: PeriodicMatrixProfile
    K_d: PeriodicMatrixProfile
    joint_names: tuple[str, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "joint_names", tuple(str(j) for j in self.joint_names))
        sizes = {self.M_d.n, self.C_d.n, self.K_d.n}
        if len(sizes) != 1:
            raise ImpedanceError(
                f"M_d, C_d and K_d must have the same size, got {self.M_d.n}, {self.C_d.n}, "
                f"{self.K_d.n}"
            )
        if len(self.joint_names) != self.M_d.n or len(set(self.joint_names)) != self.M_d.n:
            raise ImpedanceError(
                f"the profile is {self.M_d.n}×{self.M_d.n} but the joint names are "
                f"{list(self.joint_names)}: give one distinct name per row"
            )

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.M_d.n

    @classmethod
    def constant(
        cls, M_d: ArrayLike, C_d: ArrayLike, K_d: ArrayLike, joint_names: tuple[str, ...]
    ) -> ImpedanceProfile:
        """A fixed impedance (constant M_d, C_d, K_d) as a profile with zero derivatives."""
        return cls(
            PeriodicMatrixProfile.constant(M_d, name="M_d"),
            PeriodicMatrixProfile.constant(C_d, name="C_d"),
            PeriodicMatrixProfile.constant(K_d, name="K_d"),
            tuple(joint_names),
        )

    def cycle_mean(self) -> ImpedanceProfile:
        """The fixed impedance whose matrices are the cycle means of this one (for ASTSM)."""
        return ImpedanceProfile.constant(
            self.M_d.mean(), self.C_d.mean(), self.K_d.mean(), self.joint_names
        )

    def evaluate_phase(self, phase: ArrayLike, period: float) -> ImpedanceSamples:
        """The matrices and their *time* derivatives (for gait period T [s]) at the phases."""
        period = _check_period(period)
        phase = np.asarray(phase, dtype=float).ravel()
        return ImpedanceSamples(
            Md=self.M_d(phase),
            dMd=self.M_d(phase, 1) / period,
            ddMd=self.M_d(phase, 2) / period**2,
            Cd=self.C_d(phase),
            dCd=self.C_d(phase, 1) / period,
            Kd=self.K_d(phase),
            dKd=self.K_d(phase, 1) / period,
        )

    def evaluate(self, t: ArrayLike, period: float) -> ImpedanceSamples:
        """The matrices and their time derivatives at times t [s], phase φ = (t mod T)/T.

        Vectorised: call it once on a whole control grid.

        Args:
            t: times [s], shape (k,).
            period: gait period T [s].

        Returns:
            :class:`ImpedanceSamples` of arrays (k, n, n): Md, dMd, ddMd, Cd, dCd, Kd, dKd.
        """
        period = _check_period(period)
        return self.evaluate_phase(np.asarray(t, dtype=float).ravel() / period, period)
