r"""Passivity of the impedance loop with a patient pushing: its energy balance and an energy tank.

The admittance loop of eq 31, M_d ξ̈ + C_d ξ̇ + K_d ξ = τ_e with ξ = θ_r − θ_d, stores

.. math::

    H = ½\,\dot ξ^T M_d \dot ξ + ½\,ξ^T K_d ξ \quad [J],

receives the power τ_eᵀ ξ̇ = τ_eᵀ(θ̇_r − θ̇_d) from the patient and dissipates ξ̇ᵀ C_d ξ̇. Along
its solutions

.. math::

    \dot H = τ_e^T \dot ξ − \dot ξ^T C_d \dot ξ
             + \underbrace{½\,\dot ξ^T \dot M_d \dot ξ + ½\,ξ^T \dot K_d ξ}_{\text{produced}},

so a varying impedance produces energy wherever the last term is positive: Theorem 2 (τ_e = 0)
does not see it. Per control tick, with τ_e held (zero-order hold, as the loop applies it):

- input E_in,k = τ_e,kᵀ (ξ_{k+1} − ξ_k), exact (τ_e is constant over the tick);
- dissipation D_k = ∫ ξ̇ᵀ C_d ξ̇ dt over the tick = z_kᵀ W_k z_k, z = [ξ; ξ̇; τ_e], exact for the
  tick's linear system by Van Loan's integral (C. F. Van Loan, "Computing integrals involving the
  matrix exponential", IEEE TAC 1978) computed with ``scipy.linalg.expm``;
- produced P_k = (H_{k+1} − H_k) − E_in,k + D_k, zero to rounding for a constant impedance.

:class:`EnergyTank` is the guard of Ferraguti, Secchi, Fantuzzi, "A tank-based approach to
impedance control with variable stiffness", ICRA 2013, in discrete form: the tank T ≥ T_min is
filled by the loop's dissipation (and by energy released when the impedance changes), and a
change of (M_d, K_d) that would raise H by ΔH is allowed only if T − ΔH ≥ T_min; otherwise the
impedance in use is held until the tank can pay. Then H + T − Σ E_in never increases: the loop
is passive with respect to (τ_e, ξ̇) whatever the schedule does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from exopin.errors import ConfigError

__all__ = [
    "EnergyTank",
    "augmented_systems",
    "ImpedanceEnergy",
    "dissipation_matrices",
    "impedance_energy",
    "production_by_joint",
    "storage",
    "tabulated_energy",
]


def storage(xi: np.ndarray, xi_dot: np.ndarray, M_d: np.ndarray, K_d: np.ndarray) -> np.ndarray:
    """H = ½ ξ̇ᵀM_dξ̇ + ½ ξᵀK_dξ [J]; ξ (…, n) [rad], matrices (…, n, n), broadcast."""
    return 0.5 * (
        np.einsum("...i,...ij,...j->...", xi_dot, M_d, xi_dot)
        + np.einsum("...i,...ij,...j->...", xi, K_d, xi)
    )


def augmented_systems(Md: np.ndarray, Cd: np.ndarray, Kd: np.ndarray) -> np.ndarray:
    """F = [[A, B], [0, 0]] of z = [ξ; ξ̇; τ_e] with τ_e held, for stacked triples (k, n, n).

    A = [[0, I], [−M_d⁻¹K_d, −M_d⁻¹C_d]], B = [0; M_d⁻¹] (eq 31 as a first-order system).
    """
    k, n, _ = Md.shape
    rhs = np.concatenate([Kd, Cd, np.broadcast_to(np.eye(n), (k, n, n))], axis=2)
    solved = np.linalg.solve(Md, rhs)
    F = np.zeros((k, 3 * n, 3 * n))
    F[:, :n, n : 2 * n] = np.eye(n)
    F[:, n : 2 * n, : 2 * n] = -solved[:, :, : 2 * n]
    F[:, n : 2 * n, 2 * n :] = solved[:, :, 2 * n :]
    return F


def dissipation_matrices(F: np.ndarray, C_d: np.ndarray, dt: float) -> np.ndarray:
    """W_k with D_k = z_kᵀ W_k z_k = ∫₀^dt ξ̇ᵀ C_d ξ̇ ds along ż = F_k z (Van Loan).

    Args:
        F: the augmented system matrices [[A, B], [0, 0]] of z = [ξ; ξ̇; τ_e], shape (k, 3n, 3n).
        C_d: the damping used over each tick, shape (k, n, n) [N·m·s/rad].
        dt: the tick [s].
    """
    k, m, _ = F.shape
    n = C_d.shape[1]
    Q = np.zeros((k, m, m))
    Q[:, n : 2 * n, n : 2 * n] = C_d
    big = np.zeros((k, 2 * m, 2 * m))
    big[:, :m, :m] = -F.transpose(0, 2, 1)
    big[:, :m, m:] = Q
    big[:, m:, m:] = F
    E = scipy.linalg.expm(big * dt)
    W = E[:, m:, m:].transpose(0, 2, 1) @ E[:, :m, m:]
    return 0.5 * (W + W.transpose(0, 2, 1))


@dataclass
class EnergyTank:
    """An energy tank T [J] (Ferraguti et al. 2013) guarding the impedance variation.

    **Batches.** :meth:`stack` makes one tank per run of a batch of B runs: every attribute is
    then a (B,) array, :meth:`request` takes a (B,) ΔH and returns a (B,) bool, and
    :meth:`fill` a (B,) dissipation; each row follows the rules of a tank alone, bit for bit.

    Attributes:
        initial: T(0) [J]; minimum: T_min [J] (the tank never goes below); maximum: T_max [J]
            (the tank stops filling there; ``np.inf``: no cap).
        harvest: the share of the loop's dissipation that fills the tank, in [0, 1]: 1 is
            Ferraguti et al.'s tank; 0 makes it a fixed budget T(0) − T_min for the whole run.
        energy: the current T [J] (a float for one tank, (B,) for a stacked one).
        batch: B for a stacked tank, None for one built directly.
    """

    initial: float = 1.0
    minimum: float = 0.01
    maximum: float = 2.0
    harvest: float = 1.0

    def __post_init__(self):
        if not (0.0 <= self.minimum <= self.initial <= self.maximum):
            raise ConfigError(
                "the energy tank needs 0 <= minimum <= initial <= maximum [J], got "
                f"{self.minimum}, {self.initial}, {self.maximum}"
            )
        if not 0.0 <= self.harvest <= 1.0:
            raise ConfigError(f"the energy tank's harvest = {self.harvest} must be in [0, 1]")
        self.energy = float(self.initial)
        self.batch = None

    @classmethod
    def stack(cls, tanks: Sequence[EnergyTank]) -> EnergyTank:
        """One tank per run of a batch, in order, each at its initial level.

        The members are not changed.

        Raises:
            ConfigError: an empty batch, or a member that is not an EnergyTank of one run.
        """
        tanks = list(tanks)
        if not tanks:
            raise ConfigError("a batch of energy tanks needs at least one member")
        for tank in tanks:
            if not isinstance(tank, EnergyTank) or tank.batch is not None:
                raise ConfigError(
                    "a batch of energy tanks holds EnergyTank objects of one run each, got "
                    f"{tank!r}"
                )
        new = cls.__new__(cls)
        for name in ("initial", "minimum", "maximum", "harvest"):
            setattr(new, name, np.array([float(getattr(t, name)) for t in tanks]))
        new.energy = new.initial.copy()
        new.batch = len(tanks)
        return new

    def reset(self) -> None:
        """Refill the tank to its initial level."""
        if self.batch is None:
            self.energy = float(self.initial)
        else:
            self.energy[:] = self.initial

    def request(self, delta_h, where=None):
        """Pay ΔH [J] for a change of impedance if the tank can; a release (ΔH ≤ 0) fills it.

        Args:
            delta_h: ΔH [J], a float for one tank, (B,) for a stacked one.
            where: stacked tanks only: the (B,) bool rows that ask (the others are left alone
                and get False); None: every row.

        Returns:
            Whether the change is allowed (paid, or a release): a bool, or (B,) bools.
        """
        if self.batch is None:
            if delta_h <= 0.0:
                self.energy = min(self.energy - delta_h, self.maximum)
                return True
            if self.energy - delta_h >= self.minimum:
                self.energy -= delta_h
                return True
            return False
        # Element-wise, no errstate (it would double the cost): a NaN ΔH compares False, so it
        # is refused and changes nothing; the closed loop runs under np.errstate anyway.
        release = delta_h <= 0.0
        paid = self.energy - delta_h
        ok = paid >= self.minimum
        ok |= release
        if where is not None:
            ok &= where
        np.minimum(paid, self.maximum, out=paid, where=release)  # a release fills up to T_max
        np.copyto(self.energy, paid, where=ok)
        return ok

    def fill(self, dissipated) -> None:
        """Add the harvested share of the energy dissipated over a tick [J] (up to the maximum).

        Args:
            dissipated: the energy [J], a float for one tank, (B,) for a stacked one.
        """
        if self.batch is None:
            self.energy = min(self.energy + self.harvest * dissipated, self.maximum)
            return
        np.minimum(self.energy + self.harvest * dissipated, self.maximum, out=self.energy)


@dataclass
class ImpedanceEnergy:
    """The per-tick energy balance of an impedance loop (see the module doc), each (K−1,) [J].

    Attributes:
        t: tick times t_k [s]; period: the gait period T [s].
        storage: H at every tick, shape (K,) [J].
        input: E_in,k; dissipation: D_k; produced: P_k.
    """

    t: np.ndarray
    period: float
    storage: np.ndarray
    input: np.ndarray
    dissipation: np.ndarray
    produced: np.ndarray

    @property
    def residual(self) -> float:
        """max_k |ΔH_k − E_in,k + D_k − P_k| (zero by construction; a self-check) [J]."""
        dh = np.diff(self.storage)
        return float(np.max(np.abs(dh - self.input + self.dissipation - self.produced)))

    def total_produced(self) -> float:
        """Σ max(P_k, 0): the energy the varying impedance put into the loop [J]."""
        return float(np.sum(np.clip(self.produced, 0.0, None)))

    def produced_by_phase(self, bins: int = 10) -> np.ndarray:
        """Σ max(P_k, 0) per gait-phase bin of width 1/bins [J] (where the energy is produced)."""
        phase = np.mod(self.t[:-1] / self.period, 1.0)
        index = np.minimum((phase * bins).astype(int), bins - 1)
        return np.bincount(index, weights=np.clip(self.produced, 0.0, None), minlength=bins)


def impedance_energy(
    t: np.ndarray,
    period: float,
    xi: np.ndarray,
    xi_dot: np.ndarray,
    tau_e: np.ndarray,
    Md: np.ndarray,
    Cd: np.ndarray,
    Kd: np.ndarray,
    F: np.ndarray,
) -> ImpedanceEnergy:
    """The energy balance of a logged impedance loop.

    Args:
        t: tick times [s], shape (K,).
        period: the gait period T [s].
        xi: ξ at every tick [rad], shape (K, n).
        xi_dot: ξ̇ at every tick [rad/s], shape (K, n).
        tau_e: the measured τ_e that drove the loop [N·m], shape (K, n).
        Md: M_d at every tick (for H) [kg·m²], shape (K, n, n).
        Cd: the damping over each tick [N·m·s/rad], shape (K, n, n) (the last one is unused).
        Kd: K_d at every tick (for H) [N·m/rad], shape (K, n, n).
        F: the augmented system matrix of each tick, shape (K, 3n, 3n) (the last unused).
    """
    dt = float(t[1] - t[0])
    H = storage(xi, xi_dot, Md, Kd)
    e_in = np.einsum("ki,ki->k", tau_e[:-1], np.diff(xi, axis=0))
    z = np.concatenate([xi, xi_dot, tau_e], axis=1)[:-1]
    W = dissipation_matrices(F[:-1], Cd[:-1], dt)
    diss = np.einsum("ki,kij,kj->k", z, W, z)
    produced = np.diff(H) - e_in + diss
    return ImpedanceEnergy(np.asarray(t), float(period), H, e_in, diss, produced)


def tabulated_energy(
    t: np.ndarray,
    period: float,
    xi: np.ndarray,
    xi_dot: np.ndarray,
    tau_e: np.ndarray,
    table: object,
) -> ImpedanceEnergy:
    """:func:`impedance_energy` of a run with a tabulated impedance, as the loop integrated it.

    The loop's exponential midpoint rule uses, over the tick from t_k, the mean of the systems at
    the table entries i_k = round(t_k/dt) mod k and i_k + 1; the dissipation is computed for that
    same system with C_d = ½(C_d,i + C_d,i+1), and H with the samples at t_k.

    Args:
        t: tick times [s], shape (K,).
        period: the gait period [s].
        xi: ξ [rad], shape (K, n).
        xi_dot: ξ̇ [rad/s], shape (K, n).
        tau_e: the measured τ_e [N·m], shape (K, n).
        table: a :class:`exopin.control.TabulatedImpedance` (its Md, Cd, Kd, dt, k).
    """
    idx = np.rint(np.asarray(t) / table.dt).astype(int) % table.k
    nxt = (idx + 1) % table.k
    F_table = augmented_systems(table.Md, table.Cd, table.Kd)
    F = 0.5 * (F_table[idx] + F_table[nxt])
    Cd = 0.5 * (table.Cd[idx] + table.Cd[nxt])
    return impedance_energy(t, period, xi, xi_dot, tau_e, table.Md[idx], Cd, table.Kd[idx], F)


def production_by_joint(
    t: np.ndarray, xi: np.ndarray, xi_dot: np.ndarray, table: object
) -> np.ndarray:
    """Σ_k max(p_jk, 0) per joint [J], p_jk = ½ ξ̇_j² ΔM_d,jj + ½ ξ_j² ΔK_d,jj over each tick.

    The first-order, diagonal share of the produced energy (where the varying stiffness and
    inertia inject it, joint by joint; off-diagonal terms are left out).
    """
    idx = np.rint(np.asarray(t) / table.dt).astype(int) % table.k
    nxt = (idx + 1) % table.k
    dM = np.diagonal(table.Md[nxt] - table.Md[idx], axis1=1, axis2=2)
    dK = np.diagonal(table.Kd[nxt] - table.Kd[idx], axis1=1, axis2=2)
    p = 0.5 * (xi_dot**2 * dM + xi**2 * dK)
    return np.clip(p, 0.0, None).sum(axis=0)
