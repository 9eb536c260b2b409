r"""The true plant: forward dynamics (ABA) of the perturbed model, integrated at a fixed step.

.. math::

    M(θ)\,θ̈ + C(θ, θ̇)\,θ̇ + G(θ) = \operatorname{sat}(τ) + τ_e − τ_d

(paper eq 2–3 with the interaction torque added, docs/method/plant.md#dynamics). Nothing is
hand-written: ABA gives θ̈ for the generalised force on the right-hand side. The inputs are held
constant over one step (zero-order hold, as a digital controller applies them) and the state is
advanced by classical fourth-order Runge–Kutta, optionally in several substeps. Torque saturation
at the URDF ``effort`` limits happens here, once.

Optional joint friction of the drives (off by default; an addition to the paper's plant, for the
robustness to unmodelled actuator dynamics it claims):
τ_f = −b θ̇ − τ_c tanh(θ̇/v_ε) on the actuated joints, evaluated at every RK4 stage. The Coulomb
term is smoothed by tanh (v_ε small, e.g. 0.01 rad/s) because a fixed-step integrator cannot
resolve the discontinuous sign of θ̇ (stiction is not modelled).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from exopin.errors import ConfigError
from exopin.model.stack import stacks


class Plant:
    """Fixed-step simulation of a Pinocchio model driven by joint torques.

    Args:
        model: the true (perturbed) model; all joints 1-DOF revolute (nq = nv).
        dt: the step [s] over which inputs are held (default 1 ms).
        substeps: RK4 steps per ``dt`` (the integration step is ``dt / substeps``).
        effort_limit: actuator limits [N·m] of the actuated joints; default the model's
            ``effortLimit``. Use ``np.inf`` to disable saturation.
        actuated: positions of the actuated joints in the configuration vector (default: every
            joint); torques, τ_e and τ_d given to :meth:`step` are for these joints only.
        passive: ``(index, stiffness, rest, damping)`` arrays of the passive joints: a torsion
            spring and damper τ = −k(θ − θ_rest) − b θ̇ acts on each, evaluated at every RK4
            stage (it depends on the state).
        friction: ``(viscous, coulomb, v_eps)``: b [N·m·s/rad] and τ_c [N·m] per actuated
            joint and the Coulomb smoothing velocity v_ε [rad/s]; None: no friction.

    Attributes:
        q: joint angles θ [rad] (owned by the plant; copy to keep), shape (nq,), or (B, nq) for
            a batch (:meth:`stack`).
        v: joint velocities θ̇ [rad/s].
        t: simulated time [s].
        batch: B for a stacked plant, None for one run.
        active: for a batch, a (B,) bool mask of the runs being integrated (the closed loop
            clears a run's entry when it diverges; its state is then frozen).
    """

    batch: int | None = None

    def __init__(
        self,
        model: pin.Model,
        dt: float = 1e-3,
        substeps: int = 1,
        effort_limit: np.ndarray | float | None = None,
        actuated: np.ndarray | None = None,
        passive: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
        friction: tuple[np.ndarray, np.ndarray, float] | None = None,
    ):
        if model.nq != model.nv:
            raise ConfigError(
                "the plant integrates revolute joints only (nq = nv); lock the other joints"
            )
        if not (dt > 0.0 and np.isfinite(dt)):
            raise ConfigError(f"plant step dt = {dt} must be positive")
        if int(substeps) != substeps or substeps < 1:
            raise ConfigError(f"plant substeps = {substeps} must be a positive integer")
        self.model = model
        self.data = model.createData()
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.actuated = None if actuated is None else np.asarray(actuated, dtype=int)
        n_act = model.nv if self.actuated is None else len(self.actuated)
        self.n_actuated = n_act
        if effort_limit is None:
            limit = np.asarray(model.effortLimit)
            limit = limit if self.actuated is None else limit[self.actuated]
        else:
            limit = effort_limit
        self.effort_limit = np.broadcast_to(np.asarray(limit, dtype=float), (n_act,)).copy()
        self._spring = None
        if passive is not None and len(passive[0]):
            index, stiffness, rest, damping = (np.asarray(a, dtype=float) for a in passive)
            k, r, b = np.zeros(model.nv), np.zeros(model.nv), np.zeros(model.nv)
            idx = index.astype(int)
            k[idx], r[idx], b[idx] = stiffness, rest, damping
            self._spring = (-k, r, -b)
        self._friction = None
        if friction is not None:
            viscous, coulomb, v_eps = friction
            index = np.arange(model.nv) if self.actuated is None else self.actuated
            b, c = np.zeros(model.nv), np.zeros(model.nv)
            b[index] = np.broadcast_to(np.asarray(viscous, dtype=float), (n_act,))
            c[index] = np.broadcast_to(np.asarray(coulomb, dtype=float), (n_act,))
            if np.any(b < 0.0) or np.any(c < 0.0) or not float(v_eps) > 0.0:
                raise ConfigError(
                    "friction needs viscous >= 0, coulomb >= 0 [N·m] and v_eps > 0 [rad/s], got "
                    f"{viscous}, {coulomb}, {v_eps}"
                )
            if np.any(b > 0.0) or np.any(c > 0.0):
                self._friction = (-b, -c, 1.0 / float(v_eps))
                if self._spring is None:
                    z = np.zeros(model.nv)
                    self._spring = (z, z, z)
        if np.any(self.effort_limit <= 0.0):
            raise ConfigError(f"effort limits {self.effort_limit} must be positive")
        self._neg_limit = -self.effort_limit
        self.q = pin.neutral(model)
        self.v = np.zeros(model.nv)
        self.t = 0.0

    @classmethod
    def stack(cls, plants: Sequence[Plant]) -> Plant:
        """One plant that integrates ``plants`` together (their models may differ: B plants).

        Every member must share the step, the substeps, the joint structure (nq, nv, the
        actuated joints) and whether it has springs or friction; the effort limits, springs and
        friction are per run. Each RK4 stage makes one ``pinocchio.aba`` call on the stack of the
        runs' own models (:func:`exopin.model.stack.stacked_model`: subtree b is run b's model,
        so Pinocchio stays the plant and its result for run b is bit-identical to ABA on that
        model alone); the rest of the step is element-wise on (B, nv) arrays, so run b is
        bit-identical to the same plant alone.

        Raises:
            ConfigError: an empty list or members that differ in structure.
        """
        plants = list(plants)
        if not plants:
            raise ConfigError("a batch of plants needs at least one member")
        first = plants[0]
        for other in plants[1:]:
            same = (
                other.dt == first.dt
                and other.substeps == first.substeps
                and other.model.nq == first.model.nq
                and other.model.nv == first.model.nv
                and np.array_equal(
                    -1 if other.actuated is None else other.actuated,
                    -1 if first.actuated is None else first.actuated,
                )
                and (other._spring is None) == (first._spring is None)
                and (other._friction is None) == (first._friction is None)
            )
            if not same:
                raise ConfigError(
                    "the plants of a batch must share dt, substeps, the joints and whether they "
                    "have springs or friction; run the others in another batch"
                )
        out = cls.__new__(cls)
        out.__dict__.update(first.__dict__)
        out.batch = len(plants)
        out.models = [p.model for p in plants]
        out._data0 = first.model.createData()
        out._stacks = stacks(out.models)  # one ABA call per stack of up to STACK runs
        out.effort_limit = np.stack([p.effort_limit for p in plants])
        out._neg_limit = -out.effort_limit
        if first._spring is not None:
            out._spring = tuple(np.stack([p._spring[i] for p in plants]) for i in range(3))
        if first._friction is not None:
            out._friction = (
                np.stack([p._friction[0] for p in plants]),
                np.stack([p._friction[1] for p in plants]),
                np.array([[p._friction[2]] for p in plants]),
            )
        out.q = np.stack([p.q for p in plants])
        out.v = np.stack([p.v for p in plants])
        out.active = np.ones(out.batch, dtype=bool)
        out._all_active = True
        out._aba = out._aba_batch
        return out

    def _aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """θ̈ = ABA(θ, θ̇, τ) of the model (one run)."""
        return pin.aba(self.model, self.data, q, v, tau)

    def _aba_batch(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """θ̈ of every active run of a batch, one ABA call per stack of runs; 0 elsewhere.

        A stack holds up to :data:`exopin.model.stack.STACK` runs' models as subtrees of one
        model; one call on it costs about half of a loop of ``pinocchio.aba`` over the same runs
        (``exopin benchmark`` measures both). Pinocchio's ``abaInParallel`` takes one model per
        thread, not per column, so it cannot integrate B sampled plants.
        """
        if self.batch == 1 and self._all_active:  # one call on the model itself: the single run
            return pin.aba(self.model, self._data0, q[0], v[0], tau[0])[None]
        if not self._all_active:  # a frozen (diverged) run gets a finite state, its θ̈ is 0
            keep = self.active[:, None]
            q, v, tau = np.where(keep, q, 0.0), np.where(keep, v, 0.0), np.where(keep, tau, 0.0)
        out = np.empty(q.shape)
        aba = pin.aba
        for rows, model, data in self._stacks:
            out[rows] = aba(
                model, data, q[rows].ravel(), v[rows].ravel(), tau[rows].ravel()
            ).reshape(-1, q.shape[1])
        if not self._all_active:
            out[~self.active] = 0.0
        return out

    def deactivate(self, b: int) -> None:
        """Stop integrating run b of a batch (diverged): its state is frozen from now on."""
        self.active[b] = False
        self._all_active = False
        self.v[b] = 0.0

    def reset(self, q0: np.ndarray, v0: np.ndarray | None = None, t0: float = 0.0) -> None:
        """Set the state θ, θ̇ ((nq,), or (B, nq) for a batch) and the time."""
        shape = (self.model.nq,) if self.batch is None else (self.batch, self.model.nq)
        self.q = np.array(np.broadcast_to(np.asarray(q0, dtype=float), shape))
        self.v = np.zeros(shape) if v0 is None else np.array(np.broadcast_to(v0, shape), float)
        self.t = float(t0)
        if self.batch is not None:
            self.active = np.ones(self.batch, dtype=bool)
            self._all_active = True

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        """Clip a torque to the actuator limits [N·m]."""
        return np.clip(tau, -self.effort_limit, self.effort_limit)

    def acceleration(self, q: np.ndarray, v: np.ndarray, generalized_force: np.ndarray):
        """θ̈ from ABA for the total joint torque (actuator + interaction − disturbance)."""
        return self._aba(q, v, generalized_force)

    def step(
        self,
        tau: np.ndarray,
        tau_e: np.ndarray | None = None,
        tau_d: np.ndarray | None = None,
    ) -> np.ndarray:
        """Advance the state by ``dt`` with the inputs held; return the applied (saturated) τ.

        Args:
            tau: the controller's torque [N·m] (saturated here).
            tau_e: the interaction torque the patient applies [N·m] (default 0).
            tau_d: the disturbance torque [N·m] (default 0), entering with a minus sign.
        """
        applied = np.minimum(np.maximum(tau, self._neg_limit), self.effort_limit)  # saturate
        u = applied
        if tau_e is not None:
            u = u + tau_e
        if tau_d is not None:
            u = u - tau_d
        if self.actuated is not None:
            full = np.zeros((*np.shape(u)[:-1], self.model.nv))
            full[..., self.actuated] = u
            u = full
        if self._spring is not None:
            return self._step_with_springs(u, applied)
        h = self.dt / self.substeps
        hh, h2_6 = 0.5 * h, h * h / 6.0
        aba = self._aba
        q, v = self.q, self.v
        for _ in range(self.substeps):
            # Classical RK4 for q̈ = f(q, q̇), with the position stages written in terms of the
            # accelerations: v2 = v + h/2 a1, v3 = v + h/2 a2, v4 = v + h a3, so that
            # q_{k+1} = q + h v + h²/6 (a1 + a2 + a3) (the same method, fewer array operations).
            a1 = aba(q, v, u)
            q2 = q + hh * v
            a2 = aba(q2, v + hh * a1, u)
            a3 = aba(q2 + (hh * hh) * a1, v + hh * a2, u)
            qhv = q + h * v
            a4 = aba(qhv + (h * hh) * a2, v + h * a3, u)
            q = qhv + h2_6 * (a1 + a2 + a3)
            v = v + (h / 6.0) * (a1 + 2.0 * (a2 + a3) + a4)
        self.q, self.v = q, v
        self.t += self.dt
        return applied

    def _step_with_springs(self, u: np.ndarray, applied: np.ndarray) -> np.ndarray:
        """The RK4 step of :meth:`step` with the state-dependent joint torques in every stage.

        These are the passive springs and dampers and, if given, the joints' friction.
        """
        neg_k, rest, neg_b = self._spring
        h = self.dt / self.substeps
        aba = self._aba
        if self._friction is None:

            def f(q, v):
                return aba(q, v, u + neg_k * (q - rest) + neg_b * v)

        else:
            neg_visc, neg_coul, inv_eps = self._friction

            def f(q, v):
                tau = u + neg_k * (q - rest) + (neg_b + neg_visc) * v
                return aba(q, v, tau + neg_coul * np.tanh(v * inv_eps))

        q, v = self.q, self.v
        for _ in range(self.substeps):
            a1 = f(q, v)
            v2 = v + 0.5 * h * a1
            a2 = f(q + 0.5 * h * v, v2)
            v3 = v + 0.5 * h * a2
            a3 = f(q + 0.5 * h * v2, v3)
            v4 = v + h * a3
            a4 = f(q + h * v3, v4)
            q = q + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        self.q, self.v = q, v
        self.t += self.dt
        return applied

    def active_state(self) -> tuple[np.ndarray, np.ndarray]:
        """θ and θ̇ of the actuated joints (the plant's own arrays when every joint is actuated)."""
        if self.actuated is None:
            return self.q, self.v
        return self.q[..., self.actuated], self.v[..., self.actuated]

    def spring_energy(self) -> float:
        """Potential energy stored in the passive springs [J]."""
        if self._spring is None:
            return 0.0
        neg_k, rest, _ = self._spring
        return float(-0.5 * neg_k @ (self.q - rest) ** 2)

    def energy(self) -> float:
        """Kinetic plus gravitational potential energy of the current state [J]."""
        kinetic = pin.computeKineticEnergy(self.model, self.data, self.q, self.v)
        potential = pin.computePotentialEnergy(self.model, self.data, self.q)
        return float(kinetic + potential) + self.spring_energy()
