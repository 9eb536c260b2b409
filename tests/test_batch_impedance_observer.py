"""Batches of the impedance outer loop (IMP-X), its energy tank and the extended state observer.

Per component (the batch protocol of exopin.control.base.Controller): (a) a stacked batch of B
= 5 members with different per-run
parameters against each member alone as ``stack([m])``, bit for bit, on every output and state at
every tick; (b) ``stack([m])`` against the member built directly ((n,) arrays), bit for bit;
(c) a NaN (or inf) row leaves the other rows unchanged; (d) ``stack`` refuses members that differ
in a structural option; (e) one row of a batched step against the law computed by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from exopin.control import (
    ASMC,
    ASMCGains,
    FixedImpedance,
    ImpedanceController,
    TabulatedImpedance,
)
from exopin.control.base import (
    Controller,
    Measurement,
    check_members,
    same_option,
    stack_rows,
)
from exopin.control.energy import EnergyTank
from exopin.control.observer import ExtendedStateObserver
from exopin.errors import ConfigError

N, DT, B = 3, 1e-3, 5
PERIOD = 0.1  # a table of k = 100 entries: the runs below wrap around it
TICKS = 150


# --- helpers ---------------------------------------------------------------------------------


class PD(Controller):
    """A tiny stackable inner controller: τ = Kp (θ_r − θ) + Kd (θ̇_r − θ̇) + θ̈_r, per run."""

    name = "pd"

    def __init__(self, n: int, kp, kd):
        self.n = n
        self.kp = stack_rows([kp], n, "kp")[0]
        self.kd = stack_rows([kd], n, "kd")[0]

    @classmethod
    def stack(cls, members):
        members = check_members(members, cls)
        new = cls.__new__(cls)
        new.n = same_option(members, "n", "joint count n")
        new.kp = stack_rows([m.kp for m in members], new.n, "kp")
        new.kd = stack_rows([m.kd for m in members], new.n, "kd")
        new.batch = len(members)
        return new

    def reset(self, dt):
        self._tau = np.zeros(self.kp.shape)
        self._tmp = np.zeros(self.kp.shape)

    def step(self, m):
        np.subtract(m.q_ref, m.q, out=self._tau)
        self._tau *= self.kp
        np.subtract(m.qd_ref, m.qd, out=self._tmp)
        self._tmp *= self.kd
        self._tau += self._tmp
        self._tau += m.qdd_ref
        return self._tau


def _spd(rng, low, high):
    basis, _ = np.linalg.qr(rng.normal(size=(N, N)))
    return basis @ np.diag(rng.uniform(low, high, N)) @ basis.T


def _table(seed: int, damping: float = 1.0) -> TabulatedImpedance:
    """A smooth periodic impedance with full matrices; ``seed`` changes every matrix."""
    rng = np.random.default_rng(seed)
    M0, C0, K0 = _spd(rng, 0.3, 1.5), damping * _spd(rng, 2.0, 8.0), _spd(rng, 30.0, 150.0)
    k = int(round(PERIOD / DT))
    phase = 2 * np.pi * np.arange(k) / k
    a, b = rng.uniform(0.1, 0.4, 2)
    Md = np.array([M0 * (1 + a * math.sin(p)) for p in phase])
    Cd = np.array([C0 * (1 + 0.3 * math.cos(p)) for p in phase])
    Kd = np.array([K0 * (1 + b * math.sin(p + 0.5)) for p in phase])
    return TabulatedImpedance(PERIOD, DT, Md, Cd, Kd)


def _fixed(seed: int) -> FixedImpedance:
    rng = np.random.default_rng(seed)
    return FixedImpedance(_spd(rng, 0.3, 1.5), _spd(rng, 2.0, 8.0), _spd(rng, 30.0, 150.0))


def _inputs(seed: int, rows: int, ticks: int = TICKS) -> dict[str, np.ndarray]:
    """Random-but-seeded measurements for ``rows`` runs: each (ticks, rows, n)."""
    rng = np.random.default_rng(seed)
    t = np.arange(ticks) * DT
    push = 15.0 * np.sin(2 * np.pi * 7.0 * t[:, None, None] + rng.uniform(0, 6, (1, rows, N)))
    return {
        "q": rng.normal(0.0, 0.3, (ticks, rows, N)),
        "qd": rng.normal(0.0, 1.0, (ticks, rows, N)),
        "q_ref": rng.normal(0.0, 0.3, (ticks, rows, N)),
        "qd_ref": rng.normal(0.0, 1.0, (ticks, rows, N)),
        "qdd_ref": rng.normal(0.0, 5.0, (ticks, rows, N)),
        "tau_e": push + rng.normal(0.0, 2.0, (ticks, rows, N)),
    }


_IMP_STATE = ("xi", "xi_dot", "xi_ddot", "theta_r", "xu")
_TANK_STATE = ("produced_energy", "released_energy", "held_ticks", "tank_energy", "dissipated")


def _drive_impedance(ctrl, inputs, rows=None, reference_filter=None):
    """Step an impedance controller on ``inputs``; return every output and state, per tick.

    ``rows`` selects the runs fed to it (an index array: a batch; an int: one run, (n,) arrays;
    None: all). The returned arrays have shape (ticks, ...) with the controller's own shapes.
    """
    ctrl.reset(DT)
    ctrl.reference_filter = reference_filter
    sel = slice(None) if rows is None else rows
    batch = None if isinstance(rows, int) else len(inputs["q"][0, sel])
    m = Measurement(N, batch)
    out = {key: [] for key in ("tau", "q_r", "qd_r", "qdd_r", *_IMP_STATE, *_TANK_STATE)}
    for k in range(len(inputs["q"])):
        m.t = k * DT
        for key in ("q", "qd", "q_ref", "qd_ref", "qdd_ref", "tau_e"):
            getattr(m, key)[...] = inputs[key][k, sel]
        out["tau"].append(ctrl.step(m).copy())
        out["q_r"].append(m.q_ref.copy())
        out["qd_r"].append(m.qd_ref.copy())
        out["qdd_r"].append(m.qdd_ref.copy())
        for key in (*_IMP_STATE, *_TANK_STATE):
            out[key].append(np.array(getattr(ctrl, key), copy=True))
    return {key: np.array(v) for key, v in out.items()}


def _assert_rows_equal(batched: dict, alone: dict, b: int):
    """Row b of a batch's outputs equals a run alone (batch of one: its row 0), bit for bit."""
    for key, value in batched.items():
        other = alone[key]
        np.testing.assert_array_equal(value[:, b], other[:, 0], err_msg=key)


def _member(kind: str, b: int, tanks: bool = False) -> ImpedanceController:
    """Run b of a batch: per-run PD gains and, by ``kind``, a shared or per-run impedance."""
    rng = np.random.default_rng(100 + b)
    inner = PD(N, rng.uniform(50, 400, N), rng.uniform(2, 20, N))
    if kind == "shared-table":
        imp = _SHARED_TABLE
    elif kind == "table":
        imp = _table(b)
    elif kind == "shared-fixed":
        imp = _SHARED_FIXED
    else:
        imp = _fixed(b)
    tank = None
    if tanks:  # little damping, small and different tanks: some runs hold the schedule
        imp = _table(b, damping=0.05)
        tank = EnergyTank(initial=0.01 + 0.02 * b, minimum=0.01, maximum=np.inf, harvest=b / 5)
    return ImpedanceController(inner, imp, tank=tank)


_SHARED_TABLE = _table(42)
_SHARED_FIXED = _fixed(42)
KINDS = ["shared-table", "table", "shared-fixed", "fixed"]


# --- the impedance outer loop: (a), (b) --------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_impedance_batch_rows_are_the_runs_alone(kind):
    members = [_member(kind, b) for b in range(B)]
    inputs = _inputs(1, B)
    stacked = ImpedanceController.stack(members)
    assert stacked.batch == B and stacked.inner.batch == B
    assert (stacked.impedance is members[0].impedance) == kind.startswith("shared")
    batched = _drive_impedance(stacked, inputs)
    assert batched["xi"].shape == (TICKS, B, N) and batched["xu"].shape == (TICKS, B, 3 * N)
    # the rows differ (a mix-up of rows would be seen)
    assert not np.array_equal(batched["xi"][:, 0], batched["xi"][:, 1])
    assert np.max(np.abs(batched["xi"])) > 1e-3
    for b, member in enumerate(members):
        alone = _drive_impedance(ImpedanceController.stack([member]), inputs, rows=[b])
        _assert_rows_equal(batched, alone, b)
    # the members were not modified by stacking or by the batch's run
    assert members[0].batch is None and members[0].xi.shape == (N,)


@pytest.mark.parametrize("kind", KINDS)
def test_impedance_batch_of_one_is_the_run_built_directly(kind):
    member = _member(kind, 3)
    inputs = _inputs(2, 1)
    one = _drive_impedance(ImpedanceController.stack([member]), inputs)
    direct = _drive_impedance(member, inputs, rows=0)
    assert direct["xi"].shape == (TICKS, N) and isinstance(member.tank_energy, float)
    for key, value in direct.items():
        np.testing.assert_array_equal(one[key][:, 0], value, err_msg=key)


def test_impedance_rows_with_different_designs_match_shared_designs():
    """A per-run table ("bij,bj->bi") and a shared one ("ij,bj->bi") give the same row bits."""
    members = [_member("table", b) for b in range(B)]
    members[2] = ImpedanceController(members[2].inner, _SHARED_TABLE)
    inputs = _inputs(3, B)
    batched = _drive_impedance(ImpedanceController.stack(members), inputs)
    shared = ImpedanceController.stack([members[2]] * 3)  # one design: shared
    assert shared.impedance is _SHARED_TABLE
    alone = _drive_impedance(shared, inputs, rows=[2, 2, 2])
    for b in range(3):
        _assert_rows_equal(
            {k: v[:, 2:3] for k, v in batched.items()},
            {k: v[:, b : b + 1] for k, v in alone.items()},
            0,
        )


def test_equal_designs_are_shared():
    a, b = _table(7), _table(7)  # two objects, equal tables
    assert a is not b
    stacked = ImpedanceController.stack([ImpedanceController(PD(N, 1, 1), imp) for imp in (a, b)])
    assert stacked.impedance is a
    stacked = ImpedanceController.stack(
        [ImpedanceController(PD(N, 1, 1), imp) for imp in (a, _table(8))]
    )
    assert isinstance(stacked.impedance, tuple) and len(stacked.impedance) == 2


def test_reference_filter_sees_the_batch():
    """The motion limits get (B, n) arrays; an element-wise filter keeps the rows independent."""
    shapes = []

    def clip(q, qd, qdd):
        shapes.append(q.shape)
        np.clip(q, -0.2, 0.2, out=q)
        np.clip(qd, -0.5, 0.5, out=qd)

    members = [_member("table", b) for b in range(B)]
    inputs = _inputs(4, B)
    batched = _drive_impedance(ImpedanceController.stack(members), inputs, reference_filter=clip)
    assert set(shapes) == {(B, N)}
    assert np.max(np.abs(batched["theta_r"])) <= 0.2
    for b, member in enumerate(members):
        alone = _drive_impedance(member, inputs, rows=b, reference_filter=clip)
        for key, value in alone.items():
            np.testing.assert_array_equal(batched[key][:, b], value, err_msg=key)


# --- the energy tank -------------------------------------------------------------------------


def test_tank_batch_rows_are_the_runs_alone():
    members = [_member("table", b, tanks=True) for b in range(B)]
    inputs = _inputs(5, B, ticks=400)
    stacked = ImpedanceController.stack(members)
    batched = _drive_impedance(stacked, inputs)
    assert batched["tank_energy"].shape == (400, B) and batched["held_ticks"].dtype.kind == "i"
    held = batched["held_ticks"][-1]
    assert np.any(held > 0) and len(set(held.tolist())) > 1  # the runs' tanks behave differently
    assert np.all(batched["tank_energy"] >= 0.01 - 1e-12)
    for b, member in enumerate(members):
        alone = _drive_impedance(ImpedanceController.stack([member]), inputs, rows=[b])
        _assert_rows_equal(batched, alone, b)
        direct = _drive_impedance(member, inputs, rows=b)
        for key, value in direct.items():
            np.testing.assert_array_equal(batched[key][:, b], value, err_msg=key)
        # one run keeps its tank object's level up to date; the batch's members keep theirs
        assert member.tank.energy == direct["tank_energy"][-1]
        assert isinstance(member.held_ticks, int)


def test_stacked_energy_tank_follows_the_rules_of_one_tank_per_row():
    rng = np.random.default_rng(6)
    tanks = [EnergyTank(0.1 * (b + 1), 0.05, 0.1 * (b + 1) + 0.05, harvest=b / 4) for b in range(B)]
    stacked = EnergyTank.stack(tanks)
    singles = [EnergyTank(t.initial, t.minimum, t.maximum, t.harvest) for t in tanks]
    refused = capped = 0
    for _ in range(300):
        delta = rng.normal(0.0, 0.05, B)
        where = rng.random(B) < 0.8
        ok = stacked.request(delta, where=where)
        expected = [
            s.request(float(d)) if w else False
            for s, d, w in zip(singles, delta, where, strict=True)
        ]
        np.testing.assert_array_equal(ok, expected)
        refused += np.sum(where & ~ok)
        capped += np.sum(ok & (delta < 0.0) & (stacked.energy == stacked.maximum))
        diss = rng.uniform(0.0, 0.02, B)
        stacked.fill(diss)
        for s, d in zip(singles, diss, strict=True):
            s.fill(float(d))
        np.testing.assert_array_equal(stacked.energy, [s.energy for s in singles])
    assert refused > 0 and capped > 0  # every branch of the rule was exercised
    # the boundary: a tank may go down to T_min exactly (exact binary fractions)
    edge = EnergyTank.stack([EnergyTank(0.75, 0.25, 1.0), EnergyTank(0.75, 0.25, 1.0)])
    np.testing.assert_array_equal(edge.request(np.array([0.5, 0.5 + 2**-40])), [True, False])
    np.testing.assert_array_equal(edge.energy, [0.25, 0.75])
    assert tanks[0].energy == tanks[0].initial  # the members are not changed
    stacked.reset()
    np.testing.assert_array_equal(stacked.energy, [t.initial for t in tanks])


def test_tank_law_by_hand_one_row_pays_one_holds():
    """Two-entry table, K_d rising at tick 1: a full tank pays ΔH = ½ξᵀΔK ξ + ½ξ̇ᵀΔM ξ̇, an empty
    one holds; harvest = 0, so nothing else changes the levels."""
    M0, C0, K0 = np.diag([1.0, 0.5, 0.3]), np.diag([5.0, 4.0, 3.0]), np.diag([50.0, 40.0, 30.0])
    Md = np.array([M0, 1.2 * M0])
    Kd = np.array([K0, 1.5 * K0])
    table = TabulatedImpedance(2 * DT, DT, Md, np.array([C0, C0]), Kd)
    members = [
        ImpedanceController(PD(N, 1, 1), table, tank=EnergyTank(10.0, 0.0, np.inf, harvest=0.0)),
        ImpedanceController(PD(N, 1, 1), table, tank=EnergyTank(0.0, 0.0, np.inf, harvest=0.0)),
    ]
    ctrl = ImpedanceController.stack(members)
    ctrl.reset(DT)
    m = Measurement(N, 2)
    m.tau_e[:] = [[3.0, -2.0, 1.0], [3.0, -2.0, 1.0]]
    ctrl.step(m)  # tick 0: s = 0 = the triple in use: no request
    np.testing.assert_array_equal(ctrl.tank_energy, [10.0, 0.0])
    m.t = DT
    ctrl.step(m)  # tick 1: s = 1
    xi, xd = ctrl.xi[0], ctrl.xi_dot[0]
    delta = 0.5 * (xd @ (Md[1] - Md[0]) @ xd + xi @ (Kd[1] - Kd[0]) @ xi)
    assert delta > 0.0
    np.testing.assert_array_equal(ctrl.in_use, [1, 0])
    np.testing.assert_array_equal(ctrl.held_ticks, [0, 1])
    assert ctrl.produced_energy[0] == pytest.approx(delta, rel=1e-13)
    assert ctrl.produced_energy[1] == 0.0
    assert ctrl.tank_energy[0] == pytest.approx(10.0 - delta, rel=1e-15)
    assert ctrl.tank_energy[1] == 0.0
    np.testing.assert_array_equal(ctrl.released_energy, [0.0, 0.0])
    level = ctrl.tank_energy[0]
    m.t = 2 * DT
    ctrl.step(m)  # tick 2: s = 0; row 0 releases going back, row 1 (on 0 already) asks nothing
    xi, xd = ctrl.xi[0], ctrl.xi_dot[0]
    release = 0.5 * (xd @ (Md[1] - Md[0]) @ xd + xi @ (Kd[1] - Kd[0]) @ xi)
    np.testing.assert_array_equal(ctrl.in_use, [0, 0])
    np.testing.assert_array_equal(ctrl.held_ticks, [0, 1])
    assert ctrl.released_energy[0] == pytest.approx(release, rel=1e-13)
    assert ctrl.produced_energy[0] == pytest.approx(delta, rel=1e-13)
    assert ctrl.tank_energy[0] == pytest.approx(level + release, rel=1e-15)
    assert ctrl.tank_energy[1] == 0.0


# --- the impedance loop: (c), (d), (e) -------------------------------------------------------


@pytest.mark.parametrize("bad", [np.nan, np.inf])
@pytest.mark.parametrize("tanks", [False, True])
def test_a_non_finite_row_leaves_the_others_alone(bad, tanks):
    members = [_member("table", b, tanks=tanks) for b in range(B)]
    inputs = _inputs(7, B)
    clean = _drive_impedance(ImpedanceController.stack(members), inputs)
    inputs["tau_e"][40, 2, 1] = bad
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):  # as the closed loop
        dirty = _drive_impedance(ImpedanceController.stack(members), inputs)
    assert not np.all(np.isfinite(dirty["xi"][41:, 2]))
    for key, value in clean.items():
        others = [0, 1, 3, 4]
        np.testing.assert_array_equal(dirty[key][:, others], value[:, others], err_msg=key)


def test_impedance_stack_refuses_structural_differences():
    def imp(inner, impedance, tank=None):
        return ImpedanceController(inner, impedance, tank=tank)

    pd = PD(N, 1.0, 1.0)
    with pytest.raises(ConfigError, match="impedance kind"):
        ImpedanceController.stack([imp(pd, _SHARED_TABLE), imp(pd, _SHARED_FIXED)])
    short = TabulatedImpedance(
        2 * DT, DT, *(np.repeat(a[None], 2, axis=0) for a in _SHARED_FIXED(0.0))
    )
    with pytest.raises(ConfigError, match="table length k"):
        ImpedanceController.stack([imp(pd, _SHARED_TABLE), imp(pd, short)])
    with pytest.raises(ConfigError, match="energy tank"):
        ImpedanceController.stack([imp(pd, _SHARED_TABLE, EnergyTank()), imp(pd, _SHARED_TABLE)])
    with pytest.raises(ConfigError, match="tabulate it"):
        ImpedanceController.stack([imp(pd, _SHARED_FIXED.__call__)])
    with pytest.raises(ConfigError, match="cannot hold"):
        ImpedanceController.stack([imp(pd, _SHARED_TABLE), pd])
    with pytest.raises(ConfigError, match="PD cannot hold a ASMC"):
        ImpedanceController.stack([imp(pd, _SHARED_TABLE), imp(ASMC(N), _SHARED_TABLE)])
    two = FixedImpedance(np.eye(2), np.eye(2), np.eye(2))
    with pytest.raises(ConfigError, match="joint count"):
        ImpedanceController.stack([imp(pd, _SHARED_FIXED), imp(PD(2, 1.0, 1.0), two)])
    stacked = ImpedanceController.stack([imp(pd, _SHARED_FIXED)])
    with pytest.raises(ConfigError, match="stacked"):
        ImpedanceController.stack([stacked])


def test_impedance_step_by_hand_one_row():
    """Row 1 of a batch of per-run diagonal impedances, from rest under a constant τ_e: ξ(t) is
    the step response of each joint's m ξ̈ + c ξ̇ + k ξ = τ, and ξ̈ the ODE; θ_r = θ_d + ξ."""
    m_, c_, k_ = np.array([1.0, 0.5, 0.2]), np.array([8.0, 3.0, 1.5]), np.array([100.0, 60.0, 30.0])
    members = [
        ImpedanceController(PD(N, 10.0, 1.0), FixedImpedance.diagonal(m_ * s, c_ * s, k_ / s))
        for s in (0.5, 1.0, 2.0)
    ]
    ctrl = ImpedanceController.stack(members)
    ctrl.reset(DT)
    m = Measurement(N, 3)
    tau = np.array([2.0, -1.0, 0.5])
    m.tau_e[:] = tau
    ticks = 40
    for k in range(ticks + 1):
        m.t = k * DT
        m.q_ref[:] = 0.1
        m.qd_ref[:] = 0.2
        m.qdd_ref[:] = 0.3
        m.q[:] = 0.05
        m.qd[:] = 0.0
        tau_cmd = ctrl.step(m)
    t = ticks * DT  # xi is ξ_k at the last step's t_k
    wn = np.sqrt(k_ / m_)
    zeta = c_ / (2 * np.sqrt(k_ * m_))
    wd = wn * np.sqrt(1 - zeta**2)
    decay = np.exp(-zeta * wn * t)
    xi = tau / k_ * (1 - decay * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t)))
    xid = tau / k_ * decay * wn / np.sqrt(1 - zeta**2) * np.sin(wd * t)
    np.testing.assert_allclose(ctrl.xi[1], xi, rtol=1e-11)
    np.testing.assert_allclose(ctrl.xi_dot[1], xid, rtol=1e-10)
    np.testing.assert_allclose(ctrl.xi_ddot[1], (tau - c_ * xid - k_ * xi) / m_, rtol=1e-10)
    np.testing.assert_array_equal(m.q_ref[1], 0.1 + ctrl.xi[1])
    np.testing.assert_array_equal(ctrl.theta_r, m.q_ref)
    # the inner PD saw θ_r: τ = 10 (θ_r − θ) + 1 (θ̇_r − θ̇) + θ̈_r
    expected = 10.0 * (m.q_ref[1] - 0.05) + 1.0 * (m.qd_ref[1] - 0.0) + m.qdd_ref[1]
    np.testing.assert_allclose(tau_cmd[1], expected, rtol=1e-15)
    # and rows 0, 2 had other impedances: their deflections differ
    assert not np.allclose(ctrl.xi[0], ctrl.xi[1]) and not np.allclose(ctrl.xi[2], ctrl.xi[1])


def test_the_tick_product_does_not_depend_on_the_batch_size():
    """The kernel behind the tick: the einsum of a row gives the same bits for any batch size,
    and its last bits differ from BLAS (np.dot), which is why it is used."""
    from exopin.control.admittance import _einsum

    rng = np.random.default_rng(8)
    G = rng.normal(size=(70, 9, 9))
    x = rng.normal(size=(70, 9))
    for rows in (1, 2, 3, 7, 8, 16, 33, 70):
        shared = np.empty((rows, 9))
        per_run = np.empty((rows, 9))
        _einsum("ij,bj->bi", G[0], x[:rows], out=shared)
        _einsum("bij,bj->bi", G[:rows], x[:rows], out=per_run)
        for b in range(rows):
            one = np.empty((1, 9))
            _einsum("ij,bj->bi", G[0], x[b : b + 1], out=one)
            np.testing.assert_array_equal(shared[b], one[0])
            _einsum("ij,bj->bi", G[b], x[b : b + 1], out=one)
            np.testing.assert_array_equal(per_run[b], one[0])
    np.testing.assert_allclose(shared[0], G[0] @ x[0], rtol=1e-13)


def test_impedance_with_asmc_inside_batches_bit_for_bit():
    if ASMC.stack.__func__ is Controller.stack.__func__:
        pytest.skip("ASMC.stack() is not there yet")
    gains = [
        ASMCGains(lambda1=30.0 + 5 * b, rho=100.0 + 50 * b, Gamma=1.0 + 0.2 * b) for b in range(B)
    ]
    members = [ImpedanceController(ASMC(N, g), _SHARED_TABLE) for g in gains]
    inputs = _inputs(9, B)
    batched = _drive_impedance(ImpedanceController.stack(members), inputs)
    assert not np.array_equal(batched["tau"][:, 0], batched["tau"][:, 1])
    for b, member in enumerate(members):
        alone = _drive_impedance(ImpedanceController.stack([member]), inputs, rows=[b])
        _assert_rows_equal(batched, alone, b)
        direct = _drive_impedance(member, inputs, rows=b)
        for key, value in direct.items():
            np.testing.assert_array_equal(batched[key][:, b], value, err_msg=key)


# --- the extended state observer -------------------------------------------------------------


def _observer(b: int) -> ExtendedStateObserver:
    rng = np.random.default_rng(200 + b)
    return ExtendedStateObserver(
        rng.uniform(1.0, 20.0, N), rng.uniform(80.0, 400.0, N), rng.uniform(1e-3, 1e-2), DT
    )


def _drive_observer(obs, y, tau, q0, qd0):
    """Reset at (q0, qd0) and update on y, tau (ticks, ...); return ẑ1, ẑ2, ẑ3 per tick."""
    obs.reset(q0, qd0)
    out = []
    for yk, tk in zip(y, tau, strict=True):
        obs.update(yk, tk)
        out.append(np.array([obs.z1, obs.z2, obs.z3]))
    return np.array(out)  # (ticks, 3, ...)


def _observer_inputs(seed, rows, ticks=200):
    rng = np.random.default_rng(seed)
    t = np.arange(ticks)[:, None, None] * DT
    y = 0.3 * np.sin(2 * np.pi * 1.5 * t + rng.uniform(0, 6, (1, rows, N)))
    y = y + rng.normal(0.0, 1e-3, y.shape) + rng.normal(0.0, 0.02, (1, rows, N))
    tau = rng.normal(0.0, 5.0, (ticks, rows, N))
    return y, tau, rng.normal(0.0, 0.3, (rows, N)), rng.normal(0.0, 1.0, (rows, N))


def test_observer_batch_rows_are_the_runs_alone_and_the_run_built_directly():
    members = [_observer(b) for b in range(B)]
    y, tau, q0, qd0 = _observer_inputs(10, B)
    stacked = ExtendedStateObserver.stack(members)
    assert stacked.batch == B and stacked.beta3.shape == (B, N) and members[0].batch is None
    assert stacked.n == N != B  # the joint count, not the batch size
    batched = _drive_observer(stacked, y, tau, q0, qd0)
    assert batched.shape == (len(y), 3, B, N)
    assert not np.array_equal(batched[:, :, 0], batched[:, :, 1])
    # large errors at the start (fal's non-linear branch), then the linear one
    assert np.max(np.abs(batched[0, 0] - y[0])) > 0.01
    for b, member in enumerate(members):
        one = _drive_observer(
            ExtendedStateObserver.stack([member]), y[:, b : b + 1], tau[:, b : b + 1],
            q0[b : b + 1], qd0[b : b + 1],
        )  # fmt: skip
        np.testing.assert_array_equal(batched[:, :, b], one[:, :, 0])
        direct = _drive_observer(member, y[:, b], tau[:, b], q0[b], qd0[b])
        np.testing.assert_array_equal(one[:, :, 0], direct)
        for name in ("b0", "omega0", "h", "beta1", "beta2", "beta3"):
            np.testing.assert_array_equal(getattr(stacked, name)[b], getattr(member, name))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_observer_non_finite_row_leaves_the_others_alone(bad):
    members = [_observer(b) for b in range(B)]
    y, tau, q0, qd0 = _observer_inputs(11, B)
    clean = _drive_observer(ExtendedStateObserver.stack(members), y, tau, q0, qd0)
    y[60, 3, 0] = bad
    tau[80, 1, 2] = bad
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):  # as the closed loop
        dirty = _drive_observer(ExtendedStateObserver.stack(members), y, tau, q0, qd0)
    assert not np.all(np.isfinite(dirty[-1, :, 3])) and not np.all(np.isfinite(dirty[-1, :, 1]))
    others = [0, 2, 4]
    np.testing.assert_array_equal(dirty[:, :, others], clean[:, :, others])


def test_observer_stack_refuses_structural_differences():
    a = ExtendedStateObserver(np.ones(N), 100.0, 0.01, 1e-3)
    with pytest.raises(ConfigError, match="control period dt"):
        ExtendedStateObserver.stack([a, ExtendedStateObserver(np.ones(N), 100.0, 0.01, 2e-3)])
    with pytest.raises(ConfigError, match="joint count"):
        ExtendedStateObserver.stack([a, ExtendedStateObserver(np.ones(2), 100.0, 0.01, 1e-3)])
    with pytest.raises(ConfigError, match="at least one"):
        ExtendedStateObserver.stack([])
    with pytest.raises(ConfigError, match="cannot hold"):
        ExtendedStateObserver.stack([a, "observer"])
    with pytest.raises(ConfigError, match="stacked"):
        ExtendedStateObserver.stack([ExtendedStateObserver.stack([a])])


def test_observer_update_by_hand_one_row():
    """Row 2 of a batch, one forward-Euler step of Han's ESO written out per joint."""
    members = [_observer(b) for b in range(4)]
    obs = ExtendedStateObserver.stack(members)
    z1 = np.array([[0.1, -0.2, 0.3]] * 4)
    z2 = np.array([[1.0, 0.5, -0.5]] * 4)
    z3 = np.array([[-3.0, 2.0, 10.0]] * 4)
    obs.reset(z1, z2, z3)
    y = np.array([[0.1 + 0.02, -0.2 - 0.001, 0.3 + 1e-4]] * 4)  # outside, near, inside |ε| ≤ h
    tau = np.array([[2.0, -1.0, 4.0]] * 4)
    obs.update(y, tau)
    p = members[2]
    w, h, b0 = p.omega0, p.h, p.b0
    beta1, beta2, beta3 = 3 * w, 3 * w**2 * np.sqrt(h), w**3 * h**0.75
    e = z1[2] - y[2]

    def fal(x, s):
        return np.where(np.abs(x) <= h, x / h ** (1 - s), np.abs(x) ** s * np.sign(x))

    expected = (
        z1[2] + DT * (z2[2] - beta1 * e),
        z2[2] + DT * (z3[2] - beta2 * fal(e, 0.5) + b0 * tau[2]),
        z3[2] + DT * (-beta3 * fal(e, 0.25)),
    )
    for got, want in zip((obs.z1[2], obs.z2[2], obs.z3[2]), expected, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-13)
    assert not np.allclose(obs.z2[1], obs.z2[2])  # another row, other gains
