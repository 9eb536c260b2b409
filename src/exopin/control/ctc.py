r"""Computed-torque control, CTC, on the nominal model (the paper's baseline).

See docs/method/controllers.md#ctc.

.. math::

    τ = \hat M(θ)\,(\ddot θ_r - K_v ė - K_p e) + \hat C(θ, \dot θ)\dot θ + \hat G(θ),
    \qquad e = θ - θ_r,

computed with one ``pinocchio.rnea(model, data, θ, θ̇, a_cmd)`` call on the *nominal* model (RNEA
returns M̂ a + Ĉθ̇ + Ĝ exactly). θ is the measured angle, θ̇ the observer's estimate. With an
exact model and exact state this gives ë + K_v ė + K_p e = 0.
"""

from __future__ import annotations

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
from exopin.model.stack import stacks

__all__ = ["CTC", "CTCGains"]


@dataclass(frozen=True)
class CTCGains:
    """Gains of CTC (acceleration units, so the same for every joint).

    The defaults follow exopin's common rule, a closed-loop bandwidth ω_c = 25 rad/s: the error
    dynamics ë + K_v ė + K_p e = 0 get a critically damped double pole at −ω_c
    (K_p = ω_c², K_v = 2ω_c); see :meth:`from_bandwidth`.

    Attributes:
        Kp: K_p [1/s²], scalar or per joint.
        Kv: K_v [1/s], scalar or per joint.
    """

    Kp: object = 625.0
    Kv: object = 50.0

    def __post_init__(self):
        joint_array(self.Kp, np.size(self.Kp), "CTC Kp")
        joint_array(self.Kv, np.size(self.Kv), "CTC Kv")

    @classmethod
    def from_bandwidth(cls, omega_c: float) -> CTCGains:
        """K_p = ω_c², K_v = 2ω_c: a critically damped double pole at −ω_c [rad/s]."""
        return cls(Kp=omega_c**2, Kv=2.0 * omega_c)


class CTC(Controller):
    """Computed-torque controller on a nominal Pinocchio model.

    One implementation for one run ((n,) arrays) and a batch of runs ((B, n), :meth:`stack`):
    the law is element-wise per joint, and RNEA is called once per row.

    Args:
        model: the nominal model (never the true, perturbed plant).
        gains: the gains (default :class:`CTCGains`).
        name: name in logs and tables.

    Attributes:
        gains: the :class:`CTCGains`; for a batch, the tuple of the members' gains, in order.
        batch: B for a stacked controller, None for one built directly.
    """

    def __init__(self, model: pin.Model, gains: CTCGains | None = None, name: str = "ctc"):
        if not isinstance(model, pin.Model):
            raise ConfigError(f"CTC needs a pinocchio.Model, got {type(model).__name__}")
        self.gains = CTCGains() if gains is None else gains
        self.name = name
        n = model.nv
        Kp = joint_array(self.gains.Kp, n, "CTC Kp")
        Kv = joint_array(self.gains.Kv, n, "CTC Kv")
        self._build(model, None, Kp, Kv)

    @classmethod
    def stack(cls, members: Sequence[CTC]) -> CTC:
        """One CTC running ``members`` as a batch, in order (see :class:`Controller`).

        Per run: K_p, K_v. Shared: the nominal model (the same ``pinocchio.Model`` object).
        The members are not modified.

        Raises:
            ConfigError: no member, a member of another class, or members on different models.
        """
        members = check_members(members, cls)
        model = same_object(members, "model", "nominal model")
        self = cls.__new__(cls)
        self.gains = stack_objects(members, "gains")
        self.name = members[0].name
        Kp, Kv = stack_per_run(members, "_Kp"), stack_per_run(members, "_Kv")
        self._build(model, len(Kp), Kp, Kv)
        return self

    def _build(self, model: pin.Model, batch: int | None, Kp: np.ndarray, Kv: np.ndarray):
        """Hold the model and gains, allocate the buffers: (n,) for one run, (B, n) for a batch."""
        self.model = model
        self.data = model.createData()
        # a batch: one RNEA call per stack of copies of the nominal model (bit-identical per row)
        self._stacks = [] if batch is None else stacks([model] * batch)
        self.n = n = model.nv
        self.batch = batch
        shape = (n,) if batch is None else (batch, n)
        self._Kp, self._Kv = Kp, Kv
        self._e = np.zeros(shape)
        self._a = np.zeros(shape)
        self._tmp = np.zeros(shape)
        self._tau = np.zeros(shape)

    def reset(self, dt: float) -> None:
        """CTC has no internal state; ``dt`` is accepted for the protocol."""
        if not (np.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"control period dt must be positive, got {dt!r}")

    def step(self, m: Measurement) -> np.ndarray:
        """Return τ = M̂(θ̈_r − K_v ė − K_p e) + Ĉθ̇ + Ĝ [N·m] (one RNEA call per run or stack).

        (n,) for one run (a new array), (B, n) for a batch (an internal buffer, overwritten
        next step).
        """
        e, a, tmp = self._e, self._a, self._tmp
        np.subtract(m.q, m.q_ref, out=e)
        np.subtract(m.qd, m.qd_ref, out=tmp)
        tmp *= self._Kv
        np.subtract(m.qdd_ref, tmp, out=a)
        np.multiply(self._Kp, e, out=tmp)
        a -= tmp
        if self.batch is None:
            return pin.rnea(self.model, self.data, m.q, m.qd, a)
        q, qd, tau, n = m.q, m.qd, self._tau, self.n
        for rows, model, data in self._stacks:
            tau[rows] = pin.rnea(
                model, data, q[rows].ravel(), qd[rows].ravel(), a[rows].ravel()
            ).reshape(-1, n)
        return tau
