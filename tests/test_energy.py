"""Energy balance of the impedance loop (eq 31) and the energy tank: identities to rounding."""

import numpy as np
import pytest

from exopin.control import FixedImpedance, ImpedanceController, TabulatedImpedance
from exopin.control.base import Controller, Measurement
from exopin.control.energy import EnergyTank, augmented_systems, impedance_energy, storage
from exopin.errors import ConfigError

DT, T = 1e-3, 0.25  # a short period: a small table (the expm precomputation is per entry)


class Zero(Controller):
    """An inner controller that asks for nothing (the outer loop is what is tested)."""

    name = "zero"

    def __init__(self, n):
        self.n = n

    def reset(self, dt):
        pass

    def step(self, m):
        return np.zeros(self.n)


def _push(t):
    """A patient pushing: a smooth τ_e [N·m] with several frequencies, on 2 joints."""
    return np.column_stack(
        [8.0 * np.sin(2 * np.pi * 1.3 * t) + 3.0, 5.0 * np.sin(2 * np.pi * 2.1 * t + 1.0)]
    )


def _drive(controller, tau_e):
    """Step the loop; return ξ, ξ̇ at every tick, the tank level and the dissipation."""
    controller.reset(DT)
    m = Measurement(2)
    xi, xid, tank, diss = [], [], [], []
    for k, u in enumerate(tau_e):
        m.t = k * DT
        m.q_ref[:] = m.qd_ref[:] = m.qdd_ref[:] = 0.0
        m.tau_e[:] = u
        controller.step(m)
        xi.append(controller.xi.copy())
        xid.append(controller.xi_dot.copy())
        tank.append(controller.tank_energy)
        diss.append(controller.dissipated)
    return np.array(xi), np.array(xid), np.array(tank), np.array(diss)


def _variable(damping=(20.0, 10.0)):
    """K_d and M_d varying over the period, C_d constant (SPD on the whole table)."""
    k = int(round(T / DT))
    phase = np.arange(k) * DT / T
    Md = np.array([np.diag([1.0 + 0.3 * np.sin(2 * np.pi * p), 0.5]) for p in phase])
    Cd = np.broadcast_to(np.diag(damping), (k, 2, 2)).copy()
    Kd = np.array(
        [np.diag([300 + 200 * np.sin(2 * np.pi * p), 150 + 100 * np.cos(4 * np.pi * p)])
         for p in phase]
    )  # fmt: skip
    return TabulatedImpedance(T, DT, Md, Cd, Kd)


def test_energy_balance_closes_for_a_constant_impedance():
    """ΔH = τ_eᵀΔξ − ∫ξ̇ᵀC_dξ̇ per tick, to rounding: nothing is produced."""
    imp = FixedImpedance([[1.0, 0.1], [0.1, 0.6]], [[20.0, 2.0], [2.0, 10.0]], np.diag([300, 150]))
    t = np.arange(3000) * DT
    tau = _push(t)
    xi, xid, _, _ = _drive(ImpedanceController(Zero(2), imp), tau)
    K = len(t)
    stack = [np.broadcast_to(a, (K, 2, 2)) for a in (imp.M_d, imp.C_d, imp.K_d)]
    F = augmented_systems(*stack)
    e = impedance_energy(t, T, xi, xid, tau, stack[0], stack[1], stack[2], F)
    scale = np.max(np.abs(e.input))
    print(f"max |P_k| = {np.max(np.abs(e.produced)):.2e} J (input per tick up to {scale:.2e} J)")
    # rounding only: measured 1.6e-16 J against inputs up to 4.4e-3 J per tick and a storage
    # of 0.34 J (ulp 6e-17); 1e-11 J leaves 1e5× and is still far below a varying triple's
    # ~1e-3 J per tick (next test)
    assert np.max(np.abs(e.produced)) < 1e-11 * max(scale, 1.0)
    assert e.residual < 1e-12  # measured 0
    assert np.all(e.dissipation >= -1e-15)  # rounding slack at 0; smallest measured 2e-7 J
    # The storage is what it says: ½ξ̇ᵀM_dξ̇ + ½ξᵀK_dξ, at one tick by hand.
    k = 1234
    h = 0.5 * xid[k] @ imp.M_d @ xid[k] + 0.5 * xi[k] @ imp.K_d @ xi[k]
    assert e.storage[k] == pytest.approx(h, rel=1e-14)  # the same quadratic form: measured equal


def test_a_varying_impedance_produces_energy_and_the_analysis_finds_it():
    """Midpoint integration of a varying triple: P_k ≈ ½ξ̇ᵀΔM_dξ̇ + ½ξᵀΔK_dξ, and Σ P_k > 0."""
    imp = _variable()
    t = np.arange(3000) * DT
    tau = _push(t)
    xi, xid, _, _ = _drive(ImpedanceController(Zero(2), imp), tau)
    idx = np.rint(t / DT).astype(int) % imp.k
    nxt = (idx + 1) % imp.k
    Md, Cd, Kd = imp.Md[idx], 0.5 * (imp.Cd[idx] + imp.Cd[nxt]), imp.Kd[idx]
    F = 0.5 * (augmented_systems(imp.Md, imp.Cd, imp.Kd)[idx]
               + augmented_systems(imp.Md, imp.Cd, imp.Kd)[nxt])  # fmt: skip
    e = impedance_energy(t, T, xi, xid, tau, Md, Cd, Kd, F)
    predicted = (
        0.5
        * (
            np.einsum("ki,kij,kj->k", xid, imp.Md[nxt] - imp.Md[idx], xid)
            + np.einsum("ki,kij,kj->k", xi, imp.Kd[nxt] - imp.Kd[idx], xi)
        )[:-1]
    )
    print(f"Σ P = {e.produced.sum():.4e} J, first-order prediction {predicted.sum():.4e} J")
    assert e.total_produced() > 0.0  # measured 2.86 J
    # first order in the table step: measured 1.0 % off (1.459 J against 1.444 J); 5 % leaves
    # 5× while a missing ΔM_d or ΔK_d term changes the sum by ~50 %
    assert e.produced.sum() == pytest.approx(predicted.sum(), rel=0.05)
    # a regrouping of the same terms: measured equal; 1e-12 for summation order
    assert e.produced_by_phase(10).sum() == pytest.approx(e.total_produced(), rel=1e-12)


def test_the_tank_keeps_the_loop_passive():
    """T never drops below T_min; a small tank holds the schedule, a huge one never does."""
    imp = _variable()
    t = np.arange(3000) * DT
    tau = _push(t)
    for initial, maximum in ((0.02, 0.03), (1e6, np.inf)):
        tank = EnergyTank(initial=initial, minimum=0.01, maximum=maximum)
        c = ImpedanceController(Zero(2), imp, tank=tank)
        xi, xid, level, diss = _drive(c, tau)
        # 1e-12 J: rounding slack at the bound (here and below); measured ≥ 9e-4 J above T_min,
        # at T_max exactly, and produced 4.7 J below initial + dissipated
        assert np.all(level >= 0.01 - 1e-12)
        held = c.held_ticks
        print(f"tank {initial} J: held {held} ticks, produced {c.produced_energy:.4f} J")
        if initial < 1.0:
            assert held > 0
            assert np.all(level <= maximum + 1e-12)
            assert c.produced_energy <= initial + diss.sum() + 1e-12
        else:
            assert held == 0


def test_the_tank_invariant_tick_by_tick():
    """Σ_k = H(x_k, triple in use) + T_k − D_k − Σ_{j<k} E_in,j is the same at every tick."""
    imp = _variable(damping=(1.0, 0.5))  # little dissipation: the tank runs dry
    t = np.arange(2000) * DT
    tau = _push(t)
    c = ImpedanceController(Zero(2), imp, tank=EnergyTank(0.05, 0.01, np.inf))
    c.reset(DT)
    m = Measurement(2)
    values = []
    e_in = 0.0
    prev_xi = None
    for k, u in enumerate(tau):
        m.t = k * DT
        m.q_ref[:] = m.qd_ref[:] = m.qdd_ref[:] = 0.0
        m.tau_e[:] = u
        c.step(m)
        if prev_xi is not None:
            e_in += tau[k - 1] @ (c.xi - prev_xi)
        prev_xi = c.xi.copy()
        H = storage(c.xi, c.xi_dot, imp.Md[c.in_use], imp.Kd[c.in_use])
        values.append(H + c.tank_energy - c.dissipated - e_in)
    values = np.array(values)
    assert c.held_ticks > 0
    # terms of order 1.7 J summed over 2000 ticks: measured 8.3e-15 J of drift; 1e-12 J is
    # 120× that and ≪ one tick's energy exchange (~1e-3 J: 1.7 J over 2000 ticks)
    assert np.max(np.abs(values - values[0])) < 1e-12


def test_tank_checks_its_levels():
    with pytest.raises(ConfigError, match="tank"):
        EnergyTank(initial=0.0, minimum=0.1, maximum=1.0)


def test_a_budget_tank_caps_the_produced_energy():
    """Without harvesting the tank is a budget: net energy paid = T(0) − T(end) ≤ T(0) − T_min."""
    imp = _variable()
    t = np.arange(3000) * DT
    produced = {}
    for label, tank in (
        ("budget", EnergyTank(0.11, 0.01, np.inf, harvest=0.0)),
        ("unlimited", EnergyTank(1e9, 0.0, np.inf)),
    ):
        c = ImpedanceController(Zero(2), imp, tank=tank)
        _, _, level, _ = _drive(c, _push(t))
        produced[label] = c.produced_energy
        if label == "budget":
            assert c.held_ticks > 0
            # rounding slack at T_min (measured 5.3e-6 J above it)
            assert np.all(level >= 0.01 - 1e-15)
            net = c.produced_energy - c.released_energy
            # bookkeeping identity: measured 8e-16 J off; 1e-12 J of summation slack
            assert net == pytest.approx(0.11 - level[-1], abs=1e-12)
            assert net <= 0.1 + 1e-12  # the budget T(0) − T_min (measured 0.0997 J)
    assert produced["budget"] < produced["unlimited"]


def test_tank_switched_on_from_the_configuration():
    from exopin.io.config import load_config
    from exopin.scenario import make_controller

    config = load_config(overrides={"tank.enabled": True, "tank.initial": 0.5})
    from exopin.scenario import build_impedance, build_reference, build_robot, impedance_table

    robot = build_robot(config)
    ref = build_reference(config, robot)
    table = impedance_table(build_impedance(config, robot, ref.period), ref.period, 1e-3)
    ctrl = make_controller("imp-asmc", robot, config, table)
    assert ctrl.tank is not None and ctrl.tank.initial == 0.5
    off = make_controller("imp-asmc", robot, load_config(), table)
    assert off.tank is None
