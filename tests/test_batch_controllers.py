"""Batches of the joint-space controllers ASMC, SMC, CTC and ASTSM (the batch protocol of
exopin.control.base.Controller).

For each controller, seeded random measurements over 120 ticks drive

(a) a stacked batch of B = 5 members with different gains, against each member alone as
    ``stack([member])``: every torque and every state bit-identical
    (``np.testing.assert_array_equal``);
(b) ``stack([member])`` against the member itself fed (n,) arrays: bit-identical;
(c) a batch with NaN in one row's measurements from some tick on: the other rows unchanged;
(d) ``stack`` refusing members that differ in something that is not a per-run parameter;
(e) one row of a batch against the law computed by hand (or by CRBA + bias forces, a second
    algorithm for the nominal model's RNEA).

The applied torque fed back (``Measurement.tau_prev``) is each row's own previous command
clipped at a per-row limit, so that ASMC's anti-windup freezes some rows and not others.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pinocchio as pin
import pytest

from exopin.control.asmc import ASMC, ASMCGains
from exopin.control.astsm import ASTSM, ASTSMGains
from exopin.control.base import Measurement
from exopin.control.ctc import CTC, CTCGains
from exopin.control.smc import SMC, SMCGains
from exopin.errors import ConfigError
from exopin.model.robot import default_urdf, load_robot

B = 5
TICKS = 120
DT = 1e-3
LIMITS = np.array([np.inf, 5.0, 40.0, 0.5, 15.0])  # N·m, per row: rows 1 and 3 saturate
REL = 1e-12  # float rounding only, in the hand-computed checks

# --- members with different per-run gains --------------------------------------------------


def _asmc_members(rng, n=3, sgn="tanh", anti_windup=True):
    def gains():
        q = rng.uniform(0.3, 0.8)
        return ASMCGains(
            Gamma=tuple(rng.uniform(1.0, 300.0, n)),
            lambda1=rng.uniform(5.0, 60.0),
            lambda2=rng.uniform(5.0, 60.0),
            q=q,
            p=None if rng.uniform() < 0.5 else rng.uniform(0.2, 0.9),
            omega_hat0=tuple(rng.uniform(0.1, 5.0, 3)),
            gamma=tuple(rng.uniform(0.2, 3.0, 3)),
            rho=tuple(rng.uniform(1.0, 400.0, 3)),
            sgn=sgn,
            phi=rng.uniform(0.1, 1.0),
            anti_windup=anti_windup,
            Lambda_scale=tuple(rng.uniform(0.2, 1.0, n)),
        )

    return [ASMC(n, gains()) for _ in range(B)]


def _ctc_members(rng, model):
    n = model.nv
    return [
        CTC(model, CTCGains(Kp=tuple(rng.uniform(50, 900, n)), Kv=tuple(rng.uniform(5, 80, n))))
        for _ in range(B)
    ]


def _smc_members(rng, model):
    n = model.nv
    return [
        SMC(model, SMCGains(Lambda_s=tuple(rng.uniform(5, 40, n)), K=tuple(rng.uniform(1, 50, n))))
        for _ in range(B)
    ]


def _astsm_members(rng, model):
    n = model.nv

    def gains():
        alpha0 = rng.uniform(2.0, 50.0, n)
        return ASTSMGains(
            Lambda=tuple(rng.uniform(5.0, 40.0, n)),
            alpha0=tuple(alpha0),
            alpha_min=tuple(alpha0 * rng.uniform(0.05, 0.9, n)),
            epsilon=tuple(rng.uniform(0.5, 10.0, n)),
            lam=rng.uniform(0.1, 3.0),
            omega1=rng.uniform(5.0, 30.0),
            gamma1=rng.uniform(0.5, 4.0),
            mu=tuple(rng.uniform(0.01, 0.3, n)),
            eta=rng.uniform(1.0, 10.0),
        )

    return [ASTSM(model, gains()) for _ in range(B)]


#: The states a test compares after every tick, per class.
STATES = {
    ASMC: ("S", "omega_hat", "Lambda", "_integral"),
    SMC: ("s",),
    CTC: (),
    ASTSM: ("s", "alpha", "v"),
}


@pytest.fixture(scope="module")
def model():
    return load_robot(default_urdf()).model


def _members(kind, model, seed=0, **kw):
    rng = np.random.default_rng(seed)
    if kind == "asmc":
        return _asmc_members(rng, **kw)
    return {"ctc": _ctc_members, "smc": _smc_members, "astsm": _astsm_members}[kind](rng, model)


KINDS = ["asmc", "ctc", "smc", "astsm"]


# --- driving a controller ----------------------------------------------------------------


def _inputs(n, seed=1, nan_row=None, nan_from=40):
    """Measurements for B runs over TICKS ticks, (TICKS, B, n) each (the same for every test)."""
    rng = np.random.default_rng(seed)
    t = np.arange(TICKS)[:, None, None] * DT
    phase = rng.uniform(0, 2 * np.pi, (1, B, n))
    q_ref = 0.4 * np.sin(6.0 * t + phase)
    out = {
        "q_ref": q_ref,
        "qd_ref": 2.4 * np.cos(6.0 * t + phase),
        "qdd_ref": -14.4 * np.sin(6.0 * t + phase),
        "q": q_ref + 0.05 * rng.standard_normal((TICKS, B, n)),
        "qd": 0.5 * rng.standard_normal((TICKS, B, n)),
        "tau_e": rng.standard_normal((TICKS, B, n)),
    }
    if nan_row is not None:
        out["q"][nan_from:, nan_row] = np.nan
    return out


def _record(ctrl, value):
    return np.array(value, dtype=float, copy=True)


def _drive(ctrl, inputs, rows):
    """Run ``ctrl`` (reset first) on the measurements of ``rows`` of ``inputs``.

    ``rows`` is a list of row indices for a stacked controller (a Measurement of that batch) or
    an int for a controller built directly (a Measurement of one run). Returns the torque and
    every state of STATES after each tick, stacked over ticks.
    """
    n = inputs["q"].shape[-1]
    single = isinstance(rows, int)
    m = Measurement(n) if single else Measurement(n, len(rows))
    limits = LIMITS[rows] if single else LIMITS[rows][:, None]
    ctrl.reset(DT)
    log = {"tau": []} | {name: [] for name in STATES[type(ctrl)]}
    applied = np.zeros(m.q.shape)
    for k in range(TICKS):
        m.t = k * DT
        for name, value in inputs.items():
            getattr(m, name)[...] = value[k, rows]
        m.tau_prev[...] = applied
        tau = ctrl.step(m)
        applied = np.clip(tau, -limits, limits)
        log["tau"].append(_record(ctrl, tau))
        for name in STATES[type(ctrl)]:
            log[name].append(_record(ctrl, getattr(ctrl, name)))
    return {name: np.array(values) for name, values in log.items()}


def _row(log, b):
    """Row b of the log of a stacked controller (every array has the batch axis second)."""
    return {name: values[:, b] for name, values in log.items()}


def _assert_logs_equal(got, expected):
    assert got.keys() == expected.keys()
    for name in got:
        np.testing.assert_array_equal(got[name], expected[name], err_msg=name)


# --- (a) a batch of five = each member alone -------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_each_row_of_a_batch_is_bit_identical_to_its_member_alone(kind, model):
    members = _members(kind, model)
    inputs = _inputs(members[0].n)
    cls = type(members[0])
    batch = cls.stack(members)
    assert batch.batch == B and all(m.batch is None for m in members)
    log = _drive(batch, inputs, list(range(B)))
    for b, member in enumerate(members):
        alone = _drive(cls.stack([member]), inputs, [b])
        _assert_logs_equal(_row(log, b), _row(alone, 0))
    # The gains differ from run to run, so do the torques (else the test would prove nothing).
    assert len({log["tau"][-1, b].tobytes() for b in range(B)}) == B


@pytest.mark.parametrize("n", [1, 2, 9])
@pytest.mark.parametrize("sgn", ["tanh", "sat", "exact"])
def test_asmc_rows_are_bit_identical_for_any_joint_count_and_switch(n, sgn, model):
    members = _members("asmc", model, seed=n, n=n, sgn=sgn)
    inputs = _inputs(n, seed=2)
    log = _drive(ASMC.stack(members), inputs, list(range(B)))
    for b, member in enumerate(members):
        _assert_logs_equal(_row(log, b), _row(_drive(ASMC.stack([member]), inputs, [b]), 0))


def test_asmc_anti_windup_is_decided_row_by_row(model):
    members = _members("asmc", model, seed=3)
    inputs = _inputs(3)
    log = _drive(ASMC.stack(members), inputs, list(range(B)))
    # Row 0 (no torque limit) never winds up: it is the plain law of a member without
    # anti-windup, bit for bit; row 3 (0.5 N·m) does wind up, and differs from the plain law.
    plain = [ASMC(3, _without_anti_windup(m.gains)) for m in members]
    for b, expect_equal in ((0, True), (3, False)):
        alone = _row(_drive(ASMC.stack([plain[b]]), inputs, [b]), 0)
        same = np.array_equal(_row(log, b)["tau"], alone["tau"])
        assert same is expect_equal, b


def _without_anti_windup(g: ASMCGains) -> ASMCGains:
    fields = {k: getattr(g, k) for k in g.__dataclass_fields__ if not k.startswith("_")}
    return ASMCGains(**(fields | {"anti_windup": False}))


@pytest.mark.parametrize("kind", KINDS)
def test_stacking_leaves_the_members_untouched(kind, model):
    members = _members(kind, model)
    inputs = _inputs(members[0].n)
    before = [_drive(m, inputs, b) for b, m in enumerate(members)]
    batch = type(members[0]).stack(members)
    _drive(batch, inputs, list(range(B)))
    for b, m in enumerate(members):
        assert m.batch is None
        _assert_logs_equal(_drive(m, inputs, b), before[b])


# --- (b) a batch of one = the controller built directly ---------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_a_batch_of_one_is_bit_identical_to_the_member_fed_one_run(kind, model):
    members = _members(kind, model, seed=4)
    inputs = _inputs(members[0].n)
    cls = type(members[0])
    for b, member in enumerate(members):
        one = cls.stack([member])
        assert one.batch == 1
        _assert_logs_equal(_row(_drive(one, inputs, [b]), 0), _drive(member, inputs, b))


def test_public_shapes_one_run_and_batch(model):
    one, batch = ASMC(3), ASMC.stack([ASMC(3), ASMC(3)])
    for ctrl in (one, batch):
        ctrl.reset(DT)
    assert one.S.shape == (3,) and one.omega_hat.shape == (3,) and isinstance(one.Lambda, float)
    assert batch.S.shape == (2, 3) and batch.omega_hat.shape == (2, 3)
    assert batch.Lambda.shape == (2,)
    m = Measurement(3, 2)
    assert batch.step(m).shape == (2, 3)
    for ctrl in (SMC.stack([SMC(model)] * 2), ASTSM.stack([ASTSM(model)] * 2)):
        ctrl.reset(DT)
        assert ctrl.step(m).shape == (2, 3)
        for name in ctrl.log_signals:
            assert getattr(ctrl, name).shape == (2, 3)
    ctc = CTC.stack([CTC(model)] * 2)
    assert ctc.step(m).shape == (2, 3)


# --- (c) a NaN row stays in its row ----------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_a_nan_row_does_not_change_the_other_rows(kind, model):
    members = _members(kind, model, seed=5)
    n, cls = members[0].n, type(members[0])
    clean = _drive(cls.stack(members), _inputs(n), list(range(B)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        dirty = _drive(cls.stack(members), _inputs(n, nan_row=2), list(range(B)))
    assert np.all(np.isnan(dirty["tau"][45:, 2]))  # the NaN did reach that row's torque
    np.testing.assert_array_equal(dirty["tau"][:40, 2], clean["tau"][:40, 2])
    for b in (0, 1, 3, 4):
        _assert_logs_equal(_row(dirty, b), _row(clean, b))


# --- (d) stack refuses what is not per run ---------------------------------------------------


@pytest.mark.parametrize(
    ("members", "match"),
    [
        (lambda model: [ASMC(3), ASMC(2, ASMCGains(Gamma=(1.0, 2.0)))], "joint count"),
        (lambda model: [ASMC(3), ASMC(3, ASMCGains(sgn="sat"))], "sgn"),
        (lambda model: [ASMC(3), ASMC(3, ASMCGains(anti_windup=True))], "anti_windup"),
        (lambda model: [ASMC(3), CTC(model)], "cannot hold a CTC"),
        (lambda model: [], "at least one member"),
    ],
)
def test_asmc_stack_refuses_structural_differences(members, match, model):
    with pytest.raises(ConfigError, match=match):
        ASMC.stack(members(model))


@pytest.mark.parametrize("cls", [CTC, SMC, ASTSM])
def test_model_based_stack_needs_one_model_object(cls, model):
    twin = load_robot(default_urdf()).model  # equal to ``model``, but another object
    assert twin is not model
    with pytest.raises(ConfigError, match="nominal model"):
        cls.stack([cls(model), cls(twin)])
    with pytest.raises(ConfigError, match="cannot hold"):
        cls.stack([cls(model), ASMC(3)])
    assert cls.stack([cls(model), cls(model)]).batch == 2


# --- (e) one row of a batch obeys the law ----------------------------------------------------

# ASMC: the numbers of test_science_asmc: ‖e‖ = 1.2, ‖ė‖ = 1.6, ‖Φ‖ = 2, Ω̂(0) = (1, 10, 100),
# so Λ = 1 + 10·2 + 100·4 = 421 and, with the exact sign, τ = −(2·0.96 + 421, 3·1.28 + 421).
E2, ED2 = np.array([0.72, -0.96]), np.array([0.96, 1.28])


def _hand_gains(**kw):
    base = {
        "Gamma": (2.0, 3.0),
        "lambda1": 4.0,
        "lambda2": 9.0,
        "q": 0.5,
        "omega_hat0": (1.0, 10.0, 100.0),
        "gamma": (1.0, 2.0, 4.0),
        "rho": (3.0, 5.0, 7.0),
        "sgn": "exact",
        "phi": 0.5,
    }
    return ASMCGains(**(base | kw))


def test_asmc_row_of_a_batch_follows_eq_9_to_17_by_hand():
    dt = 0.01
    others = [_hand_gains(Gamma=(5.0, 1.0), omega_hat0=(2.0, 1.0, 3.0)), _hand_gains(lambda1=1.0)]
    batch = ASMC.stack([ASMC(2, others[0]), ASMC(2, _hand_gains()), ASMC(2, others[1])])
    batch.reset(dt)
    m = Measurement(2, 3)
    rng = np.random.default_rng(6)
    m.q[:], m.qd[:] = rng.standard_normal((3, 2)), rng.standard_normal((3, 2))
    m.q_ref[1], m.qd_ref[1] = [0.1, -0.2], [-0.3, 0.4]
    m.q[1], m.qd[1] = m.q_ref[1] + E2, m.qd_ref[1] + ED2
    tau = batch.step(m).copy()
    np.testing.assert_allclose(tau[1], [-422.92, -424.84], rtol=REL)
    np.testing.assert_allclose(batch.S[1], ED2, rtol=REL)
    assert batch.Lambda[1] == pytest.approx(421.0, rel=REL)
    # Eq 17, exact over the period:
    # Ω̂_i = e^(−γ_i dt) Ω̂_i(0) + ρ_i (1 − e^(−γ_i dt))/γ_i ‖S‖ ‖Φ‖^(i−1), ‖S‖ = 1.6, ‖Φ‖ = 2.
    decay = np.exp(-np.array([1.0, 2.0, 4.0]) * dt)
    drive = np.array([3.0, 5.0, 7.0]) * (1 - decay) / np.array([1.0, 2.0, 4.0])
    expected = decay * [1.0, 10.0, 100.0] + drive * 1.6 * np.array([1.0, 2.0, 4.0])
    np.testing.assert_allclose(batch.omega_hat[1], expected, rtol=REL)
    batch.step(m)
    a, b = 4.0 * 1.2 ** (1 / 3 - 1), 9.0 * 1.6 ** (0.5 - 1)  # λ1‖e‖^(p−1), λ2‖ė‖^(q−1)
    np.testing.assert_allclose(batch.S[1], ED2 + dt * (a * E2 + b * ED2), rtol=REL)


def test_asmc_anti_windup_freezes_only_the_joint_and_row_that_wind_up():
    dt = 0.01
    batch = ASMC.stack([ASMC(2, _hand_gains(anti_windup=True)) for _ in range(2)])
    batch.reset(dt)
    m = Measurement(2, 2)
    m.q_ref[:], m.qd_ref[:] = [0.1, -0.2], [-0.3, 0.4]
    m.q[:], m.qd[:] = m.q_ref + E2, m.qd_ref + ED2
    tau1 = batch.step(m).copy()
    omega1 = batch.omega_hat
    # Row 0: the drive applied 1 N·m more than commanded on joint 0 (excess −1 against a
    # positive increment: frozen) and exactly the command on joint 1. Row 1: every command.
    m.tau_prev[:] = tau1
    m.tau_prev[0, 0] -= -1.0
    batch.step(m)
    incr = dt * (4.0 * 1.2 ** (1 / 3 - 1) * E2 + 9.0 * 1.6 ** (0.5 - 1) * ED2)
    assert np.all(incr > 0)
    np.testing.assert_allclose(batch._integral[0], [incr[0], 2 * incr[1]], rtol=REL)
    np.testing.assert_allclose(batch._integral[1], 2 * incr, rtol=REL)
    decay = np.exp(-np.array([1.0, 2.0, 4.0]) * dt)
    np.testing.assert_allclose(batch.omega_hat[0], decay * omega1[0], rtol=REL)  # decay only
    assert np.all(batch.omega_hat[1] > decay * omega1[1])  # row 1 adapts


def _by_crba(model, q, qd, acc):
    """M̂(q) acc + b̂(q, q̇) from CRBA and the nonlinear effects (a second algorithm)."""
    data = model.createData()
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    return mass @ acc + pin.nonLinearEffects(model, data, q, qd)


def _model_based_measurement(model, seed=7, batch=3):
    rng = np.random.default_rng(seed)
    m = Measurement(model.nv, batch)
    for name in ("q", "qd", "q_ref", "qd_ref", "qdd_ref"):
        getattr(m, name)[:] = rng.uniform(-1.0, 1.0, (batch, model.nv))
    return m


def test_ctc_row_of_a_batch_is_mass_matrix_times_command_plus_bias(model):
    kp, kv = np.array([100.0, 200.0, 300.0]), np.array([7.0, 11.0, 13.0])
    batch = CTC.stack([CTC(model), CTC(model, CTCGains(Kp=kp, Kv=kv)), CTC(model)])
    batch.reset(DT)
    m = _model_based_measurement(model)
    tau = batch.step(m)
    q, qd = m.q[1], m.qd[1]
    acc = m.qdd_ref[1] - kv * (qd - m.qd_ref[1]) - kp * (q - m.q_ref[1])
    np.testing.assert_allclose(tau[1], _by_crba(model, q, qd, acc), rtol=1e-9, atol=1e-9)


def test_smc_row_of_a_batch_is_the_equivalent_control_minus_k_sign_s(model):
    lam, k = np.array([10.0, 20.0, 30.0]), np.array([3.0, 5.0, 7.0])
    batch = SMC.stack([SMC(model), SMC(model), SMC(model, SMCGains(Lambda_s=lam, K=k))])
    batch.reset(DT)
    m = _model_based_measurement(model, seed=8)
    tau = batch.step(m)
    q, qd = m.q[2], m.qd[2]
    e, ed = q - m.q_ref[2], qd - m.qd_ref[2]
    s = ed + lam * e
    np.testing.assert_allclose(batch.s[2], s, rtol=REL)
    expected = _by_crba(model, q, qd, m.qdd_ref[2] - lam * ed) - k * np.sign(s)
    np.testing.assert_allclose(tau[2], expected, rtol=1e-9, atol=1e-9)


def test_astsm_row_of_a_batch_follows_the_super_twisting_law_and_its_adaptation(model):
    g = ASTSMGains(
        Lambda=(4.0, 16.0, 16.0),
        alpha0=(2.0, 3.0, 5.0),
        alpha_min=(1.0, 3.0, 1.0),
        epsilon=(0.5, 1.0, 2.0),
        lam=1.0,
        omega1=20.0,
        gamma1=2.0,
        mu=0.2,
        eta=5.0,
    )
    dt = 0.01
    batch = ASTSM.stack([ASTSM(model, g), ASTSM(model)])
    batch.reset(dt)
    m = _model_based_measurement(model, seed=9, batch=2)
    # Row 0: s = ė + Λe = (0.25, −0.125, 0), exact with dyadic numbers: one joint of each
    # sign and one zero.
    m.q_ref[0], m.qd_ref[0] = [0.25, -0.5, 0.75], [0.5, 0.25, -0.125]
    m.q[0], m.qd[0] = m.q_ref[0] + [1 / 32, 1 / 64, -1 / 32], m.qd_ref[0] + [0.125, -0.375, 0.5]
    s = np.array([0.25, -0.125, 0.0])
    tau = batch.step(m)
    np.testing.assert_array_equal(batch.s[0], s)
    alpha = np.array([2.0, 3.0, 5.0])
    w = -alpha * np.sqrt(np.abs(s)) * np.sign(s)  # v = 0 on the first step
    acc = m.qdd_ref[0] - np.array([4.0, 16.0, 16.0]) * (m.qd[0] - m.qd_ref[0]) + w
    np.testing.assert_allclose(tau[0], _by_crba(model, m.q[0], m.qd[0], acc), rtol=1e-9)
    # v ← v − dt β sgn(s), β = 2εα + λ + 4ε²; α: +dt·20 where |s| > μ = 0.2 (joint 0), −dt·20
    # below it (joint 2), and +dt·η = +0.05 at the floor α_m (joint 1, α(0) = α_m = 3).
    eps = np.array([0.5, 1.0, 2.0])
    beta = 2 * eps * alpha + 1.0 + 4 * eps**2
    np.testing.assert_allclose(batch.v[0], -dt * beta * np.sign(s), rtol=REL)
    rate = 20.0 * math.sqrt(2.0 / 2.0)
    np.testing.assert_allclose(batch.alpha[0], alpha + dt * np.array([rate, 5.0, -rate]), rtol=REL)
