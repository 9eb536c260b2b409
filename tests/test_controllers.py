"""Tests of the controllers and the impedance outer loop.

See docs/method/controllers.md and docs/method/impedance.md#outer-loop-in-admittance-form.
"""

from __future__ import annotations

import ast
import inspect
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import scipy.integrate

import exopin.control.asmc as asmc_module
from exopin.control import (
    ASMC,
    ASTSM,
    CTC,
    SMC,
    ASMCGains,
    ASTSMGains,
    Controller,
    CTCGains,
    FixedImpedance,
    ImpedanceController,
    Measurement,
    SMCGains,
    TabulatedImpedance,
)
from exopin.control.smc import UNCERTAINTY_BOUND
from exopin.errors import ConfigError, ImpedanceError
from exopin.reference import load_reference

URDF = Path(__file__).resolve().parents[1] / "urdf" / "exo_leg_3dof.urdf"
OMEGA = 2 * math.pi / 1.1  # a gait-like fundamental [rad/s]


@pytest.fixture(scope="module")
def leg() -> pin.Model:
    return pin.buildModelFromUrdf(str(URDF))


def reference(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth gait-like θ_d(t) for the 3-DOF leg [rad] and its two derivatives."""
    mean = np.array([0.03, 0.2, 0.5])
    amp = np.array([0.05, 0.35, 0.4])
    phase = np.array([0.3, 0.0, -0.7])
    arg = OMEGA * t + phase
    return (
        mean + amp * np.sin(arg),
        amp * OMEGA * np.cos(arg),
        -amp * OMEGA**2 * np.sin(arg),
    )


def disturbance(t: float) -> np.ndarray:
    """A bounded, time-varying disturbance torque [N·m] (|τ_d| ≤ 3, 5, 3)."""
    return np.array([3.0, 5.0, 3.0]) * np.sin(np.array([1.7, 2.9, 4.3]) * t + 1.0)


def simulate_leg(
    controller: Controller,
    model: pin.Model,
    dt: float,
    duration: float,
    plant_dt: float = 2.5e-4,
    q0_offset: np.ndarray | None = None,
    with_disturbance: bool = False,
):
    """Closed loop on Pinocchio's ABA with RK4 at ``plant_dt``, ZOH torque, true-state feedback.

    Returns t, q, θ_d, τ (one row per control tick) and the controllers' logs of ``S``/``s``.
    """
    data = model.createData()
    substeps = int(round(dt / plant_dt))
    h = dt / substeps
    ticks = int(round(duration / dt))
    m = Measurement(model.nv)
    q, v, _ = reference(0.0)
    q = q + (0.0 if q0_offset is None else q0_offset)
    controller.reset(dt)
    log_t, log_q, log_qd, log_tau, log_s = [], [], [], [], []
    for k in range(ticks):
        t = k * dt
        qd_, vd_, ad_ = reference(t)
        m.t = t
        m.q[:], m.qd[:] = q, v
        m.q_ref[:], m.qd_ref[:], m.qdd_ref[:] = qd_, vd_, ad_
        tau = np.array(controller.step(m))
        log_t.append(t)
        log_q.append(q.copy())
        log_qd.append(qd_)
        log_tau.append(tau)
        log_s.append(np.array(getattr(controller, "S", getattr(controller, "s", np.zeros(3)))))
        for i in range(substeps):
            ts = t + i * h

            def f(qq, vv, tt, tau=tau):
                u = tau - (disturbance(tt) if with_disturbance else 0.0)
                return pin.aba(model, data, qq, vv, u)

            k1q, k1v = v, f(q, v, ts)
            k2q, k2v = v + 0.5 * h * k1v, f(q + 0.5 * h * k1q, v + 0.5 * h * k1v, ts + 0.5 * h)
            k3q, k3v = v + 0.5 * h * k2v, f(q + 0.5 * h * k2q, v + 0.5 * h * k2v, ts + 0.5 * h)
            k4q, k4v = v + h * k3v, f(q + h * k3q, v + h * k3v, ts + h)
            q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return (np.array(x) for x in (log_t, log_q, log_qd, log_tau, log_s))


# --- ASMC is model-free ------------------------------------------------------------------------


def _imported_modules(module) -> set[str]:
    tree = ast.parse(inspect.getsource(module))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            names.add(node.module or "")
    return names


def test_asmc_imports_nothing_from_pinocchio():
    import exopin.control.base as base_module
    import exopin.errors as errors_module
    import exopin.io.validation as validation_module

    for module in (asmc_module, base_module, errors_module, validation_module):
        imported = _imported_modules(module)
        assert not any(name.split(".")[0] in ("pinocchio", "pin") for name in imported), module
        assert all(
            getattr(value, "__name__", "").split(".")[0] != "pinocchio"
            for value in vars(module).values()
        )
    # What ASMC's module does import from exopin is only the protocol, the errors and the checks.
    exopin_imports = {n for n in _imported_modules(asmc_module) if n.startswith("exopin")}
    assert exopin_imports == {"exopin.control.base", "exopin.errors", "exopin.io.validation"}


# --- ASMC: the sliding variable on a double integrator -----------------------------------------


def _asmc_on_double_integrator(gains: ASMCGains, ticks: int = 3000, dt: float = 1e-3):
    """ASMC on θ̈ = b ⊙ (τ + d(t)): three decoupled joints with the leg's input gains b and an
    unknown bounded disturbance, integrated exactly over each period (τ and d held). ASMC
    knows neither b nor d."""
    b = np.array([0.185, 0.884, 9.53])
    ctrl = ASMC(3, gains)
    ctrl.reset(dt)
    m = Measurement(3)
    q, v, _ = reference(0.0)
    q = q + np.array([0.05, -0.05, 0.08])
    v = np.zeros(3)
    S = np.zeros((ticks, 3))
    err = np.zeros((ticks, 3))
    for k in range(ticks):
        t = k * dt
        m.t = t
        m.q[:], m.qd[:] = q, v
        m.q_ref[:], m.qd_ref[:], m.qdd_ref[:] = reference(t)
        tau = ctrl.step(m)
        S[k] = ctrl.S
        err[k] = q - m.q_ref
        acc = b * (tau + disturbance(t))
        q = q + v * dt + 0.5 * acc * dt**2
        v = v + acc * dt
    return np.arange(ticks) * dt, S, err


def test_asmc_sliding_variable_falls_below_5pct_of_its_start_and_shrinks_with_gamma():
    t, S, err = _asmc_on_double_integrator(ASMCGains())
    late = t > 0.5
    norm = np.linalg.norm(S, axis=1)
    # S starts large (ė(0) = −θ̇_d(0)) and within 0.5 s falls below 5 % of that, for good.
    assert norm[0] > 1.0  # ‖S_0‖ = ‖θ̇_d(0)‖-dominated: measured 2.67; a start worth the name
    assert np.max(norm[late]) < 0.05 * norm[0]  # measured 4.47 %: the bound is the claim
    # S does not go to exactly zero: τ = −ΓS − Λ sgn(S) must supply the tracking torque, and
    # with the leakage of eq 17 S is only ultimately bounded (Theorem 1). The bound is set by
    # the gains: with the printed adaptation rate (ρ = 1, where ΓS carries the torque) doubling
    # Γ about halves the neighbourhood.
    printed = ASMCGains(rho=(1.0, 1.0, 1.0))
    stiffer = ASMCGains(rho=(1.0, 1.0, 1.0), Gamma=tuple(2 * np.array(printed.Gamma)))
    radius = [
        np.max(np.linalg.norm(_asmc_on_double_integrator(g)[1][late], axis=1))
        for g in (printed, stiffer)
    ]
    # Ideal 0.5 (radius ∝ 1/Γ); measured 0.531: the band tells ∝ 1/Γ from ∝ 1/√Γ (0.71) and Γ⁰.
    assert 0.4 < radius[1] / radius[0] < 0.65
    # Near Ṡ = 0 the error dynamics of eq 26 take the tracking error to (almost) zero.
    assert np.max(np.abs(err[t > 1.5])) < math.radians(0.05)  # measured 0.0090°; 5× margin


def test_asmc_reset_restores_every_state():
    ctrl = ASMC(3, ASMCGains(sgn="sat"))
    m = Measurement(3)
    outputs = []
    for _ in range(2):
        ctrl.reset(1e-3)
        run = []
        for k in range(50):
            m.q[:] = 0.01 * np.sin(k + np.arange(3))
            m.qd[:] = 0.1 * np.cos(k + np.arange(3))
            run.append(ctrl.step(m).copy())
        outputs.append(np.array(run))
    np.testing.assert_array_equal(outputs[0], outputs[1])


def _held_error_run(gains: ASMCGains, limit: float, ticks: int = 200, dt: float = 1e-3):
    """ASMC facing a held error e = (0.2, −0.1, 0.05) rad, ė = 0, behind an actuator clipped at
    ±limit: returns the integral of eq 9, the commands and Ω̂1 after every tick."""
    ctrl = ASMC(3, gains)
    ctrl.reset(dt)
    m = Measurement(3)
    m.q[:] = [0.2, -0.1, 0.05]
    integral, commands, omega1 = [], [], []
    for k in range(ticks):
        m.t = k * dt
        tau = ctrl.step(m)
        commands.append(tau.copy())
        m.tau_prev[:] = np.clip(tau, -limit, limit)  # what the actuator applied
        integral.append(ctrl._integral.copy())
        omega1.append(ctrl.omega_hat[0])
    return np.array(integral), np.array(commands), np.array(omega1)


def test_asmc_anti_windup_stops_the_integral_and_the_adaptation_while_saturated():
    dt, ticks = 1e-3, 200
    e = np.array([0.2, -0.1, 0.05])
    g = ASMCGains()
    # Without anti-windup the integral of eq 9 grows as the closed form k dt λ1 ‖e‖^(p−1) e.
    plain, cmd, w_plain = _held_error_run(g, limit=0.05, ticks=ticks, dt=dt)
    rate = dt * g.lambda1 * np.linalg.norm(e) ** (g.p_effective - 1.0) * e
    # rtol: a sum of ≤ 200 equal increments, ≤ 200 ulp ≈ 4e-14 of rounding; measured 3.8e-15.
    np.testing.assert_allclose(plain, np.outer(np.arange(1, ticks + 1), rate), rtol=1e-12)
    assert np.all(cmd[0] == 0.0)  # S_0 = 0: the integral starts at 0 and ė = 0
    # then every command is past the 0.05 N·m limit (the limit itself; smallest measured 0.098)
    assert np.all(np.abs(cmd[1:]) > 0.05)
    # With it, nothing winds up once the first clipped torque is seen (at tick 2, the applied
    # torque of tick 1), and from then on Ω̂ only decays.
    aw = ASMCGains(anti_windup=True)
    held, _, w_held = _held_error_run(aw, limit=0.05, ticks=ticks, dt=dt)
    # rtol 1e-12 (three lines): one or two increments and one multiply per tick, a few ulp;
    # measured 0, 0 and 1.1e-16.
    np.testing.assert_allclose(held[0], rate, rtol=1e-12)
    np.testing.assert_allclose(held[1:], np.tile(2 * rate, (ticks - 1, 1)), rtol=1e-12)
    decay = math.exp(-aw.gamma[0] * dt)
    np.testing.assert_allclose(w_held[2:] / w_held[1:-1], decay, rtol=1e-12)
    assert w_plain[-1] > 10 * w_held[-1]  # measured 175×: the held Ω̂ did not grow
    # An actuator that follows every command: anti-windup changes nothing, bit for bit.
    free = _held_error_run(aw, limit=np.inf, ticks=ticks, dt=dt)
    for a, b in zip(free, _held_error_run(g, limit=np.inf, ticks=ticks, dt=dt), strict=True):
        np.testing.assert_array_equal(a, b)


def test_asmc_anti_windup_lets_the_integral_unwind():
    """A joint clipped while its integral points back out of the limit keeps integrating."""
    ctrl = ASMC(3, ASMCGains(anti_windup=True))
    ctrl.reset(1e-3)
    m = Measurement(3)
    m.q[:] = [0.2, 0.0, 0.0]
    ctrl.step(m)  # τ_0 < 0 (e_0 > 0); the increment of the integral is positive
    m.tau_prev[:] = ctrl._tau
    m.tau_prev[0] -= 5.0  # the drive applied more negative torque than commanded
    before = ctrl._integral.copy()
    ctrl.step(m)
    assert ctrl._integral[0] > before[0]  # δ (τ_cmd − τ_applied) > 0: unwinding, kept


def test_asmc_anti_windup_must_be_a_boolean():
    with pytest.raises(ConfigError, match="anti_windup must be true or false"):
        ASMCGains(anti_windup="yes")


# --- CTC: the zero-order hold costs O(dt) ------------------------------------------------------


def test_ctc_on_the_exact_model_tracks_within_a_tolerance_that_shrinks_with_dt(leg):
    # Exact model, true state, θ(0) = θ_d(0), no disturbance: the only error source is the
    # zero-order hold of τ over each control period, so the error is O(dt). The plant step is
    # the same (0.25 ms) for both periods, so RK4's own error is far below it.
    peaks = {}
    for dt in (2e-3, 5e-4):
        t, q, qd, _, _ = simulate_leg(CTC(leg), leg, dt, duration=1.0)
        peaks[dt] = np.max(np.abs(q - qd))
    ratio = peaks[2e-3] / peaks[5e-4]
    assert 3.0 < ratio < 5.0  # the dt ratio is 4 (measured 3.94); O(dt²) would give 16
    assert peaks[5e-4] < math.radians(0.01)  # measured 0.0058°; 1.7× margin


# --- SMC chatters, ASMC does not ------------------------------------------------------------------


def test_smc_chatters_and_asmc_torque_varies_10x_less(leg):
    def total_variation_rate(controller):
        t, q, qd, tau, _ = simulate_leg(
            controller, leg, 1e-3, duration=1.0, plant_dt=1e-3, with_disturbance=True
        )
        late = t > 0.3
        return np.abs(np.diff(tau[late], axis=0)).sum(axis=0) / (t[late][-1] - t[late][0])

    smc = total_variation_rate(SMC(leg))
    asmc = total_variation_rate(ASMC(3))
    # Exact sign: SMC's torque switches by 2K at almost every tick.
    assert np.all(smc > 10 * asmc)  # measured 69× to 1394× (per joint)
    # 2K/dt is the rate of a switch at every tick; measured 0.89 to 0.95 of it. 0.5: more than
    # half the ticks switch (was 0.3).
    assert np.all(smc > 0.5 * 2 * np.array(UNCERTAINTY_BOUND) / 1e-3)


# --- ASTSM --------------------------------------------------------------------------------------


def test_astsm_keeps_the_sliding_variable_within_its_target_accuracy(leg):
    t, q, qd, tau, s = simulate_leg(
        ASTSM(leg),
        leg,
        1e-3,
        duration=2.0,
        plant_dt=1e-3,
        with_disturbance=True,
        q0_offset=np.array([0.02, -0.03, 0.04]),
    )
    mu = ASTSMGains().mu
    assert np.max(np.abs(s[0])) > 5 * mu  # measured 20 μ: the start is far outside the target
    # μ is the accuracy the gain adaptation aims for (the gain shrinks inside |s| < μ);
    # measured 0.22 μ after 1 s, so the bound is μ itself (was 2 μ), 4.5× margin.
    assert np.max(np.abs(s[t > 1.0])) < mu


# --- the impedance outer loop -----------------------------------------------------------------


class Recorder(Controller):
    """An inner controller that records the reference it is given and returns zero torque."""

    name = "recorder"

    def __init__(self, n: int = 3):
        self.n = n
        self.log: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def reset(self, dt: float) -> None:
        self.log = []

    def step(self, m: Measurement) -> np.ndarray:
        self.log.append((m.q_ref.copy(), m.qd_ref.copy(), m.qdd_ref.copy()))
        return np.zeros(self.n)


def _spd(rng, n, low, high):
    """A random symmetric positive definite n×n matrix with eigenvalues in [low, high]."""
    basis, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return basis @ np.diag(rng.uniform(low, high, n)) @ basis.T


def _varying(t, period=1.1):
    """A smooth periodic impedance (M_d, C_d, K_d) with full matrices."""
    phase = 2 * math.pi * t / period
    base = np.array([[1.0, 0.2, 0.0], [0.2, 0.8, 0.1], [0.0, 0.1, 0.3]])
    M = base * (1.0 + 0.3 * math.sin(phase))
    C = 4.0 * base + np.diag([1.0, 0.5, 0.2]) * (1.0 + 0.5 * math.cos(phase))
    K = np.array([[60.0, 10.0, 0.0], [10.0, 50.0, 5.0], [0.0, 5.0, 20.0]]) * (
        1.0 + 0.4 * math.sin(phase + 0.5)
    )
    return M, C, K


def _run_impedance(impedance, tau_e, ticks, dt=1e-3, seed=0):
    inner = Recorder()
    ctrl = ImpedanceController(inner, impedance)
    ctrl.reset(dt)
    m = Measurement(3)
    rng = np.random.default_rng(seed)
    desired, xi = [], []
    for k in range(ticks):
        m.t = k * dt
        m.q_ref[:], m.qd_ref[:], m.qdd_ref[:] = rng.normal(size=(3, 3))
        m.tau_e[:] = tau_e(k * dt)
        desired.append((m.q_ref.copy(), m.qd_ref.copy(), m.qdd_ref.copy()))
        ctrl.step(m)
        # The caller's Measurement now holds θ_r: what the inner controller saw.
        assert np.array_equal(m.q_ref, inner.log[-1][0])
        assert np.array_equal(m.q_ref, ctrl.theta_r)
        xi.append(np.concatenate([ctrl.xi, ctrl.xi_dot, ctrl.xi_ddot]))
    return ctrl, inner.log, desired, np.array(xi)


@pytest.mark.parametrize("kind", ["fixed", "tabulated", "callable"])
def test_impedance_with_zero_interaction_leaves_the_reference_exactly(kind):
    rng = np.random.default_rng(1)
    if kind == "fixed":
        imp = FixedImpedance(_spd(rng, 3, 0.5, 2), _spd(rng, 3, 5, 20), _spd(rng, 3, 50, 200))
    elif kind == "tabulated":
        imp = TabulatedImpedance.sample(_varying, 1.1, 1e-3)
    else:
        imp = _varying
    _, seen, given, _ = _run_impedance(imp, lambda t: np.zeros(3), 300)
    for (q_r, qd_r, qdd_r), (q_d, qd_d, qdd_d) in zip(seen, given, strict=True):
        assert np.array_equal(q_r, q_d)
        assert np.array_equal(qd_r, qd_d)
        assert np.array_equal(qdd_r, qdd_d)


def test_fixed_impedance_under_constant_torque_settles_at_the_static_deflection():
    rng = np.random.default_rng(2)
    M, C, K = _spd(rng, 3, 0.5, 2.0), _spd(rng, 3, 20.0, 40.0), _spd(rng, 3, 50.0, 200.0)
    # a full, non-diagonal K_d (largest off-diagonal measured 17.8 N·m/rad; 1 is clearly ≠ 0)
    assert np.max(np.abs(K - np.diag(np.diag(K)))) > 1.0
    tau_e = np.array([5.0, -3.0, 2.0])
    ctrl, seen, given, xi = _run_impedance(FixedImpedance(M, C, K), lambda t: tau_e, 10000)
    static = np.linalg.solve(K, tau_e)
    # Slowest mode decays at 3.28 /s: after 10 s the transient is e^(−32.8) ≈ 6e-15 relative;
    # measured 6.8e-14 (position) and 9.8e-15 rad/s (velocity) of rounding; 1e-9 leaves room
    # for another BLAS while any unsettled or wrong deflection would be ≥ 1e-6.
    np.testing.assert_allclose(xi[-1, :3], static, rtol=1e-9)
    np.testing.assert_allclose(xi[-1, 3:], 0.0, atol=1e-9)
    # θ_r − θ_d seen by the inner controller is that same deflection.
    np.testing.assert_allclose(seen[-1][0] - given[-1][0], static, rtol=1e-9)
    # The deflection was reached, not assumed: ξ started at zero.
    assert np.all(xi[0, :3] == 0.0)


def test_impedance_integrator_against_solve_ivp_on_a_time_varying_impedance():
    def tau_e(t):
        return np.array([4.0, -2.0, 1.0])

    def rhs(t, x):
        M, C, K = _varying(t)
        return np.concatenate([x[3:], np.linalg.solve(M, tau_e(t) - C @ x[3:] - K @ x[:3])])

    duration = 2.2
    exact = scipy.integrate.solve_ivp(
        rhs,
        (0.0, duration),
        np.zeros(6),
        method="DOP853",
        rtol=1e-11,
        atol=1e-13,
        dense_output=True,
    )
    errors = {}
    for dt in (2e-3, 1e-3):
        ticks = int(round(duration / dt))
        _, _, _, xi = _run_impedance(TabulatedImpedance.sample(_varying, 1.1, dt), tau_e, ticks, dt)
        t = np.arange(ticks) * dt
        reference_state = exact.sol(t).T
        errors[dt] = np.max(np.abs(xi[:, :6] - reference_state))
        scale = np.max(np.abs(reference_state))
        assert errors[dt] < 1e-4 * scale  # measured 4.2e-5 (2 ms) and 1.0e-5 (1 ms) of scale
    # Exponential midpoint: second order, ratio 4 for halved dt (measured 4.0000); first order
    # would give 2, third 8.
    assert 3.0 < errors[2e-3] / errors[1e-3] < 5.0


def test_tabulated_and_callable_impedance_agree():
    def tau_e(t):
        return np.array([math.sin(3 * t), 1.0, -0.5])

    _, _, _, tabulated = _run_impedance(TabulatedImpedance.sample(_varying, 1.1, 1e-3), tau_e, 500)
    _, _, _, direct = _run_impedance(_varying, tau_e, 500)
    # Same samples on the same grid: measured bit-identical here; rtol 1e-12 (≈ 5e3 ulp) and
    # atol 1e-14 (values of order 1) only allow another BLAS's batched solve to round otherwise.
    np.testing.assert_allclose(tabulated, direct, rtol=1e-12, atol=1e-14)


def test_tabulated_impedance_lookup_is_periodic():
    table = TabulatedImpedance.sample(_varying, 1.1, 1e-3)
    for t in (0.0, 0.3, 0.5005, 1.0):
        for got, want in zip(table(t + 2 * 1.1), _varying(round(t / 1e-3) * 1e-3), strict=True):
            # the stored sample itself (measured equal); 1e-12 allows for rounding of t + 2.2
            np.testing.assert_allclose(got, want, rtol=1e-12)
    # The cycle mean of each matrix, known in closed form: the sine and cosine factors of
    # _varying average to zero over the 1100 equally spaced samples of a whole period.
    base = np.array([[1.0, 0.2, 0.0], [0.2, 0.8, 0.1], [0.0, 0.1, 0.3]])
    mean = table.cycle_mean()
    # atol: a mean of 1100 terms of order 1e2, ~1e3 ulp of 1e2 ≈ 1e-11; measured 7.8e-14
    np.testing.assert_allclose(mean.M_d, base, rtol=0, atol=1e-11)
    np.testing.assert_allclose(mean.C_d, 4.0 * base + np.diag([1.0, 0.5, 0.2]), rtol=0, atol=1e-11)
    np.testing.assert_allclose(
        mean.K_d, [[60.0, 10.0, 0.0], [10.0, 50.0, 5.0], [0.0, 5.0, 20.0]], rtol=0, atol=1e-11
    )


def test_impedance_inputs_are_checked():
    eye = np.eye(3)
    with pytest.raises(ImpedanceError, match="positive definite"):
        FixedImpedance(eye, eye, np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(ImpedanceError, match="symmetric"):
        FixedImpedance(eye, eye + np.triu(np.ones((3, 3)), 1), eye)
    with pytest.raises(ImpedanceError, match="same shape"):
        FixedImpedance(eye, eye, np.eye(2))
    table = np.repeat(eye[None], 10, axis=0)
    with pytest.raises(ImpedanceError, match="samples"):
        TabulatedImpedance(1.1, 1e-3, table, table, table)
    ctrl = ImpedanceController(Recorder(), TabulatedImpedance(0.02, 2e-3, table, table, table))
    with pytest.raises(ImpedanceError, match="control period"):
        ctrl.reset(1e-3)


# --- gains ---------------------------------------------------------------------------------------


def test_default_gains_follow_the_stated_rule(leg):
    omega_c = 25.0
    # M̄_j: the cycle mean of 1/(M⁻¹)_jj along the natural gait, computed here with CRBA and a
    # dense inverse (exopin.model.scales uses Pinocchio's computeMinverse: an independent path)
    reference = load_reference("natural", ("hip_abduction", "hip_flexion", "knee_flexion"))
    q = reference.evaluate(np.arange(100) / 100 * reference.period)[0]
    data = leg.createData()
    diag = []
    for qk in q:
        m = pin.crba(leg, data, qk)
        m = np.triu(m) + np.triu(m, 1).T
        diag.append(np.diag(np.linalg.inv(m)))
    inertia = np.mean(1.0 / np.array(diag), axis=0)
    rule = ASMCGains.from_bandwidth(omega_c, inertia)
    default = ASMCGains()
    # rtol 1e-3 (here and below): the defaults are the rule's values rounded to five
    # significant figures, from exopin.model.scales' own sampling of the cycle; measured ≤ 7.4e-5
    # relative. A wrong rule or inertia is off by far more than 0.1 %.
    np.testing.assert_allclose(default.Gamma, rule.Gamma, rtol=1e-3)
    np.testing.assert_allclose(
        [default.lambda1, default.lambda2], [rule.lambda1, rule.lambda2], rtol=1e-3
    )
    assert default.p_effective == pytest.approx(1 / 3)  # q/p of odd integers; measured exact
    assert CTCGains() == CTCGains.from_bandwidth(omega_c)
    assert SMCGains() == SMCGains.from_bandwidth(omega_c)
    accel = np.array(UNCERTAINTY_BOUND) * OMEGA / inertia
    rule = ASTSMGains.from_bandwidth(omega_c, accel)
    for name in ("alpha0", "alpha_min", "epsilon"):
        # the same five-figure rounding as above: measured ≤ 2.5e-5 relative
        np.testing.assert_allclose(getattr(ASTSMGains(), name), getattr(rule, name), rtol=1e-3)


@pytest.mark.parametrize(
    "make",
    [
        lambda leg: ASMC(3, ASMCGains(q=1.0)),
        lambda leg: ASMC(3, ASMCGains(q=0.5, p=1.5)),
        lambda leg: ASMC(3, ASMCGains(Gamma=(1.0, -1.0, 1.0))),
        lambda leg: ASMC(3, ASMCGains(Gamma=(1.0, 1.0))),
        lambda leg: ASMC(3, ASMCGains(sgn="sign")),
        lambda leg: ASMC(3, ASMCGains(phi=0.0)),
        lambda leg: ASMC(3, ASMCGains(gamma=(1.0, 0.0, 1.0))),
        lambda leg: CTC(leg, CTCGains(Kp=0.0)),
        lambda leg: CTC(leg, CTCGains(Kv=(1.0, 2.0))),
        lambda leg: SMC(leg, SMCGains(K=(1.0, float("nan"), 1.0))),
        lambda leg: ASTSM(leg, ASTSMGains(alpha0=1.0, alpha_min=2.0)),
        lambda leg: ASTSM(leg, ASTSMGains(mu=-0.1)),
        lambda leg: CTC("not a model"),
        lambda leg: ASMC(3).reset(0.0),
    ],
)
def test_invalid_gains_raise_config_error(leg, make):
    with pytest.raises(ConfigError):
        make(leg)
