r"""Conventional sliding mode control, SMC, on the nominal model (docs/method/controllers.md#smc).

.. math::

    s = ė + Λ_s e, \qquad
    τ = \hat M(θ)(\ddot θ_r - Λ_s ė) + \hat C\dot θ + \hat G - K \operatorname{sgn}(s),

with e = θ − θ_r, one ``pinocchio.rnea`` call on the nominal model for the first three terms,
and the *exact* sign (sgn(0) = 0): the paper reports SMC's chattering, and a smoothed sign would
hide it. On s = 0 the error decays as ė = −Λ_s e; s is reached if K exceeds the lumped
model error, disturbance and interaction torque (in N·m, per joint).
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

__all__ = ["SMC", "SMCGains", "UNCERTAINTY_BOUND", "UNCERTAINTY_BOUND_BY_ROLE"]

#: ρ, the bound [N·m] per joint (hip abduction, hip flexion, knee) on what the nominal model
#: leaves uncompensated, that exopin's model-based sliding-mode controllers are sized for:
#: the 90th percentile, over 20 draws of the 20 % parametric uncertainty, of the peak
#: |RNEA_true − RNEA_nominal| along a normal gait (about 5, 32, 12 N·m), plus the disturbance
#: bound (3, 5, 3 N·m, :mod:`exopin.simulation.disturbances`) plus the peak interaction torque that
#: the default active patient exerts on a rigid controller (about 10, 20, 16 N·m), rounded.
UNCERTAINTY_BOUND = (20.0, 50.0, 30.0)

#: The same bounds [N·m] by the joint's clinical role, for the reference adult joints of
#: :mod:`exopin.model.scales` (a robot's joint gets ρ̄_role × its size ratio s_j:
#: :func:`exopin.scenario.gains.uncertainty_bound`). Ankle: 20 % of the adult ankle's swing
#: demand (≈ 2 N·m: 0.4) + the disturbance bound (0.5) + the cuff torque of the default patient
#: on a rigid controller (≈ 1 N·m), with the same margin as the hip and knee (×1.5): 3 N·m.
#: Hip rotation: the abduction joint's.
UNCERTAINTY_BOUND_BY_ROLE = {
    "hip_abduction": UNCERTAINTY_BOUND[0],
    "hip_flexion": UNCERTAINTY_BOUND[1],
    "knee_flexion": UNCERTAINTY_BOUND[2],
    "ankle_flexion": 3.0,
    "ankle_inversion": 3.0,
    "hip_rotation": UNCERTAINTY_BOUND[0],
}


@dataclass(frozen=True)
class SMCGains:
    """Gains of the conventional SMC.

    Defaults from exopin's common rule (ω_c = 25 rad/s, see :meth:`from_bandwidth`): the
    sliding surface's pole is at −ω_c (Λ_s = ω_c); the switching gain K is the bound ρ on the
    lumped uncertainty that the model-based sliding-mode controllers are sized for
    (:data:`UNCERTAINTY_BOUND`), so that s = 0 is reached.

    Attributes:
        Lambda_s: Λ_s [1/s], scalar or per joint.
        K: switching gain [N·m], scalar or per joint.
    """

    Lambda_s: object = 25.0
    K: object = UNCERTAINTY_BOUND

    def __post_init__(self):
        joint_array(self.Lambda_s, np.size(self.Lambda_s), "SMC Lambda_s")
        joint_array(self.K, np.size(self.K), "SMC K")

    @classmethod
    def from_bandwidth(cls, omega_c: float, bound: object = UNCERTAINTY_BOUND) -> SMCGains:
        """Λ_s = ω_c [rad/s]; K = the uncertainty bound ρ [N·m] per joint."""
        return cls(Lambda_s=omega_c, K=bound)


class SMC(Controller):
    """Conventional sliding mode controller with the exact sign.

    One implementation for one run ((n,) arrays) and a batch of runs ((B, n), :meth:`stack`):
    the law is element-wise per joint, and RNEA is called once per row.

    Args:
        model: the nominal model.
        gains: the gains (default :class:`SMCGains`).
        name: name in logs and tables.

    Attributes:
        s: the sliding variable of the last step [rad/s]: (n,) for one run, (B, n) for a batch.
        gains: the :class:`SMCGains`; for a batch, the tuple of the members' gains, in order.
        batch: B for a stacked controller, None for one built directly.
        log_signals: the per-joint attributes a closed loop may log each tick.
    """

    log_signals = ("s",)

    def __init__(self, model: pin.Model, gains: SMCGains | None = None, name: str = "smc"):
        if not isinstance(model, pin.Model):
            raise ConfigError(f"SMC needs a pinocchio.Model, got {type(model).__name__}")
        self.gains = SMCGains() if gains is None else gains
        self.name = name
        n = model.nv
        Lambda = joint_array(self.gains.Lambda_s, n, "SMC Lambda_s")
        self._build(model, None, Lambda, joint_array(self.gains.K, n, "SMC K"))

    @classmethod
    def stack(cls, members: Sequence[SMC]) -> SMC:
        """One SMC running ``members`` as a batch, in order (see :class:`Controller`).

        Per run: Λ_s, K. Shared: the nominal model (the same ``pinocchio.Model`` object).
        The members are not modified.

        Raises:
            ConfigError: no member, a member of another class, or members on different models.
        """
        members = check_members(members, cls)
        model = same_object(members, "model", "nominal model")
        self = cls.__new__(cls)
        self.gains = stack_objects(members, "gains")
        self.name = members[0].name
        Lambda, K = stack_per_run(members, "_Lambda"), stack_per_run(members, "_K")
        self._build(model, len(K), Lambda, K)
        return self

    def _build(self, model: pin.Model, batch: int | None, Lambda: np.ndarray, K: np.ndarray):
        """Hold the model and gains, allocate the buffers: (n,) for one run, (B, n) for a batch."""
        self.model = model
        self.data = model.createData()  # one for a batch: its rows are computed in turn
        self.n = n = model.nv
        self.batch = batch
        shape = (n,) if batch is None else (batch, n)
        self._Lambda, self._K = Lambda, K
        self.s = np.zeros(shape)
        self._ed = np.zeros(shape)
        self._a = np.zeros(shape)
        self._tmp = np.zeros(shape)
        self._tau = np.zeros(shape)

    def reset(self, dt: float) -> None:
        """SMC has no internal state; ``dt`` is accepted for the protocol."""
        if not (np.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"control period dt must be positive, got {dt!r}")
        self.s[...] = 0.0

    def step(self, m: Measurement) -> np.ndarray:
        """Return τ = M̂(θ̈_r − Λ_s ė) + Ĉθ̇ + Ĝ − K sgn(s) [N·m] (one RNEA call per run).

        (n,) for one run (a new array), (B, n) for a batch (an internal buffer, overwritten
        next step).
        """
        s, ed, a, tmp = self.s, self._ed, self._a, self._tmp
        np.subtract(m.qd, m.qd_ref, out=ed)
        np.subtract(m.q, m.q_ref, out=s)
        s *= self._Lambda
        s += ed
        np.multiply(self._Lambda, ed, out=tmp)
        np.subtract(m.qdd_ref, tmp, out=a)
        if self.batch is None:
            tau = pin.rnea(self.model, self.data, m.q, m.qd, a)
        else:
            model, data, q, qd, tau = self.model, self.data, m.q, m.qd, self._tau
            for b in range(self.batch):
                tau[b] = pin.rnea(model, data, q[b], qd[b], a[b])
        np.sign(s, out=tmp)
        tmp *= self._K
        tau -= tmp
        return tau
