r"""Adaptive super-twisting sliding mode control, ASTSM (the paper's refs 30–31).

See docs/method/controllers.md#astsm.

The gain adaptation is that of Y. Shtessel, M. Taleb and F. Plestan, "A novel adaptive-gain
supertwisting sliding mode controller: methodology and application", Automatica 48 (2012)
759–769, applied per joint to the sliding variable s = ė + Λ e (e = θ − θ_r):

.. math::

    w = -α |s|^{1/2} \operatorname{sgn}(s) + v, \qquad \dot v = -β \operatorname{sgn}(s),

    \dot α = \begin{cases} ω_1 \sqrt{γ_1/2}\,\operatorname{sgn}(|s| - μ) & α > α_m \\
             η & α \le α_m \end{cases}, \qquad β = 2εα + λ + 4ε^2,

and the torque is the nominal model's equivalent control with the super-twisting term added as
an acceleration, in one ``pinocchio.rnea`` call on the nominal model:

.. math::

    τ = \hat M(θ)(\ddot θ_r - Λ ė + w) + \hat C \dot θ + \hat G.

Choices (the paper gives none):

- w enters through M̂, so that ṡ ≈ w + (model error) and the super-twisting gains are in
  acceleration units, the same for every joint; α, v and s are per joint (the joints' coupling
  through M⁻¹M̂ ≠ I is part of the perturbation).
- μ, the width in which |s| is held (the "real" sliding accuracy), is set above the noise that
  the observer's velocity estimate puts on s; below it α would grow without bound.
- Discretisation at the control period: α, v by forward Euler after τ is computed; the sign is
  exact (super-twisting is continuous in w; the discontinuity is under the integral).
- The paper runs ASTSM with a *fixed* impedance: wrap it in an
  :class:`~exopin.control.admittance.ImpedanceController` with a
  :class:`~exopin.control.admittance.FixedImpedance`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from exopin.control.base import (
    Controller,
    Measurement,
    check_members,
    same_object,
    stack_objects,
    stack_per_run,
)
from exopin.errors import ConfigError
from exopin.io.validation import joint_array

__all__ = ["ASTSM", "ASTSMGains"]


@dataclass(frozen=True)
class ASTSMGains:
    """Gains of ASTSM (acceleration units), defaults from exopin's common rule.

    Λ = ω_c = 25 rad/s puts the sliding surface's pole where CTC's and SMC's are. The
    super-twisting gains start from Levant's rule for a perturbation of ṡ whose derivative is
    bounded by L, α(0) = 1.5 √L and 2εα(0) = 1.1 L (so β(0) ≈ 1.1 L + 4ε²), with L_j the
    uncertainty bound ρ_j of SMC (:data:`~exopin.control.smc.UNCERTAINTY_BOUND`) turned
    into an acceleration by the effective inertia M̄_j (the cycle mean of 1/(M̂⁻¹)_jj,
    :mod:`exopin.model.scales`) and varying at the gait rate ω_g = 2π/1.1 s:
    L_j = ρ_j ω_g / M̄_j = (23.8, 190, 1152) rad/s³ (see
    :meth:`from_bandwidth`). In a scratch closed loop, L taken with three gait harmonics
    instead (3ω_g) saturated the hip. The adaptation then moves α to what the run needs:
    up at ω1√(γ1/2) = 20 per second while |s| > μ, down below. μ = 0.05 rad/s sits above the
    noise and lag that the observer's velocity estimate puts on s (μ = 0.02 made α grow and
    the hip chatter); α_m = α(0)/10.

    Attributes:
        Lambda: Λ [1/s], scalar or per joint.
        alpha0: α(0) [(rad/s²)/(rad/s)^(1/2)], scalar or per joint.
        alpha_min: α_m, the floor of α (same unit).
        epsilon: ε in β = 2εα + λ + 4ε² [(rad/s)^(1/2)/s], scalar or per joint.
        lam: λ in β [rad/s³].
        omega1: ω1 of the adaptation rate ω1 √(γ1/2).
        gamma1: γ1 of the adaptation rate.
        mu: μ, the sliding accuracy |s| ≤ μ the adaptation aims at [rad/s].
        eta: η, the rate at which α rises again from α_m [per s].
    """

    Lambda: object = 25.0
    alpha0: object = (7.3143, 20.692, 50.916)
    alpha_min: object = (0.73143, 2.0692, 5.0916)
    epsilon: object = (1.7879, 5.0580, 12.446)
    lam: float = 1.0
    omega1: float = 20.0
    gamma1: float = 2.0
    mu: object = 0.05
    eta: float = 5.0

    def __post_init__(self):
        for name in ("Lambda", "alpha0", "alpha_min", "epsilon", "mu"):
            value = getattr(self, name)
            joint_array(value, np.size(value), f"ASTSM {name}")
        for name in ("lam", "omega1", "gamma1", "eta"):
            joint_array(getattr(self, name), 1, f"ASTSM {name}")
        if np.any(np.asarray(self.alpha0) < np.asarray(self.alpha_min)):
            raise ConfigError(
                f"ASTSM alpha0 = {self.alpha0!r} must not be below alpha_min = {self.alpha_min!r}"
            )

    @classmethod
    def from_bandwidth(
        cls, omega_c: float, accel_bound: np.typing.ArrayLike, **overrides: object
    ) -> ASTSMGains:
        """Λ = ω_c; α(0) = 1.5 √L, ε with 2εα(0) = 1.1 L, α_m = α(0)/10, for L [rad/s³] per joint.

        Args:
            omega_c: closed-loop bandwidth ω_c [rad/s].
            accel_bound: L [rad/s³], scalar or per joint.
            **overrides: any other field.
        """
        L = np.asarray(accel_bound, dtype=float)
        alpha0 = 1.5 * np.sqrt(L)
        epsilon = 1.1 * L / (2.0 * alpha0)
        fields: dict[str, object] = {
            "Lambda": omega_c,
            "alpha0": tuple(np.atleast_1d(alpha0).tolist()),
            "alpha_min": tuple(np.atleast_1d(alpha0 / 10.0).tolist()),
            "epsilon": tuple(np.atleast_1d(epsilon).tolist()),
        }
        fields.update(overrides)
        return cls(**fields)


class ASTSM(Controller):
    """Adaptive super-twisting sliding mode controller (Shtessel, Taleb & Plestan 2012).

    One implementation for one run ((n,) arrays) and a batch of runs ((B, n), :meth:`stack`):
    the law and its adaptation are element-wise per joint, and RNEA is called once per row.

    Args:
        model: the nominal model.
        gains: the gains (default :class:`ASTSMGains`).
        name: name in logs and tables.

    Attributes:
        s: the sliding variable of the last step [rad/s]: (n,) for one run, (B, n) for a batch.
        alpha: the adaptive gain α per joint (same shapes).
        v: the super-twisting integral term [rad/s²] per joint (same shapes).
        gains: the :class:`ASTSMGains`; for a batch, the tuple of the members' gains, in order.
        batch: B for a stacked controller, None for one built directly.
        log_signals: the per-joint attributes a closed loop may log each tick.
    """

    log_signals = ("s", "alpha")

    #: The per-run parameters: per joint ((n,), stacked (B, n)) and scalars (floats, (B, 1)).
    _PER_JOINT = ("_Lambda", "_alpha0", "_alpha_min", "_mu", "_epsilon")
    _SCALARS = ("_rate", "_lam", "_eta")

    def __init__(self, model: pin.Model, gains: ASTSMGains | None = None, name: str = "astsm"):
        if not isinstance(model, pin.Model):
            raise ConfigError(f"ASTSM needs a pinocchio.Model, got {type(model).__name__}")
        self.gains = ASTSMGains() if gains is None else gains
        self.name = name
        n = model.nv
        g = self.gains
        params = {
            "_Lambda": joint_array(g.Lambda, n, "ASTSM Lambda"),
            "_alpha0": joint_array(g.alpha0, n, "ASTSM alpha0"),
            "_alpha_min": joint_array(g.alpha_min, n, "ASTSM alpha_min"),
            "_mu": joint_array(g.mu, n, "ASTSM mu"),
            "_epsilon": joint_array(g.epsilon, n, "ASTSM epsilon"),
            "_rate": float(g.omega1) * math.sqrt(float(g.gamma1) / 2.0),
            "_lam": float(g.lam),
            "_eta": float(g.eta),
        }
        self._build(model, None, params)

    @classmethod
    def stack(cls, members: Sequence[ASTSM]) -> ASTSM:
        """One ASTSM running ``members`` as a batch, in order (see :class:`Controller`).

        Per run: every gain (Λ, α(0), α_m, ε, λ, ω1, γ1, μ, η). Shared: the nominal model (the
        same ``pinocchio.Model`` object). The members are not modified.

        Raises:
            ConfigError: no member, a member of another class, or members on different models.
        """
        members = check_members(members, cls)
        model = same_object(members, "model", "nominal model")
        self = cls.__new__(cls)
        self.gains = stack_objects(members, "gains")
        self.name = members[0].name
        params = {key: stack_per_run(members, key) for key in cls._PER_JOINT + cls._SCALARS}
        self._build(model, len(params["_rate"]), params)
        return self

    def _build(self, model: pin.Model, batch: int | None, params: dict) -> None:
        """Hold the model and gains, allocate the buffers: (n,) for one run, (B, n) for a batch."""
        self.model = model
        self.data = model.createData()  # one for a batch: its rows are computed in turn
        self.n = n = model.nv
        self.batch = batch
        self._shape = shape = (n,) if batch is None else (batch, n)
        for key, value in params.items():
            setattr(self, key, value)
        self.s = np.zeros(shape)
        self.alpha = self._alpha0.copy()
        self.v = np.zeros(shape)
        self._sign = np.zeros(shape)
        self._abs = np.zeros(shape)
        self._a = np.zeros(shape)
        self._tmp = np.zeros(shape)
        self._tau = np.zeros(shape)
        self._low = np.zeros(shape, dtype=bool)
        self.dt = 0.0

    def reset(self, dt: float) -> None:
        """Restore α(0), zero v, and fix the control period dt [s]."""
        if not (np.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"control period dt must be positive, got {dt!r}")
        self.dt = float(dt)
        # dt folded into the constants once: dt β = dt (2εα + λ + 4ε²), dt ω1 √(γ1/2), dt η.
        self._dt_2eps = np.asarray(2.0 * dt * self._epsilon)
        self._dt_beta_const = np.asarray(dt * (self._lam + 4.0 * self._epsilon**2))
        self._dt_rate = np.broadcast_to(dt * self._rate, self._shape).copy()
        self._dt_eta = np.broadcast_to(dt * self._eta, self._shape).copy()
        self.s[...] = 0.0
        self.alpha[...] = self._alpha0
        self.v[...] = 0.0

    def step(self, m: Measurement) -> np.ndarray:
        """Return τ = M̂(θ̈_r − Λė + w) + Ĉθ̇ + Ĝ [N·m] (one RNEA call per run).

        (n,) for one run (a new array), (B, n) for a batch (an internal buffer, overwritten
        next step).
        """
        s, sign, absval, a, tmp = self.s, self._sign, self._abs, self._a, self._tmp
        np.subtract(m.q, m.q_ref, out=s)
        s *= self._Lambda
        np.subtract(m.qd, m.qd_ref, out=tmp)
        s += tmp
        # a = θ̈_r − Λ ė + w,  w = −α |s|^(1/2) sgn(s) + v
        tmp *= self._Lambda
        np.subtract(m.qdd_ref, tmp, out=a)
        a += self.v
        np.sign(s, out=sign)
        np.abs(s, out=absval)
        np.sqrt(absval, out=tmp)
        tmp *= sign
        tmp *= self.alpha
        a -= tmp
        if self.batch is None:
            tau = pin.rnea(self.model, self.data, m.q, m.qd, a)
        else:
            model, data, q, qd, tau = self.model, self.data, m.q, m.qd, self._tau
            for b in range(self.batch):
                tau[b] = pin.rnea(model, data, q[b], qd[b], a[b])
        # v̇ = −β sgn(s), β = 2εα + λ + 4ε²
        np.multiply(self.alpha, self._dt_2eps, out=tmp)
        tmp += self._dt_beta_const
        tmp *= sign
        self.v -= tmp
        # α̇ = ω1 √(γ1/2) sgn(|s| − μ) above α_m, η at or below it.
        np.less_equal(self.alpha, self._alpha_min, out=self._low)
        absval -= self._mu
        np.sign(absval, out=tmp)
        tmp *= self._dt_rate
        np.copyto(tmp, self._dt_eta, where=self._low)
        self.alpha += tmp
        return tau
