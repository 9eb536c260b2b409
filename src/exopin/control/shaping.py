r"""What the closed loop does to the reference before a controller tracks it.

Two operations, both on (θ, θ̇, θ̈) together so that the derivatives stay those of the shaped
position (a controller's feed-forward θ̈_r must be the second derivative of the θ_r it tracks):

**Smooth start** (:class:`SmoothStart`). The run starts from the patient's measured posture
θ_m(0), not from θ_d(0): the reference is

.. math::

    θ_{ref}(t) = θ_d(t) + b(t)\,(θ_m(0) − θ_d(0)), \qquad
    b(t) = 1 − s(t/T_b), \quad s(τ) = 10τ^3 − 15τ^4 + 6τ^5 \ (0 ≤ τ ≤ 1),

with the quintic smoothstep s (C², ṡ = s̈ = 0 at both ends), so θ_ref(0) = θ_m(0),
θ̇_ref(0) = θ̇_d(0), θ̈_ref(0) = θ̈_d(0), and θ_ref = θ_d from t = T_b on. The initial tracking
error is then zero and no controller starts with an error-driven torque jump. The paper starts
its runs at θ(0) ≠ θ_d(0) with no blend; this is an addition
(docs/method/metrics.md#simulation-settings).

**Motion limits** (:class:`MotionLimits`). The reference is kept inside [θ_min, θ_max] (the
URDF's limits intersected with a clinical range of motion) by a C² soft clip: identity inside
[θ_min + w, θ_max − w] and, above θ_max − w (likewise below θ_min + w),

.. math::

    c(θ) = θ_{max} − w + w \tanh\!\big((θ − θ_{max} + w)/w\big),

so c' = sech²(u) and c'' = −2 sech²(u) tanh(u)/w are continuous at the band edge (c' = 1,
c'' = 0 there) and c < θ_max always. The derivatives are mapped by the chain rule:
θ̇_c = c'(θ)θ̇, θ̈_c = c'(θ)θ̈ + c''(θ)θ̇². Velocity limits are not imposed on the reference
(that would need a time warp of the gait); the supervisor reports the plant crossing them.
Inside the band the reference is returned unchanged, bit for bit.

Batches: both work on B runs at once. :meth:`SmoothStart.prepare` takes the B measured postures
(B, n) and θ_d(0) per run, and the grids are then (K, B, n); :meth:`SmoothStart.stack` gives each
run its own T_b. :meth:`MotionLimits.apply` works on a tick's (B, n) references and on (K, n) or
(K, B, n) grids; :meth:`MotionLimits.stack` gives each run its own limits and band. Everything is
element-wise, so each run is bit-identical to its member alone.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from exopin.errors import ConfigError

__all__ = ["MotionLimits", "SmoothStart", "smoothstep"]


def smoothstep(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The quintic smoothstep s(τ) on [0, 1] (clamped outside) and its first two derivatives."""
    x = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    s = x**3 * (10.0 + x * (-15.0 + 6.0 * x))
    ds = 30.0 * x**2 * (1.0 - x) ** 2
    dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)
    return s, ds, dds


class SmoothStart:
    """Blend the reference from the measured posture into the gait over T_b seconds.

    Args:
        duration: T_b [s], > 0.

    Call :meth:`prepare` at the start of a run, then :meth:`apply` at every tick k (or
    :meth:`apply_grid` once). One instance also blends B runs with one T_b: prepare it with
    (B, n) postures; :meth:`stack` gives each run its own T_b (``duration`` then (B, 1)).

    Attributes:
        batch: B for an instance made by :meth:`stack`, None otherwise.
        ticks: the ticks the blend lasts (a batch: the longest run's).
    """

    batch: int | None = None

    def __init__(self, duration: float):
        if not (np.isfinite(duration) and duration > 0.0):
            raise ConfigError(
                f"smooth start duration = {duration!r} s must be positive; use 0 in the "
                "configuration to switch the smooth start off"
            )
        self.duration = float(duration)
        self.ticks = 0
        self._b = np.zeros((0, 3))
        self._offset = np.zeros(0)
        self._mask = None  # a batch: (ticks, B, 1), whether the run's blend still acts

    @classmethod
    def stack(cls, members: Sequence[SmoothStart]) -> SmoothStart:
        """One blend for the runs of ``members``, each with its own T_b [s] (``duration`` (B, 1)).

        :meth:`prepare` then takes the runs' postures as (B, n); the grids are (K, B, n).
        """
        from exopin.control.base import check_members

        members = check_members(members, cls)
        new = cls(members[0].duration)
        new.batch = len(members)
        new.duration = np.array([[m.duration] for m in members])
        new._b = np.zeros((0, new.batch, 3))
        return new

    @staticmethod
    def _table(t: np.ndarray, duration: float) -> np.ndarray:
        """b, ḃ, b̈ on the grid up to T_b, (ticks, 3)."""
        ticks = int(np.searchsorted(t, duration, side="left"))
        s, ds, dds = smoothstep(t[:ticks] / duration)
        T = duration
        return np.column_stack([1.0 - s, -ds / T, -dds / T**2])

    def prepare(self, t: np.ndarray, q_measured: np.ndarray, q_d0: np.ndarray) -> None:
        """Tabulate b, ḃ, b̈ on the run's grid t [s] and store δ = θ_m(0) − θ_d(0) [rad].

        ``q_measured`` and ``q_d0`` are (n,) for one run, (B, n) for a batch (B runs).
        """
        t = np.asarray(t, dtype=float)
        if self.batch is None:
            self._b = self._table(t, self.duration)
            self.ticks = len(self._b)
        else:
            tables = [self._table(t, float(T)) for T in self.duration[:, 0]]
            self.ticks = max(len(b) for b in tables)
            self._b = np.zeros((self.ticks, self.batch, 3))
            self._mask = np.zeros((self.ticks, self.batch, 1), dtype=bool)
            for r, table in enumerate(tables):
                self._b[: len(table), r] = table
                self._mask[: len(table), r] = True
        self._offset = np.asarray(q_measured, dtype=float) - np.asarray(q_d0, dtype=float)

    def apply(self, k: int, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> None:
        """Add the blend to θ, θ̇, θ̈ in place at tick k (nothing once k ≥ T_b/dt).

        θ, θ̇, θ̈ are (n,) for one run, (B, n) for a batch (prepared with (B, n) postures).
        """
        if k >= self.ticks:
            return
        off = self._offset
        if self._mask is None:
            b, db, ddb = self._b[k]
            q += b * off
            qd += db * off
            qdd += ddb * off
            return
        coefficients, where = self._b[k], self._mask[k]  # (B, 3), (B, 1)
        for column, x in enumerate((q, qd, qdd)):
            np.add(x, coefficients[:, column : column + 1] * off, out=x, where=where)

    def apply_grid(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> None:
        """Add the blend to a whole run's θ, θ̇, θ̈ in place, at once.

        The grids are (K, n) for one run, (K, B, n) for a batch (prepared with (B, n) postures).
        """
        kb = min(self.ticks, len(q))
        off = self._offset
        if self._mask is None:
            lead = (kb,) + (1,) * (q.ndim - 1)  # b per tick, broadcast over runs and joints
            q[:kb] += self._b[:kb, 0].reshape(lead) * off
            qd[:kb] += self._b[:kb, 1].reshape(lead) * off
            qdd[:kb] += self._b[:kb, 2].reshape(lead) * off
            return
        where = self._mask[:kb]
        for column, x in enumerate((q, qd, qdd)):
            part = x[:kb]
            np.add(part, self._b[:kb, :, column : column + 1] * off, out=part, where=where)


class MotionLimits:
    """A C² soft clip of the reference into [θ_min, θ_max] (see the module doc).

    Args:
        lower, upper: θ_min, θ_max per joint [rad] (θ_min < θ_max).
        band: w [rad], the width of the band inside each limit where the clip acts; at most
            half the range.
        velocity: θ̇_max per joint [rad/s], for the supervisor's reports only (None: none).

    One instance clips any array whose last axis is the joints: a tick's (n,) or (B, n) (every
    run with the same limits), a grid (K, n) or (K, B, n). :meth:`stack` gives each run its own
    limits and band (``lower``, ``upper`` (B, n), ``band`` (B, 1)); it then clips (B, n) ticks and
    (K, B, n) grids.

    Raises:
        ConfigError: limits that are not finite and ordered, or a band that does not fit.
    """

    batch: int | None = None

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        band: float,
        velocity: np.ndarray | None = None,
    ):
        lo, hi = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (lower, upper))
        if lo.shape != hi.shape or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ConfigError(f"motion limits {lo} .. {hi} must be finite, one pair per joint")
        if np.any(hi <= lo):
            raise ConfigError(
                f"motion limits need lower < upper per joint, got {np.degrees(lo).round(1)} .. "
                f"{np.degrees(hi).round(1)} deg; check the URDF limits and the range of motion"
            )
        if not (np.isfinite(band) and band > 0.0) or np.any(2.0 * band > hi - lo):
            raise ConfigError(
                f"motion-limit band w = {np.degrees(band):.2f} deg must be positive and at most "
                f"half of every joint's range ({np.degrees(np.min(hi - lo)):.2f} deg)"
            )
        self.lower, self.upper, self.band = lo, hi, float(band)
        self.velocity = None if velocity is None else np.asarray(velocity, dtype=float)
        self._derive()

    def _derive(self) -> None:
        lo, hi, band = self.lower, self.upper, self.band
        self._lo_in, self._hi_in = lo + band, hi - band
        self._mid, self._half_in = 0.5 * (lo + hi), 0.5 * (hi - lo) - band
        self._buf = np.zeros(self._mid.shape)  # one tick: (n,), a batch (B, n)
        self._hit = np.zeros(self._mid.shape, dtype=bool)

    @classmethod
    def stack(cls, members: Sequence[MotionLimits]) -> MotionLimits:
        """The limits of ``members`` as a batch: ``lower``, ``upper`` (B, n), ``band`` (B, 1).

        A member without velocity limits gets inf (no report) if another has them.

        Raises:
            ConfigError: members with another joint count.
        """
        from exopin.control.base import check_members, same_option

        members = check_members(members, cls)
        same_option(members, "n", "motion-limit joint count")
        new = object.__new__(cls)
        new.batch = len(members)
        new.lower = np.stack([m.lower for m in members])
        new.upper = np.stack([m.upper for m in members])
        new.band = np.array([[m.band] for m in members])
        new.velocity = None
        if any(m.velocity is not None for m in members):
            none = np.full(new.lower.shape[1], np.inf)
            new.velocity = np.stack([none if m.velocity is None else m.velocity for m in members])
        new._derive()
        return new

    @property
    def n(self) -> int:
        """The joint count."""
        return self.lower.shape[-1]

    def active(self, q: np.ndarray) -> bool:
        """Whether any entry of θ lies in a limit band (where :meth:`apply` changes it)."""
        if q.shape == self._buf.shape:  # one tick (of one run or a batch): no allocation
            buf = self._buf
            np.subtract(q, self._mid, out=buf)
            np.abs(buf, out=buf)
            np.subtract(buf, self._half_in, out=buf)
            if buf.size <= 16:  # cheaper than numpy on a few entries; a NaN hides no other
                return any(x > 0.0 for x in buf.ravel().tolist())
            return bool(np.count_nonzero(np.greater(buf, 0.0, out=self._hit)))
        return bool(np.any(np.abs(q - self._mid) > self._half_in))

    def apply(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> bool:
        """Clip θ, θ̇, θ̈ in place; return whether anything changed.

        Shapes: (n,) or (k, n) for one run, (B, n) or (K, B, n) for a batch (a batch of
        :meth:`stack`; an unstacked instance clips every run with the same limits).
        """
        if not self.active(q):
            return False
        w = self.band
        over = q > self._hi_in
        under = q < self._lo_in
        # Signed distance into the band, positive inside it: u ≥ 0 where the clip acts.
        edge = np.where(over, self._hi_in, self._lo_in)
        sign = np.where(over, 1.0, -1.0)
        u = np.where(over | under, sign * (q - edge) / w, 0.0)
        th = np.tanh(u)
        d1 = 1.0 - th * th  # c'(θ) = sech²(u)
        d2 = -2.0 * d1 * th / w * sign  # c''(θ)
        mask = over | under
        new_q = edge + sign * w * th
        new_qdd = d1 * qdd + d2 * qd * qd
        new_qd = d1 * qd
        q[mask] = new_q[mask]
        qd[mask] = new_qd[mask]
        qdd[mask] = new_qdd[mask]
        return True
