r"""Model-free adaptive sliding mode control, ASMC (METHOD §7, paper eq 9–17).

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from exopin.controllers.base import Controller, Measurement
from exopin.errors import ConfigError
from exopin.validation import joint_array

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
      gait (:mod:`exopin.scales`): (4.805, 1.501, 0.1487) kg·m². This prior knowledge sets a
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
            κ_j = min(1, M̄_j/M̄_knee of the adult leg) (:mod:`exopin.scales`) so that a light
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
            inertia: effective joint inertias M̄_j [kg·m²] (a gain scale only; exopin.scales).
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


class ASMC(Controller):
    """Model-free adaptive sliding mode controller (eq 9–17).

    Args:
        n_joints: number of joints n.
        gains: the gains (default :class:`ASMCGains`).
        name: name in logs and tables.

    Attributes:
        S: the sliding variable S of the last step [rad/s], shape (n,).
        omega_hat: Ω̂1, Ω̂2, Ω̂3 after the last step, shape (3,).
        Lambda: Λ of the last step [N·m].
        log_signals: the per-joint attributes a closed loop may log each tick.
    """

    log_signals = ("S",)

    def __init__(self, n_joints: int, gains: ASMCGains | None = None, name: str = "asmc"):
        self.gains = ASMCGains() if gains is None else gains
        self.name = name
        self.n = n = int(n_joints)
        g = self.gains
        self._neg_Gamma = -joint_array(g.Gamma, n, "ASMC Gamma")
        self._lambda1 = float(g.lambda1)
        self._lambda2 = float(g.lambda2)
        self._p = g.p_effective
        self._q = float(g.q)
        self._omega_hat0 = tuple(joint_array(g.omega_hat0, 3, "ASMC omega_hat0").tolist())
        self._gamma = joint_array(g.gamma, 3, "ASMC gamma")
        self._rho = joint_array(g.rho, 3, "ASMC rho")
        self._inv_phi = np.full(n, 1.0 / float(g.phi))
        kappa = joint_array(g.Lambda_scale, n, "ASMC Lambda_scale")
        self._kappa = None if np.all(kappa == 1.0) else kappa
        self._sgn = g.sgn
        self.S = np.zeros(n)
        self._w = list(self._omega_hat0)
        self.Lambda = 0.0
        self._integral = np.zeros(n)
        self._err = np.zeros((2, n))  # rows e and ė: Φ = [e; ė]
        self._coef = np.zeros((1, 2))
        self._incr = np.zeros((1, n))
        self._tmp = np.zeros(n)
        self._tau = np.zeros(n)
        self._anti_windup = bool(g.anti_windup)
        self._excess = np.zeros(n)  # last command − applied torque
        self.dt = 0.0
        self._decay = (1.0, 1.0, 1.0)
        self._drive = (0.0, 0.0, 0.0)

    @property
    def omega_hat(self) -> np.ndarray:
        """Ω̂1, Ω̂2, Ω̂3 after the last step, shape (3,)."""
        return np.array(self._w)

    def reset(self, dt: float) -> None:
        """Zero the sliding integral, restore Ω̂(0), and fix the control period dt [s]."""
        if not (np.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"control period dt must be positive, got {dt!r}")
        self.dt = float(dt)
        self._integral[:] = 0.0
        self.S[:] = 0.0
        self._tau[:] = 0.0
        self._w = list(self._omega_hat0)
        self.Lambda = 0.0
        decay = np.exp(-self._gamma * dt)
        self._decay = tuple(decay.tolist())
        self._drive = tuple((self._rho * (1.0 - decay) / self._gamma).tolist())

    def step(self, m: Measurement) -> np.ndarray:
        """Return τ = −[ΓS + Λ sgn(S)] [N·m] (an internal buffer, overwritten next step)."""
        err, tmp, tau, S = self._err, self._tmp, self._tau, self.S
        windup = False
        if self._anti_windup:  # tau still holds the last command
            np.subtract(tau, m.tau_prev, out=self._excess)
            windup = bool(np.count_nonzero(self._excess))
        e, ed = err[0], err[1]
        np.subtract(m.q, m.q_ref, out=e)
        np.subtract(m.qd, m.qd_ref, out=ed)
        # Norms with math.hypot over the components (C code, no Python loop over joints).
        norm_e = math.hypot(*e.tolist())
        norm_ed = math.hypot(*ed.tolist())
        norm_phi = math.hypot(norm_e, norm_ed)
        np.add(ed, self._integral, out=S)  # eq 9
        norm_s = math.hypot(*S.tolist())
        w = self._w
        lam = w[0] + w[1] * norm_phi + w[2] * norm_phi * norm_phi  # eq 16
        self.Lambda = lam
        # sgn(S), exact or smoothed, into tmp.
        if self._sgn == "tanh":
            np.multiply(S, self._inv_phi, out=tmp)
            np.tanh(tmp, out=tmp)
        elif self._sgn == "sat":
            np.multiply(S, self._inv_phi, out=tmp)
            np.minimum(tmp, 1.0, out=tmp)
            np.maximum(tmp, -1.0, out=tmp)
        else:
            np.sign(S, out=tmp)
        tmp *= lam
        if self._kappa is not None:
            tmp *= self._kappa
        np.multiply(self._neg_Gamma, S, out=tau)
        tau -= tmp  # eq 15
        # Advance the sliding integral (eq 9), forward Euler; u/‖u‖ := 0 at u = 0.
        dt, coef = self.dt, self._coef
        coef[0, 0] = dt * self._lambda1 * norm_e ** (self._p - 1.0) if norm_e > 0.0 else 0.0
        coef[0, 1] = dt * self._lambda2 * norm_ed ** (self._q - 1.0) if norm_ed > 0.0 else 0.0
        np.dot(coef, err, out=self._incr)
        a, b = self._decay, self._drive
        if windup:  # conditional integration: nothing grows that the actuator cannot follow
            incr = self._incr[0]
            incr[incr * self._excess < 0.0] = 0.0
            self._integral += incr
            w[0], w[1], w[2] = a[0] * w[0], a[1] * w[1], a[2] * w[2]
            return tau
        self._integral += self._incr[0]
        # Adaptive gains (eq 17), exact for the input held over the period.
        w[0] = a[0] * w[0] + b[0] * norm_s
        w[1] = a[1] * w[1] + b[1] * norm_s * norm_phi
        w[2] = a[2] * w[2] + b[2] * norm_s * norm_phi * norm_phi
        return tau
