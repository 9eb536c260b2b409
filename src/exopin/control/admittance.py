r"""The impedance outer loop, IMP-X (paper eq 31 in admittance form).

See docs/method/impedance.md#outer-loop-in-admittance-form.

The measured interaction torque τ_e drives the deviation ξ = θ_r − θ_d of the reference that the
inner controller X tracks from the therapist's θ_d:

.. math::

    M_d(t)\,\ddot ξ + C_d(t)\,\dot ξ + K_d(t)\,ξ = τ_e, \qquad ξ(0) = \dot ξ(0) = 0,     \quad (31)

and θ_r = θ_d + ξ, θ̇_r = θ̇_d + ξ̇, θ̈_r = θ̈_d + ξ̈. With τ_e = 0, θ_r = θ_d exactly. (The paper
writes eq 31 with θ, the robot's angle; in the admittance form (docs/method/impedance.md) the
robot's reference θ_r takes its place and the inner controller makes θ follow it.)

Integrator. With x = [ξ; ξ̇], ẋ = A(t) x + B(t) τ_e, A = [[0, I], [−M_d⁻¹K_d, −M_d⁻¹C_d]],
B = [0; M_d⁻¹], and τ_e held over each control period (zero-order hold), one step is the
exponential midpoint rule

.. math::

    x_{k+1} = e^{A_{k+½} dt} x_k + \int_0^{dt} e^{A_{k+½} s} ds\, B_{k+½}\, τ_{e,k},
    \qquad A_{k+½} = ½(A(t_k) + A(t_{k+1})),

computed once per table entry with ``scipy.linalg.expm`` of the augmented matrix. It is exact
for a fixed impedance (any dt; the steady state under a constant τ_e is exactly K_d⁻¹τ_e) and
second-order accurate for a time-varying one, unconditionally stable for any SPD triple, and
costs one (3n × 3n) matrix-vector product per tick. Nothing is solved at run time: M_d⁻¹K_d,
M_d⁻¹C_d and M_d⁻¹ come from one Cholesky factorisation per table entry, at :meth:`reset`.

Energy tank (optional, off by default; :class:`exopin.control.energy.EnergyTank`, Ferraguti et al.
2013). With a tank, the loop integrates the impedance as piecewise constant over each tick (exact
for the held triple; first order in dt against the schedule instead of the midpoint rule's second
order) so that its energy balance is exact: within a tick H changes by input − dissipation only,
and the scheduled triple replaces the one in use at a tick boundary only if the tank can pay the
storage change ΔH = ½ξ̇ᵀ(M_new − M_old)ξ̇ + ½ξᵀ(K_new − K_old)ξ; otherwise the triple in use is
held. The tank is filled by the dissipation z_kᵀW z_k (Van Loan, exact) of every tick. A held
triple is one of the certified schedule's samples, constant while held; the switching between
them is what the tank makes passive (Theorem 2 does not cover it).

Motion limits (optional): ``reference_filter``, if set, is applied to (θ_r, θ̇_r, θ̈_r) in place
after ξ is added and before the inner controller sees them (:mod:`exopin.control.shaping`).

Batches (:meth:`ImpedanceController.stack`): B runs share one step per tick. The state is held
as (rows, 3n) for one run (one row) and a batch alike; the tick's product is
``einsum("ij,bj->bi", G_k, [ξ; ξ̇; τ_e])`` for a design shared by the batch (G_k (3n, 3n)) and
``einsum("bij,bj->bi", ...)`` for one design per run (G_k (B, 3n, 3n), tables stored (k, B, 3n,
3n) so that a tick's block is contiguous). numpy's einsum reduces each row the same way whatever
the batch size (tested), where BLAS may not; against the former ``np.dot`` this moves ξ in the
last bits (≤ 4e-15 of its range, measured). With a tank, each run has its own level, triple in
use and hold decision, computed element-wise over the rows.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike
from threadpoolctl import threadpool_limits

from exopin.control.base import Controller, Measurement, check_members, same_option
from exopin.control.energy import EnergyTank, dissipation_matrices
from exopin.errors import ConfigError, ImpedanceError

__all__ = ["FixedImpedance", "Impedance", "ImpedanceController", "TabulatedImpedance"]

try:  # np.einsum(..., optimize=False) is this C function behind a Python wrapper (0.8 µs a call)
    from numpy._core.multiarray import c_einsum as _einsum
except ImportError:  # pragma: no cover - numpy < 2 or a future layout: the public, slower call
    _einsum = functools.partial(np.einsum, optimize=False)

Triple = tuple[np.ndarray, np.ndarray, np.ndarray]


class Impedance(Protocol):
    """Anything that gives the impedance (M_d, C_d, K_d) at time t [s], each n×n."""

    def __call__(self, t: float) -> Triple:
        """Return M_d [kg·m²], C_d [N·m·s/rad], K_d [N·m/rad] at time t."""
        ...


def _check_spd(stack: np.ndarray, name: str, times: np.ndarray | None = None) -> np.ndarray:
    """Check a stack (k, n, n) of symmetric positive definite matrices; return it as float."""
    arr = np.asarray(stack, dtype=float)
    if arr.ndim != 3 or arr.shape[1] != arr.shape[2]:
        raise ImpedanceError(f"{name} must be square matrices, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ImpedanceError(f"{name} has non-finite entries")
    asym = np.max(np.abs(arr - arr.transpose(0, 2, 1)), axis=(1, 2))
    scale = np.max(np.abs(arr), axis=(1, 2)) + 1e-300
    bad = np.flatnonzero(asym > 1e-9 * scale)
    where = (lambda i: f"t = {times[i]:.4f} s") if times is not None else (lambda i: f"#{i}")
    if bad.size:
        raise ImpedanceError(f"{name} is not symmetric at {where(bad[0])}: symmetrise it")
    lowest = np.linalg.eigvalsh(arr)[:, 0]
    bad = np.flatnonzero(lowest <= 0.0)
    if bad.size:
        raise ImpedanceError(
            f"{name} is not positive definite at {where(bad[0])} (smallest eigenvalue "
            f"{lowest[bad[0]]:.3g}): every impedance matrix must be symmetric positive definite"
        )
    return arr


class FixedImpedance:
    """A constant impedance (M_d, C_d, K_d), each symmetric positive definite n×n.

    Args:
        M_d: desired inertia [kg·m²].
        C_d: desired damping [N·m·s/rad].
        K_d: desired stiffness [N·m/rad].

    Raises:
        ImpedanceError: a matrix that is not square, symmetric or positive definite, or sizes
            that differ.
    """

    def __init__(self, M_d: ArrayLike, C_d: ArrayLike, K_d: ArrayLike):
        mats = [np.atleast_2d(np.asarray(a, dtype=float)) for a in (M_d, C_d, K_d)]
        if len({a.shape for a in mats}) != 1:
            raise ImpedanceError(
                "M_d, C_d and K_d must have the same shape, got "
                + ", ".join(str(a.shape) for a in mats)
            )
        self.M_d, self.C_d, self.K_d = (
            _check_spd(a[None], name)[0]
            for a, name in zip(mats, ("M_d", "C_d", "K_d"), strict=True)
        )
        self.n = self.M_d.shape[0]

    @classmethod
    def diagonal(cls, m: ArrayLike, c: ArrayLike, k: ArrayLike) -> FixedImpedance:
        """A diagonal fixed impedance from per-joint inertia, damping and stiffness."""
        return cls(np.diag(np.atleast_1d(m)), np.diag(np.atleast_1d(c)), np.diag(np.atleast_1d(k)))

    def __call__(self, t: float) -> Triple:
        """Return (M_d, C_d, K_d), the same at every t."""
        return self.M_d, self.C_d, self.K_d


class TabulatedImpedance:
    """A periodic impedance sampled at t = 0, dt, 2dt, … over one period.

    Lookup is by the nearest grid index, periodic: ``round(t / dt) mod k``; no interpolation is
    needed when t is on the grid, which is the case at every control tick when ``dt`` is the
    control period.

    Args:
        period: the period T [s] (one gait cycle), equal to k·dt.
        dt: the sampling step [s] (the control period).
        Md: M_d samples, shape (k, n, n) [kg·m²].
        Cd: C_d samples [N·m·s/rad].
        Kd: K_d samples [N·m/rad].

    Raises:
        ImpedanceError: shapes that disagree, k·dt ≠ period, or a sample that is not symmetric
            positive definite (the message gives its time).
    """

    def __init__(self, period: float, dt: float, Md: ArrayLike, Cd: ArrayLike, Kd: ArrayLike):
        if not (np.isfinite(dt) and dt > 0.0 and np.isfinite(period) and period > 0.0):
            raise ImpedanceError(f"period and dt must be positive, got {period!r}, {dt!r}")
        Md, Cd, Kd = (np.asarray(a, dtype=float) for a in (Md, Cd, Kd))
        if not (Md.shape == Cd.shape == Kd.shape):
            raise ImpedanceError(f"Md, Cd, Kd shapes differ: {Md.shape}, {Cd.shape}, {Kd.shape}")
        k = Md.shape[0] if Md.ndim == 3 else 0
        if k == 0 or abs(k * dt - period) > 1e-6 * dt:
            raise ImpedanceError(
                f"a tabulated impedance needs k = period/dt samples over one period; got "
                f"{k} samples at dt = {dt} s for period = {period} s"
            )
        times = np.arange(k) * dt
        self.Md, self.Cd, self.Kd = (
            _check_spd(a, name, times) for a, name in ((Md, "M_d"), (Cd, "C_d"), (Kd, "K_d"))
        )
        self.period = float(period)
        self.dt = float(dt)
        self.k = k
        self.n = Md.shape[1]

    @classmethod
    def sample(
        cls, impedance: Callable[[float], Triple], period: float, dt: float
    ) -> TabulatedImpedance:
        """Tabulate any impedance callable at t = 0, dt, …, period − dt."""
        k = int(round(period / dt))
        triples = [impedance(i * dt) for i in range(k)]
        return cls(period, dt, *(np.array([tr[j] for tr in triples]) for j in range(3)))

    def index(self, t: float) -> int:
        """The table index of time t [s]: round(t/dt) mod k."""
        return int(round(t / self.dt)) % self.k

    def __call__(self, t: float) -> Triple:
        """Return the samples (M_d, C_d, K_d) nearest to t, periodically."""
        i = self.index(t)
        return self.Md[i], self.Cd[i], self.Kd[i]

    def cycle_mean(self) -> FixedImpedance:
        """The fixed impedance whose matrices are the cycle means of this one's."""
        return FixedImpedance(self.Md.mean(axis=0), self.Cd.mean(axis=0), self.Kd.mean(axis=0))


def _systems(Md: np.ndarray, Cd: np.ndarray, Kd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A_k and B_k of ẋ = A x + B τ_e for stacked triples (k, n, n), one batched solve by M_d."""
    k, n, _ = Md.shape
    rhs = np.concatenate([Kd, Cd, np.broadcast_to(np.eye(n), (k, n, n))], axis=2)
    solved = np.linalg.solve(Md, rhs)  # M_d⁻¹ [K_d, C_d, I], M_d symmetric positive definite
    A = np.zeros((k, 2 * n, 2 * n))
    A[:, :n, n:] = np.eye(n)
    A[:, n:] = -solved[:, :, : 2 * n]
    B = np.zeros((k, 2 * n, n))
    B[:, n:] = solved[:, :, 2 * n :]
    return A, B


def _step_matrices(A: np.ndarray, B: np.ndarray, dt: float) -> np.ndarray:
    """G_k = [[Φ, Γ], [A_k rows n:, B_k rows n:]] for the steps from t_k to t_{k+1} (periodic).

    Φ = e^{A dt} and Γ = ∫₀^dt e^{A s} ds B at the midpoint A = ½(A_k + A_{k+1}), B likewise, from
    the ``expm`` of the augmented matrix [[A, B], [0, 0]] (one batched call for every k); the last
    n rows give ξ̈ at t_k.
    """
    k, n2, n = B.shape
    aug = np.zeros((k, n2 + n, n2 + n))
    aug[:, :n2, :n2] = 0.5 * (A + np.roll(A, -1, axis=0))
    aug[:, :n2, n2:] = 0.5 * (B + np.roll(B, -1, axis=0))
    G = scipy.linalg.expm(aug * dt)  # their last n rows are [0, I]: replaced by the ODE at t_k
    G[:, n2:, :n2] = A[:, n:]
    G[:, n2:, n2:] = B[:, n:]
    return G


def _same_impedance(a: object, b: object) -> bool:
    """Whether two fixed or tabulated impedances are one design (the same object or equal data)."""
    if a is b:
        return True
    if type(a) is not type(b):
        return False
    if isinstance(a, FixedImpedance):
        return all(np.array_equal(getattr(a, x), getattr(b, x)) for x in ("M_d", "C_d", "K_d"))
    if isinstance(a, TabulatedImpedance):
        return (a.period, a.dt, a.k) == (b.period, b.dt, b.k) and all(
            np.array_equal(getattr(a, x), getattr(b, x)) for x in ("Md", "Cd", "Kd")
        )
    return False


def _tables(imp: FixedImpedance | TabulatedImpedance, dt: float, tank: bool) -> dict:
    """The step matrices of one fixed or tabulated impedance at period dt [s] (see the module doc).

    Returns a dict with ``G`` (k, 3n, 3n) and, when ``tank``, ``G_hold``, ``W_hold`` (k, 3n, 3n)
    and ``S`` = blockdiag(K_d, M_d) (k, 2n, 2n), the storage's matrix.
    """
    tabulated = isinstance(imp, TabulatedImpedance)
    if tabulated and abs(imp.dt - dt) > 1e-9 * dt:
        raise ImpedanceError(
            f"the tabulated impedance is sampled every {imp.dt} s but the control period is "
            f"{dt} s: tabulate it at the control period"
        )
    if tabulated:
        stack = imp.Md, imp.Cd, imp.Kd
    else:
        stack = tuple(np.atleast_2d(a)[None] for a in imp(0.0))
    out = {}
    # Thousands of tiny (9×9) LAPACK/BLAS calls: with the BLAS's own thread pool on a loaded
    # machine each call can stall (8.6 s instead of 0.03 s measured here), so they run
    # single-threaded.
    with threadpool_limits(limits=1):
        A, B = _systems(*stack)
        out["G"] = _step_matrices(A, B, dt)
        if tabulated and tank:
            # Hold matrices G_j (the j-th triple constant over the tick) and dissipation W_j.
            k, n2, n = B.shape
            F = np.zeros((k, n2 + n, n2 + n))
            F[:, :n2, :n2] = A
            F[:, :n2, n2:] = B
            G = scipy.linalg.expm(F * dt)
            G[:, n2:, :n2] = A[:, n:]
            G[:, n2:, n2:] = B[:, n:]
            out["G_hold"] = G
            out["W_hold"] = dissipation_matrices(F, stack[1], dt)
            S = np.zeros((k, n2, n2))  # the storage H = ½ xᵀ S x, x = [ξ; ξ̇]
            S[:, :n, :n] = stack[2]
            S[:, n:, n:] = stack[0]
            out["S"] = S
    return out


class ImpedanceController(Controller):
    """IMP-X: the admittance outer loop of eq 31 around any inner controller X.

    The Measurement given to :meth:`step` carries θ_d and its derivatives in q_ref, qd_ref,
    qdd_ref; :meth:`step` overwrites them, in place, with θ_r, θ̇_r, θ̈_r and hands that same
    Measurement to the inner controller. After the step the caller's Measurement therefore holds
    the reference that was tracked (what the loop logs as θ_r).

    **Batches.** :meth:`stack` runs B wrappers as one: the inner controllers are stacked by
    their own class's ``stack``, the impedance is shared when every member has the same design
    (the common case: one certified table) or else stacked per run, and the tank levels are per
    run. The per-tick product is an ``np.einsum`` (no BLAS), so run b of a batch is bit-identical
    to the same run alone.

    Args:
        inner: the inner controller X.
        impedance: a :class:`FixedImpedance`, a :class:`TabulatedImpedance` sampled at the
            control period (both precomputed at :meth:`reset`), or any callable
            ``t -> (M_d, C_d, K_d)`` (then discretised at every tick: correct but slow; such a
            controller cannot be stacked).
        name: name in logs and tables (default ``"imp-" + inner.name``).
        tank: an energy tank guarding the variation of a tabulated impedance (None: none).

    Attributes:
        theta_r: θ_r of the last step [rad], shape (n,) for one run, (B, n) for a batch.
        xi, xi_dot, xi_ddot: ξ = θ_r − θ_d [rad] and its derivatives at the last step, same shapes.
        xu: the integrator's state [ξ; ξ̇; τ_e] for the next tick, (3n,) or (B, 3n).
        reference_filter: None, or a callable (θ_r, θ̇_r, θ̈_r) -> None changing them in place
            (called with (n,) arrays for one run, (B, n) for a batch).
        produced_energy: with a tank, Σ of the storage increases ΔH > 0 the tank paid for [J].
        released_energy: with a tank, Σ of the decreases −ΔH > 0 it received [J].
        held_ticks: with a tank, the ticks at which the scheduled triple was refused.
        tank_energy: with a tank, its level after the last tick [J] (NaN without one);
            dissipated: the energy the loop dissipated over the last tick [J] (what filled the
            tank). These five are scalars for one run and (B,) arrays for a batch.
        in_use: with a tank, the table index of the triple in use (an int, or (B,) ints).
        batch: B for a stacked controller, None for one built directly.
    """

    def __init__(
        self,
        inner: Controller,
        impedance: Impedance,
        name: str | None = None,
        tank: EnergyTank | None = None,
    ):
        if not isinstance(inner, Controller):
            raise ConfigError(f"the inner controller must be a Controller, got {inner!r}")
        if not callable(impedance):
            raise ConfigError(f"impedance must be callable t -> (M_d, C_d, K_d), got {impedance!r}")
        if tank is not None and not isinstance(tank, EnergyTank):
            raise ConfigError(f"tank must be an exopin.control.energy.EnergyTank, got {tank!r}")
        M_d = np.atleast_2d(impedance(0.0)[0])
        n = M_d.shape[0]
        inner_n = getattr(inner, "n", n)
        if inner_n != n:
            raise ConfigError(
                f"the impedance is {n}×{n} but the inner controller has {inner_n} joints"
            )
        self._build(inner, impedance, [impedance], n, name, tank, None)

    def _build(
        self,
        inner: Controller,
        impedance: object,
        designs: list,
        n: int,
        name: str | None,
        tank: EnergyTank | None,
        batch: int | None,
    ) -> None:
        """Set the parts and allocate the state: rows (1 for one run, B for a batch) × joints.

        ``designs`` holds one impedance (one run, or a batch sharing one design) or B of them.
        """
        self.inner = inner
        self.impedance = impedance
        self._designs = designs
        self.name = "imp-" + inner.name if name is None else name
        self.tank = tank
        self.batch = batch
        self.reference_filter = None
        self.n = n
        rows = 1 if batch is None else batch
        row = 0 if batch is None else slice(None)  # the public views drop the row axis of one run
        # One tick is one product per row: [x_{k+1}; ξ̈_k] = G_k [ξ_k; ξ̇_k; τ_e,k], with the
        # (3n × 3n) G_k = [[Φ_k, Γ_k], [−M_d⁻¹K_d, −M_d⁻¹C_d, M_d⁻¹]] precomputed per table entry.
        self._xu = np.zeros((rows, 3 * n))
        self._res = np.zeros((rows, 3 * n))
        self._last = np.zeros((rows, 2 * n))
        self._x, self._tau_e = self._xu[:, : 2 * n], self._xu[:, 2 * n :]
        self._res_x = self._res[:, : 2 * n]
        self.xu = self._xu[row]
        self.xi, self.xi_dot = self._last[row, :n], self._last[row, n:]
        self.xi_ddot = self._res[row, 2 * n :]
        self.theta_r = np.zeros((rows, n))[row]
        self._produced = np.zeros(rows)
        self._released = np.zeros(rows)
        self._held = np.zeros(rows, dtype=np.int64)
        self._level = np.full(rows, np.nan)
        self._dissipated = np.zeros(rows)
        self._uses = np.zeros(rows, dtype=np.intp)
        self._sx, self._delta = np.zeros((rows, 2 * n)), np.zeros(rows)
        self._wz = np.zeros((rows, 3 * n))
        self._design_row = np.zeros(rows, dtype=np.intp) if len(designs) == 1 else np.arange(rows)
        self._bank: EnergyTank | None = None
        self._G = np.zeros((0, 3 * n, 3 * n))
        self._subscripts = "ij,bj->bi" if len(designs) == 1 else "bij,bj->bi"
        self._k = 1
        self._mode = "call"
        self.dt = 0.0

    @classmethod
    def stack(cls, members: Sequence[ImpedanceController]) -> ImpedanceController:
        """One IMP-X that runs ``members`` as a batch, in order (the members are unchanged).

        The inner controllers are stacked with ``type(members[0].inner).stack``. The impedance
        is shared when every member has one design (the same object, or equal matrices); else
        each run keeps its own, and the designs must be of one kind (all fixed or all
        tabulated, with one table length k). The tanks (all or none) become one stacked
        :class:`~exopin.control.energy.EnergyTank` with a level per run. ``reference_filter``
        starts as None: set it on the stacked controller (it gets (B, n) arrays).

        Raises:
            ConfigError: members that are not ImpedanceControllers or are stacked already, a
                general callable impedance (tabulate it), impedances of different kinds or
                table lengths, a tank in some members only, or inner controllers that do not
                stack (their ``stack`` says why).
        """
        members = check_members(members, cls)
        if any(m.batch is not None for m in members):
            raise ConfigError("a stacked controller cannot be a member of a batch: stack the runs")
        n = same_option(members, "n", "joint count n")
        for m in members:
            if not isinstance(m.impedance, (FixedImpedance, TabulatedImpedance)):
                raise ConfigError(
                    f"{m.name}: a general callable impedance cannot run in a batch (it is "
                    "discretised at every tick); tabulate it at the control period with "
                    "TabulatedImpedance.sample(impedance, period, dt)"
                )
        kinds = {type(m.impedance).__name__ for m in members}
        if len(kinds) > 1:
            raise ConfigError(
                f"the members of a batch differ in the impedance kind ({', '.join(sorted(kinds))})"
                ": run fixed and tabulated impedances in separate batches"
            )
        lengths = {getattr(m.impedance, "k", 1) for m in members}
        if len(lengths) > 1:
            raise ConfigError(
                f"the members of a batch differ in the impedance table length k "
                f"({sorted(lengths)}): tabulate them over one period at one step, or run them in "
                "separate batches"
            )
        tanks = [m.tank for m in members]
        if any(t is None for t in tanks) and any(t is not None for t in tanks):
            raise ConfigError(
                "some members of the batch have an energy tank and some do not: batch them "
                "separately"
            )
        first = members[0].impedance
        if all(_same_impedance(m.impedance, first) for m in members[1:]):
            impedance, designs = first, [first]
        else:
            impedance = tuple(m.impedance for m in members)
            designs = list(impedance)
        inner = type(members[0].inner).stack([m.inner for m in members])
        names = {m.name for m in members}
        name = members[0].name if len(names) == 1 else None
        tank = None if tanks[0] is None else EnergyTank.stack(tanks)
        new = cls.__new__(cls)
        new._build(inner, impedance, designs, n, name, tank, len(members))
        return new

    def _scalar_or_rows(self, values: np.ndarray, kind: type = float):
        """A per-run quantity: the (B,) array of a batch, or one run's value as ``kind``."""
        return values if self.batch is not None else kind(values[0])

    @property
    def produced_energy(self):
        """With a tank, Σ of the storage increases ΔH > 0 the tank paid for [J]."""
        return self._scalar_or_rows(self._produced)

    @property
    def released_energy(self):
        """With a tank, Σ of the decreases −ΔH > 0 the tank received [J]."""
        return self._scalar_or_rows(self._released)

    @property
    def held_ticks(self):
        """With a tank, the number of ticks at which the scheduled triple was refused."""
        return self._scalar_or_rows(self._held, int)

    @property
    def tank_energy(self):
        """With a tank, its level after the last tick [J]; NaN without a tank."""
        return self._scalar_or_rows(self._level)

    @property
    def dissipated(self):
        """The energy the impedance loop dissipated over the last tick (with a tank) [J]."""
        return self._scalar_or_rows(self._dissipated)

    @property
    def in_use(self):
        """With a tank, the table index of the triple in use."""
        return self._scalar_or_rows(self._uses, int)

    def reset(self, dt: float) -> None:
        """Zero ξ, ξ̇, precompute the step matrices for period dt [s], and reset the inner loop.

        Raises:
            ImpedanceError: a tabulated impedance sampled at another step than dt.
        """
        if not (np.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"control period dt must be positive, got {dt!r}")
        self.dt = float(dt)
        first = self._designs[0]
        self._mode = "call"
        if isinstance(first, (TabulatedImpedance, FixedImpedance)):
            tank = self.tank is not None
            cache: dict[int, dict] = {}  # runs that share a design object compute it once
            for imp in self._designs:
                if id(imp) not in cache:
                    cache[id(imp)] = _tables(imp, self.dt, tank)
            tables = [cache[id(imp)] for imp in self._designs]
            # One design: (k, 3n, 3n); one per run: (k, B, 3n, 3n), so that the tick's G_k is
            # one contiguous (B, 3n, 3n) block.
            join = (
                (lambda key: tables[0][key])
                if len(tables) == 1
                else (lambda key: np.ascontiguousarray(np.stack([t[key] for t in tables], axis=1)))
            )
            self._G = join("G")
            self._k = len(self._G)
            self._mode = "table" if isinstance(first, TabulatedImpedance) else "fixed"
            if "G_hold" in tables[0]:
                self._G_hold, self._W_hold, self._S_tab = (
                    t.reshape(t.shape[0], -1, *t.shape[-2:])  # (k, 1 or B, ·, ·)
                    for t in map(join, ("G_hold", "W_hold", "S"))
                )
                self._mode = "tank"
        self._xu[:] = 0.0
        self._res[:] = 0.0
        self._last[:] = 0.0
        self._produced[:] = 0.0
        self._released[:] = 0.0
        self._held[:] = 0
        self._dissipated[:] = 0.0
        self._uses[:] = 0
        if self.tank is not None:
            self.tank.reset()
            # One run: its tank's arithmetic runs on a private stacked copy (one implementation
            # for one run and a batch), whose level is written back to the tank every tick.
            self._bank = self.tank if self.batch is not None else EnergyTank.stack([self.tank])
            self._level[:] = self._bank.energy
        self.inner.reset(dt)

    def _tank_matrix(self, t: float) -> np.ndarray:
        """Choose each run's triple for this tick (pay its tank, or hold), and fill the tanks.

        Returns the (B, 3n, 3n) step matrices in use, one per row.
        """
        s = int(round(t / self.dt)) % self._k
        uses, design, bank, x, xu = self._uses, self._design_row, self._bank, self._x, self._xu
        ask = uses != s
        if ask.any():
            # ΔH = ½ xᵀ (S_s − S_use) x with x = [ξ; ξ̇] and S = blockdiag(K_d, M_d)
            change = self._S_tab[s, design]
            change -= self._S_tab[uses, design]
            _einsum("bij,bj->bi", change, x, out=self._sx)
            delta = _einsum("bi,bi->b", self._sx, x, out=self._delta)
            delta *= 0.5
            ok = bank.request(delta, where=ask)
            pay = delta > 0.0
            pay &= ok
            np.add(self._produced, delta, out=self._produced, where=pay)
            np.subtract(self._released, delta, out=self._released, where=ok ^ pay)
            self._held += ask ^ ok  # ok only where asked: the refused requests
            np.copyto(uses, s, where=ok)
        _einsum("bij,bj->bi", self._W_hold[uses, design], xu, out=self._wz)
        _einsum("bi,bi->b", self._wz, xu, out=self._dissipated)  # z_kᵀ W z_k
        bank.fill(self._dissipated)
        self._level[:] = bank.energy
        if self.batch is None:
            self.tank.energy = float(self._level[0])
        return self._G_hold[uses, design]

    def _matrix_at(self, t: float) -> np.ndarray:
        """The slow path for a general callable (one run only): G at time t."""
        triples = [[np.atleast_2d(a) for a in self.impedance(s)] for s in (t, t + self.dt)]
        A, B = _systems(*(np.array([tr[j] for tr in triples]) for j in range(3)))
        return _step_matrices(A, B, self.dt)[0]

    def step(self, m: Measurement) -> np.ndarray:
        """Advance the impedance by one tick and return the inner controller's τ [N·m].

        ``m`` holds (n,) arrays for one run, (B, n) for a batch; the torque has the same shape.
        On return, ``m.q_ref``, ``m.qd_ref``, ``m.qdd_ref`` hold θ_r, θ̇_r, θ̈_r.
        """
        self._tau_e[...] = m.tau_e
        mode = self._mode
        subscripts = self._subscripts
        if mode == "table":
            G = self._G[int(round(m.t / self.dt)) % self._k]
        elif mode == "fixed":
            G = self._G[0]
        elif mode == "tank":
            G = self._tank_matrix(m.t)
            subscripts = "bij,bj->bi"
        else:
            G = self._matrix_at(m.t)
        # [x_{k+1}; ξ̈_k] per row; einsum, not BLAS, so that a row does not depend on the batch
        _einsum(subscripts, G, self._xu, out=self._res)
        self._last[...] = self._x  # ξ_k, ξ̇_k (the views xi, xi_dot)
        m.q_ref += self.xi
        m.qd_ref += self.xi_dot
        m.qdd_ref += self.xi_ddot
        if self.reference_filter is not None:
            self.reference_filter(m.q_ref, m.qd_ref, m.qdd_ref)
        self.theta_r[...] = m.q_ref
        tau = self.inner.step(m)
        self._x[...] = self._res_x
        return tau
