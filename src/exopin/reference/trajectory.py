r"""The periodic gait reference θ_d(t): a C² interpolant of one cycle of samples, repeated.

The samples are given over the gait phase φ ∈ [0, 1] (percent / 100). The interpolant is scipy's
``CubicSpline(..., bc_type="periodic")`` on φ, so θ, dθ/dφ and d²θ/dφ² are continuous across the
cycle boundary, and the time derivatives are exact derivatives of the interpolant by the chain
rule, with φ = t / T:

.. math::

    θ_d(t) = s(t/T), \qquad \dot θ_d(t) = s'(t/T) / T, \qquad \ddot θ_d(t) = s''(t/T) / T^2.

Before fitting, a table that holds both the 0 % and the 100 % rows (the same instant of two
successive cycles) is made periodic by removing the linear drift between them: the samples at
phase φ are shifted by (½ − φ)·(θ_100 − θ_0), so that both end rows become their mean and every
slope of the data is kept. In measured data the two rows differ (by up to 0.4° in Schwartz 2008 at
the Free speed, 1° at VeryFast, 1.9° of hip adduction in crouch2.mot); replacing only the two end
rows by their mean would kink the slope there and put a spike into θ̈_d. A table without a 100 %
row is closed by repeating its first row one cycle later.

Optionally (``harmonics=H``) the periodic samples are first replaced by their least-squares
Fourier series of H harmonics, the usual low-pass of gait analysis. The named ``second`` reference
(OpenSim's crouch2.mot) uses H = 10: its cycle does not join smoothly in velocity (hip flexion
falls at 0.5°/% into the 100 % row and is flat after the 0 % row), and an exact C² interpolant
turns that kink into a 50 rad/s² spike at heel strike whose inverse dynamics need 200 N·m at the
hip, beyond the actuator; ten harmonics stay within 0.15° of every sample and need 89 N·m.

The patient's intent θ_h is the therapist's θ_d with a phase lag and a smaller amplitude at some
joints (docs/method/patient.md#patient-intent): :meth:`GaitTrajectory.shifted` and
:meth:`GaitTrajectory.scaled` give such copies, exactly (no refitting):
θ_h(t) = c + g ⊙ (θ_d(t − lag) − c), with c the cycle mean.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence

import numpy as np
from scipy.interpolate import CubicSpline, PPoly

from exopin.errors import TrajectoryError

DEFAULT_PERIOD = 1.1
"""Default gait period T [s] (one cycle of natural walking, docs/method/metrics.md)."""


def _check_period(period: float) -> float:
    try:
        value = float(period)
    except (TypeError, ValueError):
        value = float("nan")
    if not np.isfinite(value) or value <= 0.0:
        raise TrajectoryError(
            f"gait period {period!r}: the period T must be a positive, finite number of seconds "
            f"(for example {DEFAULT_PERIOD})"
        )
    return value


def _fourier_smooth(
    knots_p: np.ndarray, knots_d: np.ndarray, harmonics: int, name: str
) -> np.ndarray:
    """Replace periodic samples (last = first, one cycle later) by their H-harmonic LSQ fit."""
    phase = (knots_p[:-1] - knots_p[0]) / 100.0
    if harmonics < 1 or len(phase) < 2 * harmonics + 1:
        raise TrajectoryError(
            f"{name or 'gait reference'}: {harmonics} harmonics need at least "
            f"{2 * harmonics + 1} samples per cycle (there are {len(phase)}) and H >= 1"
        )
    k = np.arange(1, harmonics + 1)
    basis = np.hstack(
        [
            np.ones((len(phase), 1)),
            np.cos(2 * np.pi * np.outer(phase, k)),
            np.sin(2 * np.pi * np.outer(phase, k)),
        ]
    )
    coef, *_ = np.linalg.lstsq(basis, knots_d[:-1], rcond=None)
    fitted = basis @ coef
    return np.vstack([fitted, fitted[:1]])


class GaitTrajectory:
    """A smooth T-periodic joint trajectory θ_d(t) for n named joints.

    Attributes:
        joint_names: the joints, in order (n of them).
        period: the gait period T [s].
        name: where the reference comes from (``"natural"``, a path...).
        percent: the sample phases as given [% of the cycle], shape (m,).
        degrees: the samples as given [deg], shape (m, n).
        knots_percent: the phases the spline interpolates [%], shape (m',), first + 100 = last.
        knots_degrees: the periodic (blended) samples it interpolates [deg], shape (m', n).
    """

    def __init__(
        self,
        percent: Sequence[float] | np.ndarray,
        degrees: Sequence[Sequence[float]] | np.ndarray,
        joint_names: Sequence[str],
        period: float = DEFAULT_PERIOD,
        *,
        name: str = "",
        harmonics: int | None = None,
    ):
        """Fit the periodic interpolant.

        Args:
            percent: sample phases [%], shape (m,), strictly increasing, within 0..100.
            degrees: samples [deg], shape (m, n).
            joint_names: n distinct joint names.
            period: gait period T [s].
            name: a label for messages and plots.
            harmonics: None interpolates the (periodic) samples exactly; an integer H first
                replaces them by their least-squares Fourier series of H harmonics, a low-pass
                that removes measurement kinks (see the module docstring).

        Raises:
            TrajectoryError: for inconsistent shapes, non-finite samples, a non-increasing phase,
                a phase outside 0..100, fewer than two distinct phases or a bad period.
        """
        percent = np.array(percent, dtype=float)
        degrees = np.array(degrees, dtype=float)
        self.joint_names = tuple(joint_names)
        self.name = name
        if not self.joint_names or len(set(self.joint_names)) != len(self.joint_names):
            raise TrajectoryError(f"joint names {self.joint_names!r}: give n >= 1 distinct names")
        self.period = _check_period(period)
        n = len(self.joint_names)
        if degrees.ndim != 2 or degrees.shape != (percent.shape[0], n) or percent.ndim != 1:
            raise TrajectoryError(
                f"{name or 'gait reference'}: samples of shape {degrees.shape} and phases of shape "
                f"{percent.shape} for {n} joints; give phases (m,) and samples (m, {n})"
            )
        if not (np.all(np.isfinite(percent)) and np.all(np.isfinite(degrees))):
            raise TrajectoryError(f"{name or 'gait reference'}: the samples must be finite")
        if np.any(np.diff(percent) <= 0) or percent[0] < 0 or percent[-1] > 100:
            raise TrajectoryError(
                f"{name or 'gait reference'}: the phases must increase strictly within 0..100 %"
            )
        knots_p, knots_d = percent.copy(), degrees.copy()
        if np.isclose(percent[-1] - percent[0], 100.0, rtol=0.0, atol=1e-9):
            # Remove the linear drift between the 0 % and 100 % rows: both ends become their
            # mean and every slope is kept (replacing only the end rows would put a kink in
            # the slope there, and a spike in θ̈_d where the drift is large, as in crouch2.mot).
            drift = degrees[-1] - degrees[0]
            knots_d = degrees - np.outer((percent - percent[0]) / 100.0 - 0.5, drift)
            knots_p[-1] = knots_p[0] + 100.0
        else:
            knots_p = np.append(knots_p, knots_p[0] + 100.0)
            knots_d = np.vstack([knots_d, knots_d[:1]])
        if harmonics is not None:
            knots_d = _fourier_smooth(knots_p, knots_d, int(harmonics), name)
        if len(knots_p) < 3:
            raise TrajectoryError(
                f"{name or 'gait reference'}: only one distinct phase in the cycle; give samples "
                "at two or more phases"
            )
        for array in (percent, degrees, knots_p, knots_d):
            array.setflags(write=False)
        self.percent, self.degrees = percent, degrees
        self.knots_percent, self.knots_degrees = knots_p, knots_d
        spline = CubicSpline(
            knots_p / 100.0, np.deg2rad(knots_d), bc_type="periodic", extrapolate="periodic"
        )
        self._mean = spline.integrate(knots_p[0] / 100.0, knots_p[0] / 100.0 + 1.0)
        # s, s' and s'' side by side in one piecewise polynomial: one call per evaluation
        pieces = [np.pad(spline.derivative(k).c, ((k, 0), (0, 0), (0, 0))) for k in range(3)]
        self._s012 = PPoly(np.concatenate(pieces, axis=2), spline.x, extrapolate="periodic")
        self._lag_phase = 0.0
        self._gains = np.ones(n)
        self._scaled = False

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    @property
    def lag(self) -> float:
        """Phase lag of this copy [s] (θ(t) = θ_source(t − lag)); its fraction of T is kept."""
        return self._lag_phase * self.period

    @property
    def gains(self) -> np.ndarray:
        """Amplitude gain per joint about the cycle mean [-], shape (n,)."""
        return self._gains.copy()

    @property
    def mean(self) -> np.ndarray:
        """Cycle mean c = (1/T)∫θ dt over one period [rad], shape (n,)."""
        return self._mean.copy()

    def phase(self, t: float | np.ndarray) -> float | np.ndarray:
        """Gait-clock phase φ = (t mod T)/T ∈ [0, 1) [-] (unchanged by :meth:`shifted`)."""
        phi = np.mod(np.asarray(t, dtype=float), self.period) / self.period
        phi = np.where(phi >= 1.0, 0.0, phi)
        return float(phi) if phi.ndim == 0 else phi

    def evaluate(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return θ_d [rad], θ̇_d [rad/s] and θ̈_d [rad/s²] at time(s) t [s].

        Any real t is allowed: the cycle repeats for t ≥ T and for t < 0.

        Args:
            t: a scalar time, or an array of shape (k,).

        Returns:
            ``(q, qd, qdd)``, each of shape (n,) for a scalar t and (k, n) for t of shape (k,).
        """
        s012 = self._s012(np.asarray(t, dtype=float) / self.period - self._lag_phase)
        n = len(self.joint_names)
        q = s012[..., :n]
        qd = s012[..., n : 2 * n] / self.period
        qdd = s012[..., 2 * n :] / self.period**2
        if self._scaled:
            q = self._mean + self._gains * (q - self._mean)
            qd = self._gains * qd
            qdd = self._gains * qdd
        return q, qd, qdd

    def _copy(self) -> GaitTrajectory:
        other = copy.copy(self)
        other._gains = self._gains.copy()
        return other

    def with_period(self, period: float) -> GaitTrajectory:
        """Return the same cycle with period ``period`` [s] (the lag keeps its fraction of T).

        Raises:
            TrajectoryError: if the period is not positive and finite.
        """
        other = self._copy()
        other.period = _check_period(period)
        return other

    def shifted(self, lag: float) -> GaitTrajectory:
        """Return the copy θ(t − lag): a positive ``lag`` [s] is late (a patient who lags).

        Lags add up. The lag is stored as a fraction of the period, so :meth:`with_period`
        scales it with T.
        """
        lag = float(lag)
        if not np.isfinite(lag):
            raise TrajectoryError(f"phase lag {lag!r}: give a finite number of seconds")
        other = self._copy()
        other._lag_phase = self._lag_phase + lag / self.period
        return other

    def scaled(self, gains: float | Sequence[float] | Mapping[str, float]) -> GaitTrajectory:
        """Return the copy c + g ⊙ (θ − c) about the cycle mean c (θ̇, θ̈ scale by g).

        Args:
            gains: one gain for every joint, one per joint (in :attr:`joint_names` order), or a
                dict ``{joint: gain}`` (joints not named keep gain 1). Gains must be finite and
                ≥ 0; they multiply the gains of this copy.

        Raises:
            TrajectoryError: for a wrong count, an unknown joint or a negative/non-finite gain.
        """
        if isinstance(gains, Mapping):
            unknown = [j for j in gains if j not in self.joint_names]
            if unknown:
                raise TrajectoryError(
                    f"gains for unknown joints {unknown}; joints: " + ", ".join(self.joint_names)
                )
            try:
                g = np.array([float(gains.get(j, 1.0)) for j in self.joint_names])
            except (TypeError, ValueError):
                raise TrajectoryError(f"amplitude gains {dict(gains)!r}: give numbers") from None
        else:
            try:
                g = np.array(gains, dtype=float)
            except (TypeError, ValueError):
                raise TrajectoryError(f"amplitude gains {gains!r}: give numbers") from None
            if g.ndim == 0:
                g = np.full(self.n, float(g))
            elif g.shape != (self.n,):
                raise TrajectoryError(
                    f"amplitude gains of shape {g.shape} for {self.n} joints; give one gain, or "
                    f"one per joint ({', '.join(self.joint_names)})"
                )
        if not np.all(np.isfinite(g)) or np.any(g < 0):
            raise TrajectoryError(f"amplitude gains {g.tolist()}: each must be finite and >= 0")
        other = self._copy()
        other._gains = self._gains * g
        other._scaled = bool(np.any(other._gains != 1.0))
        return other

    def __repr__(self) -> str:
        extra = ""
        if self._lag_phase:
            extra += f", lag={self.lag:g} s"
        if self._scaled:
            extra += f", gains={self._gains.tolist()}"
        return (
            f"GaitTrajectory({self.name!r}, joints={list(self.joint_names)}, "
            f"period={self.period:g} s, {len(self.percent)} samples{extra})"
        )
