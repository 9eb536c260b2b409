r"""Model-free adaptive sliding mode control, ASMC (paper eq 9–17, docs/method/controllers.md).

With the tracking error e = θ − θ_r, ė = θ̇ − θ̇_r, Φ = [e; ė] and u/‖u‖ := 0 at u = 0:

.. math::

    S = ė + \int_0^t \big(λ_1 \|e\|^p e/\|e\| + λ_2 \|ė\|^q ė/\|ė\|\big)\,dτ      \quad (9)

    τ = -[Γ S + Λ \operatorname{sgn}(S)]                                          \quad (15)

    Λ = \hat Ω_1 + \hat Ω_2 \|Φ\| + \hat Ω_3 \|Φ\|^2                                \quad (16)

    \dot{\hat Ω}_i = ρ_i \|S\| \|Φ\|^{i-1} - γ_i \hat Ω_i, \quad \hat Ω_i(0) > 0       \quad (17)

No M, C or G appears, and this module imports nothing from Pinocchio: that is what
"model-free" means (a test checks it). θ_r, θ̇_r come from the Measurement (θ_d for pure ASMC,
the impedance loop's θ_r for IMP-ASMC); θ̈_r is not used.

Departures from, and choices beyond, the printed paper:

- p and q: the paper swaps them between eq 26 and eq 28–30. Finite-time convergence of the
  reduced dynamics ë + λ1‖e‖^p e/‖e‖ + λ2‖ė‖^q ė/‖ė‖ = 0 (on Ṡ = 0) needs 0 < q < 1 and
  p = q/(2 − q) (Bhat & Bernstein's homogeneity condition); the default is q = 1/2, p = 1/3.
- sgn: selectable, ``"tanh"`` (tanh(S/φ), the default), ``"sat"`` (boundary layer, S/φ saturated
  at ±1) or ``"exact"``. The default is smoothed because ASMC must not chatter (paper §3).
- ρ_i: adaptation rates. Eq 17 prints none (ρ_i = 1 in the units of the paper's simulation);
  since ‖S‖ is in rad/s and Ω̂1 in N·m, a rate is needed to make the law unit-consistent. ρ_i = 1
  reproduces the printed law.
- Leakage: with −γ_i Ω̂_i the gains stay bounded but S is only *ultimately bounded* (Theorem 1:
  GUUB), not exactly zero; the smoothed sgn adds a boundary layer of its own. "Convergence" of S
  in tests and reports means "reaches and stays in a small neighbourhood of zero".
- Discretisation at the control period dt given to :meth:`ASMC.reset`: S_k uses the integral up
  to t_k; the integral then advances by forward Euler, and Ω̂ by the exact solution of eq 17 for
  an input held over the period (Ω̂ ← e^(−γdt) Ω̂ + (1 − e^(−γdt)) ρ‖S‖‖Φ‖^(i−1)/γ), which keeps
  Ω̂ > 0 for any dt.
- Anti-windup (``anti_windup=True``; off by default, as in the paper): when the torque applied
  over the last period (``Measurement.tau_prev``: saturated, or replaced by the safety
  supervisor) differs from the last command, the sliding integral of a joint is not advanced in
  the direction that drives its command further past what was applied (τ_j ≈ −Γ_j S_j: an
  increment δ_j winds up when δ_j (τ_cmd,j − τ_applied,j) < 0), and Ω̂ only decays (no drive
  term): conditional integration, so that neither grows while the actuator cannot follow.
  In a batch this is decided run by run (row by row).
- Norms: ‖u‖ is the square root of the sum of squares along the joint axis; u/‖u‖ is evaluated
  as ‖u‖^(p−1) u at max(‖u‖, 1e-150), which is exactly 0 at u = 0 and never overflows.

One implementation serves one run ((n,) arrays) and a batch of B runs ((B, n) arrays, one row
per run, with per-run gains: :meth:`ASMC.stack`); row b of a batch is bit-identical to the run
alone (``ASMC.stack([member])``) and to the member itself.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from exopin.control.base import (
    Controller,
    Measurement,
    check_members,
    same_option,
    stack_objects,
    stack_per_run,
)
from exopin.errors import ConfigError
from exopin.io.validation import joint_array

__all__ = ["ASMC", "ASMCGains", "joint_array"]

_SGN_MODES = ("tanh", "sat", "exact")


@dataclass(frozen=True)
class ASMCGains:
    r"""Gains of ASMC, with defaults for the shipped 3-DOF leg (``urdf/exo_leg_3dof.urdf``).

    Per-joint values are (hip abduction, hip flexion, knee flexion); scalars broadcast.

    The defaults follow the rule applied to every controller of exopin (:meth:`from_bandwidth`
    with a closed-loop bandwidth ω_c = 25 rad/s):

    - the error dynamics on Ṡ = 0, ë = −λ1‖e‖^(p−1) e − λ2‖ė‖^(q−1) ė, match the critically
      damped ë = −ω_c² e − 2ω_c ė at the error scale e* = 1° (ė* = ω_c e*):
      λ1 = ω_c² e*^(1−p) = 42.05, λ2 = 2ω_c (ω_c e*)^(1−q) = 33.03;
    - the sliding variable is made 4× faster than that: Γ_j = 4 ω_c M̄_j with M̄_j the effective
      inertia of joint j, the cycle mean of 1/(M̂⁻¹)_jj of the nominal model along the natural
      gait (:mod:`exopin.model.scales`): (4.805, 1.501, 0.1487) kg·m². This prior knowledge sets a
      *gain scale* only; the control law itself has no model in it;
    - Ω̂_i(0) = 1, γ_i = 1 /s (a 1 s memory), ρ_i = 300 and a tanh of width φ = 0.5 rad/s: the
      adaptive term settles at Λ ≈ 300‖S‖ and adds up to Λ/φ of gain inside the layer. With
      ρ_i = 1 (the printed eq 17) Λ stays below ~1 N·m and does nothing measurable; ρ = 300 was
      the largest of 1, 10, 100, 300, 1000 that stayed free of saturation and chattering in a
      scratch closed loop (20 % uncertainty, active patient): it lowered the knee's steady RMS
      error from 1.6° to 0.84°.

    Attributes:
        Gamma: Γ, the linear gain on S [N·m·s/rad], per joint.
        lambda1: λ1 [rad^(1−p)/s²].
        lambda2: λ2 [rad^(1−q)/s^(2−q)].
        q: exponent on ‖ė‖, 0 < q < 1.
        p: exponent on ‖e‖, 0 < p < 1; None gives p = q/(2 − q).
        omega_hat0: Ω̂1(0), Ω̂2(0), Ω̂3(0) > 0 [N·m, N·m per unit ‖Φ‖, per unit ‖Φ‖²].
        gamma: leakage γ1, γ2, γ3 > 0 [1/s].
        rho: adaptation rates ρ1, ρ2, ρ3 > 0 (1 = the printed eq 17).
        sgn: ``"tanh"``, ``"sat"`` or ``"exact"``.
        phi: width φ of the smoothed sgn [rad/s] (unused with ``"exact"``).
        anti_windup: freeze the sliding integral and the adaptation while the applied torque
            differs from the command (see the module docstring); False: the paper's law.
        Lambda_scale: κ_j, a per-joint factor of the switching term, τ_j = −[Γ_j S_j +
            κ_j Λ sgn(S_j)]; 1 (every joint): the paper's eq 15. exopin's scenarios set
            κ_j = min(1, M̄_j/M̄_knee of the adult leg) (:mod:`exopin.model.scales`) so that a light
            joint is not switched harder per unit inertia than the joints the gains were tuned on.
    """

    Gamma: object = (480.45, 150.09, 14.873)
    lambda1: float = 42.05
    lambda2: float = 33.03
    q: float = 0.5
    p: float | None = None
    omega_hat0: tuple[float, float, float] = (1.0, 1.0, 1.0)
    gamma: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rho: tuple[float, float, float] = (300.0, 300.0, 300.0)
    sgn: str = "tanh"
    phi: float = 0.5
    anti_windup: bool = False
    Lambda_scale: object = 1.0
    _p: float = field(init=False, repr=False)

    def __post_init__(self):
        if not 0.0 < self.q < 1.0:
            raise ConfigError(f"ASMC exponent q must lie in (0, 1), got {self.q!r}")
        p = self.q / (2.0 - self.q) if self.p is None else float(self.p)
        if not 0.0 < p < 1.0:
            raise ConfigError(f"ASMC exponent p must lie in (0, 1), got {self.p!r}")
        object.__setattr__(self, "_p", p)
        joint_array(self.Gamma, np.size(self.Gamma), "ASMC Gamma")
        for name in ("lambda1", "lambda2", "phi"):
            joint_array(getattr(self, name), 1, f"ASMC {name}")
        for name in ("omega_hat0", "gamma", "rho"):
            joint_array(getattr(self, name), 3, f"ASMC {name}")
        if self.sgn not in _SGN_MODES:
            raise ConfigError(f"ASMC sgn must be one of {', '.join(_SGN_MODES)}, got {self.sgn!r}")
        if not isinstance(self.anti_windup, bool):
            raise ConfigError(f"ASMC anti_windup must be true or false, got {self.anti_windup!r}")

    @property
    def p_effective(self) -> float:
        """The exponent p actually used (q/(2 − q) unless p was given)."""
        return self._p

    @classmethod
    def from_bandwidth(
        cls,
        omega_c: float,
        inertia: np.typing.ArrayLike,
        *,
        error_scale: float = math.radians(1.0),
        sliding_factor: float = 4.0,
        **overrides: object,
    ) -> ASMCGains:
        """Gains from the common bandwidth rule (see the class docstring).

        Args:
            omega_c: closed-loop bandwidth ω_c [rad/s].
            inertia: effective joint inertias M̄_j [kg·m²] (a gain scale only; exopin.model.scales).
            error_scale: e* [rad], where the fractional powers are matched to ω_c.
            sliding_factor: Γ_j = sliding_factor · ω_c · M̄_j.
            **overrides: any other field.
        """
        q = float(overrides.get("q", 0.5))
        p = overrides.get("p")
        p = q / (2.0 - q) if p is None else float(p)
        lambda1 = omega_c**2 * error_scale ** (1.0 - p)
        lambda2 = 2.0 * omega_c * (omega_c * error_scale) ** (1.0 - q)
        gamma_gain = sliding_factor * omega_c * np.asarray(inertia, dtype=float)
        fields = {"Gamma": tuple(gamma_gain.tolist()), "lambda1": lambda1, "lambda2": lambda2}
        fields.update(overrides)
        return cls(**fields)


#: Below this norm [rad or rad/s] an error counts as zero in the sliding integral's u/‖u‖
#: (‖u‖^(p−1) u is evaluated at max(‖u‖, floor)): exactly 0 at u = 0, as the law defines it, and
#: never an overflow (‖u‖^(p−1) ≤ 1e150); for 0 < ‖u‖ < 1e-150 the increment, of size
#: λ dt ‖u‖^p < λ dt 1e-50, is off by less than that.
_NORM_FLOOR = 1e-150

_add, _sub, _mul, _hypot = np.add, np.subtract, np.multiply, np.hypot


class ASMC(Controller):
    """Model-free adaptive sliding mode controller (eq 9–17).

    One implementation for one run and for a batch (:meth:`stack`): every state and gain has the
    batch axis first on a stacked controller and none on one built directly; the norms of eq 9,
    16 and 17 are taken along the joint axis, row by row.

    Args:
        n_joints: number of joints n.
        gains: the gains (default :class:`ASMCGains`).
        name: name in logs and tables.

    Attributes:
        S: the sliding variable S of the last step [rad/s]: (n,) for one run, (B, n) for a batch.
        omega_hat: Ω̂1, Ω̂2, Ω̂3 after the last step: (3,) for one run, (B, 3) for a batch.
        Lambda: Λ of the last step [N·m]: a float for one run, (B,) for a batch.
        gains: the :class:`ASMCGains`; for a batch, the tuple of the members' gains, in order.
        batch: B for a stacked controller, None for one built directly.
        log_signals: the per-joint attributes a closed loop may log each tick.
    """

    log_signals = ("S",)

    def __init__(self, n_joints: int, gains: ASMCGains | None = None, name: str = "asmc"):
        self.gains = ASMCGains() if gains is None else gains
        self.name = name
        n = int(n_joints)
        g = self.gains
        params = {
            "neg_Gamma": -joint_array(g.Gamma, n, "ASMC Gamma"),
            "kappa": joint_array(g.Lambda_scale, n, "ASMC Lambda_scale"),
            "inv_phi": np.array([1.0 / float(g.phi)]),
            "exponent": np.array([g.p_effective - 1.0, float(g.q) - 1.0]),  # p − 1, q − 1
            "lambda": np.array([float(g.lambda1), float(g.lambda2)]),
            "omega_hat0": joint_array(g.omega_hat0, 3, "ASMC omega_hat0"),
            "gamma": joint_array(g.gamma, 3, "ASMC gamma"),
            "rho": joint_array(g.rho, 3, "ASMC rho"),
        }
        self._build(n, None, g.sgn, bool(g.anti_windup), params)

    @classmethod
    def stack(cls, members: Sequence[ASMC]) -> ASMC:
        """One ASMC running ``members`` as a batch, in order (see :class:`Controller`).

        Per run: Γ, λ1, λ2, p, q, Ω̂(0), γ, ρ, φ and κ (Λ_scale). Shared: n, sgn, anti_windup.
        The members are not modified.

        Raises:
            ConfigError: no member, a member of another class, or members that differ in n,
                sgn or anti_windup (the message names it).
        """
        members = check_members(members, cls)
        n = same_option(members, "n", "the joint count n")
        sgn = same_option(members, "_sgn", "sgn (the switching function)")
        anti_windup = same_option(members, "_anti_windup", "anti_windup")
        params = {
            key: stack_per_run(members, lambda m, key=key: m._params[key])
            for key in members[0]._params
        }
        self = cls.__new__(cls)
        self.gains = stack_objects(members, "gains")
        self.name = members[0].name
        self._build(n, len(params["rho"]), sgn, anti_windup, params)
        return self

    def _build(self, n: int, batch: int | None, sgn: str, anti_windup: bool, params: dict) -> None:
        """Allocate every buffer, for one run (batch None) or a batch of B.

        A buffer of k quantities has shape (k, n) for one run and (k, B, n) for a batch, so that
        each quantity is one contiguous (n,) or (B, n) array. The quantities of a run that are
        not per joint (the norms, ‖Φ‖, Λ, Ω̂) are held replicated along the joint axis: all
        operations of :meth:`step` but two are then between contiguous arrays of one shape
        (numpy's fast path for small arrays), and every row is computed on its own.
        """
        self.n, self.batch, self._sgn, self._anti_windup = n, batch, sgn, anti_windup
        self._params = params
        shape = (n,) if batch is None else (batch, n)

        def rows(k: int, fill: float = 0.0) -> np.ndarray:
            return np.full((k, *shape), fill)

        kappa = params["kappa"]
        self._kappa = None if np.all(kappa == 1.0) else kappa
        # Rows e, ė, τ_cmd − τ_applied (anti-windup only, else 0), S; their squares and sums.
        self._X = X = rows(4)
        self.S = X[3]
        self._squares = rows(4)
        self._sums = np.zeros((4, *shape[:-1], 1))
        # Rows ‖e‖, ‖ė‖, ‖τ_cmd − τ_applied‖, ‖S‖, ‖S‖‖Φ‖, ‖S‖‖Φ‖², Ω̂1, Ω̂2, Ω̂3, replicated.
        self._M = M = rows(9)
        self._P = P = rows(3)  # 1, ‖Φ‖, ‖Φ‖², replicated
        P[0] = 1.0
        self._WP = WP = rows(3)  # Ω̂_i ‖Φ‖^(i−1)
        self._lam = rows(1)[0]  # Λ (eq 16), replicated
        self._inv_phi = self._replicated(params["inv_phi"])[0]
        self._neg_Gamma = params["neg_Gamma"]
        self._switch = rows(1)[0]
        self._linear = rows(1)[0]
        self._tau = rows(1)[0]
        self._coef = rows(2)  # dt λ1 ‖e‖^(p−1), dt λ2 ‖ė‖^(q−1)
        self._floor = rows(2, _NORM_FLOOR)
        self._exponent = self._replicated(params["exponent"])
        self._dt_lambda = rows(2)  # set by reset
        self._terms = T = rows(2)
        self._incr = rows(1)[0]
        self._integral = rows(1)[0]
        # Rows ρ_i (1 − e^(−γ_i dt))/γ_i and e^(−γ_i dt) (set by reset), against M rows 3–8.
        self._rates = rows(6)
        self._adapt = A = rows(6)
        self._windup = np.zeros(shape, dtype=bool)  # per row, replicated
        self._winding = rows(1)[0]
        self._frozen = np.zeros(shape, dtype=bool)
        self.dt = 0.0
        self._hot = (
            X[0], X[1], X[2], X[3], X, X[:2], self._squares, self._sums,
            M[0:4], M[0], M[1], M[2], M[3], M[4], M[5], M[:2], M[3:9], M[6:9],
            P, P[1], P[2], WP, WP[0], WP[1], WP[2],
            self._lam, self._inv_phi, self._neg_Gamma, self._switch, self._linear, self._tau,
            self._coef, self._floor, self._exponent, self._dt_lambda, T, T[0], T[1],
            self._incr, self._integral, self._rates, A, A[0:3], A[3:6],
        )  # fmt: skip
        # Before the first reset: Ω̂(0), and dt = 0 (nothing integrates or adapts).
        M[6:9] = self._replicated(params["omega_hat0"])
        self._rates[3:6] = 1.0

    def _replicated(self, value: np.ndarray) -> np.ndarray:
        """Per-run values (k,) or (B, k) as k rows replicated along the joints: (k, [B,] n)."""
        return np.moveaxis(np.repeat(value[..., np.newaxis], self.n, axis=-1), -2, 0)

    @property
    def omega_hat(self) -> np.ndarray:
        """Ω̂1, Ω̂2, Ω̂3 after the last step (a copy): (3,) for one run, (B, 3) for a batch."""
        return np.moveaxis(self._M[6:9, ..., 0], 0, -1).copy()

    @property
    def Lambda(self) -> float | np.ndarray:
        """Λ of the last step [N·m]: a float for one run, (B,) for a batch (a copy)."""
        return float(self._lam[0]) if self.batch is None else self._lam[:, 0].copy()

    def reset(self, dt: float) -> None:
        """Zero the sliding integral, restore Ω̂(0), and fix the control period dt [s]."""
        if not (np.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"control period dt must be positive, got {dt!r}")
        self.dt = dt = float(dt)
        p = self._params
        self._integral[...] = 0.0
        self._X[...] = 0.0
        self._tau[...] = 0.0
        self._M[6:9] = self._replicated(p["omega_hat0"])
        self._lam[...] = 0.0
        decay = np.exp(-p["gamma"] * dt)
        self._rates[0:3] = self._replicated(p["rho"] * (1.0 - decay) / p["gamma"])
        self._rates[3:6] = self._replicated(decay)
        self._dt_lambda[...] = self._replicated(dt * p["lambda"])

    def step(self, m: Measurement) -> np.ndarray:
        """Return ``τ = −[ΓS + Λ sgn(S)]`` [N·m] (an internal buffer, overwritten next step).

        (n,) for one run, (B, n) for a batch (``m`` of the same batch). A NaN or inf in one row
        stays in that row (numpy's default error handling warns, it does not raise).
        """
        (
            e, ed, excess, S, X, errors, squares, sums,
            norms, norm_e, norm_ed, norm_excess, norm_s, s_phi, s_phi2, norms_e_ed, drives,
            omega, P, phi, phi2, WP, wp1, wp2, wp3,
            lam, inv_phi, neg_Gamma, switch, linear, tau,
            coef, floor, exponent, dt_lambda, terms, term_e, term_ed,
            incr, integral, rates, adapt, adapt_drive, adapt_decay,
        ) = self._hot  # fmt: skip
        anti_windup = self._anti_windup
        if anti_windup:  # tau still holds the last command
            _sub(tau, m.tau_prev, excess)
        _sub(m.q, m.q_ref, e)
        _sub(m.qd, m.qd_ref, ed)
        _add(ed, integral, S)  # eq 9
        # The norms, row by row: sums of squares along the joint axis, then replicated.
        _mul(X, X, squares)
        _add.reduce(squares, -1, None, sums, True)
        np.sqrt(sums, norms)
        if anti_windup:
            # A row winds up when its applied torque differs from its command (‖·‖ > 0; below
            # 1e-154 N·m the square underflows and the difference counts as none). Its Ω̂ then
            # only decays: ‖S‖ enters nothing but the drive of eq 17.
            np.greater(norm_excess, 0.0, out=self._windup)
            np.copyto(norm_s, 0.0, where=self._windup)
        np.hypot(norm_e, norm_ed, phi)  # ‖Φ‖ = ‖[e; ė]‖
        _mul(phi, phi, phi2)
        _mul(norm_s, phi, s_phi)
        _mul(s_phi, phi, s_phi2)
        _mul(omega, P, WP)
        _add(wp1, wp2, lam)
        _add(lam, wp3, lam)  # eq 16
        if self._sgn == "tanh":
            _mul(S, inv_phi, switch)
            np.tanh(switch, switch)
        elif self._sgn == "sat":
            _mul(S, inv_phi, switch)
            np.minimum(switch, 1.0, out=switch)
            np.maximum(switch, -1.0, out=switch)
        else:
            np.sign(S, switch)
        _mul(switch, lam, switch)
        if self._kappa is not None:
            _mul(switch, self._kappa, switch)
        _mul(neg_Gamma, S, linear)
        _sub(linear, switch, tau)  # eq 15
        # Advance the sliding integral (eq 9), forward Euler: dt λ1 ‖e‖^(p−1) e + dt λ2 ‖ė‖^(q−1) ė.
        np.maximum(norms_e_ed, floor, out=coef)
        np.power(coef, exponent, coef)
        _mul(coef, dt_lambda, coef)
        _mul(coef, errors, terms)
        _add(term_e, term_ed, incr)
        if anti_windup:
            # Conditional integration: no joint's integral advances further past what was
            # applied, δ_j (τ_cmd,j − τ_applied,j) < 0 (only in a row that winds up).
            _mul(incr, excess, self._winding)
            np.less(self._winding, 0.0, out=self._frozen)
            np.copyto(incr, 0.0, where=self._frozen)
        _add(integral, incr, integral)
        # Adaptive gains (eq 17), exact for the input held over the period:
        # Ω̂_i ← e^(−γ_i dt) Ω̂_i + ρ_i (1 − e^(−γ_i dt))/γ_i ‖S‖ ‖Φ‖^(i−1).
        _mul(rates, drives, adapt)
        _add(adapt_decay, adapt_drive, omega)
        return tau
