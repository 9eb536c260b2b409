r"""ASMC term by term against values derived by hand from the paper's eq 9, 15, 16 and 17.

The measurement is chosen so that every norm is a round number: e = θ − θ_r = (0.72, −0.96)
(‖e‖ = 1.2), ė = (0.96, 1.28) (‖ė‖ = 1.6), so ‖Φ‖ = ‖[e; ė]‖ = 2 exactly, and with
Ω̂(0) = (1, 10, 100) the switching gain is Λ = 1 + 10·2 + 100·2² = 421: each Ω̂_i contributes a
different decimal place, so a dropped or mis-powered term shows in the digits. Γ = (2, 3).
Tolerances: a handful of float operations on O(1–500) numbers, rel = 1e-12, unless said.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate

from exopin.control.asmc import ASMC, ASMCGains
from exopin.control.base import Measurement
from exopin.errors import ConfigError

REL = 1e-12  # float rounding only (see the module docstring)
E = np.array([0.72, -0.96])  # ‖e‖ = 1.2
ED = np.array([0.96, 1.28])  # ‖ė‖ = 1.6
Q_REF = np.array([0.1, -0.2])
QD_REF = np.array([-0.3, 0.4])
DT = 0.01


def gains(**kw) -> ASMCGains:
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
    base.update(kw)
    return ASMCGains(**base)


def measurement(e=E, ed=ED, tau_prev=(0.0, 0.0)) -> Measurement:
    m = Measurement(2)
    m.q_ref[:] = Q_REF
    m.qd_ref[:] = QD_REF
    m.q[:] = Q_REF + np.asarray(e)
    m.qd[:] = QD_REF + np.asarray(ed)
    m.tau_prev[:] = tau_prev
    return m


def first_step(**kw) -> tuple[ASMC, np.ndarray]:
    ctrl = ASMC(2, gains(**kw))
    ctrl.reset(DT)
    return ctrl, ctrl.step(measurement()).copy()


def test_the_first_step_is_gamma_s_plus_lambda_sign_s():
    ctrl, tau = first_step()
    # Integral 0 at t = 0 → S = ė = (0.96, 1.28); Λ = 421; sgn(S) = (1, 1):
    # τ = −(2·0.96 + 421, 3·1.28 + 421) = (−422.92, −424.84).
    np.testing.assert_allclose(ctrl.S, ED, rtol=REL)
    assert ctrl.Lambda == pytest.approx(421.0, rel=REL)
    np.testing.assert_allclose(tau, [-422.92, -424.84], rtol=REL)


def test_sign_follows_each_joint_of_s():
    ctrl = ASMC(2, gains())
    ctrl.reset(DT)
    tau = ctrl.step(measurement(ed=(-0.96, 1.28)))
    # S = (−0.96, 1.28): τ_0 = −(2·(−0.96) − 421) = 422.92, τ_1 = −424.84.
    np.testing.assert_allclose(tau, [422.92, -424.84], rtol=REL)


def test_exact_sign_of_zero_is_zero():
    ctrl = ASMC(2, gains())
    ctrl.reset(DT)
    tau = ctrl.step(measurement(ed=(0.0, 1.28)))
    # S_0 = 0 → no switching on joint 0; ‖Φ‖ = ‖(1.2, 1.28)‖, Λ = 1 + 10‖Φ‖ + 100‖Φ‖².
    phi = math.hypot(1.2, 1.28)
    lam = 1.0 + 10.0 * phi + 100.0 * phi**2
    np.testing.assert_allclose(tau, [0.0, -(3.0 * 1.28 + lam)], rtol=REL, atol=1e-15)


def test_tanh_smoothing_of_the_switch():
    _, tau = first_step(sgn="tanh", phi=0.5)
    # tanh(S/φ) = tanh(1.92), tanh(2.56).
    expected = [-(1.92 + 421 * math.tanh(1.92)), -(3.84 + 421 * math.tanh(2.56))]
    np.testing.assert_allclose(tau, expected, rtol=REL)


def test_saturated_boundary_layer():
    _, tau = first_step(sgn="sat", phi=2.0)
    # S/φ = (0.48, 0.64), inside the layer: linear.
    np.testing.assert_allclose(tau, [-(1.92 + 421 * 0.48), -(3.84 + 421 * 0.64)], rtol=REL)
    ctrl = ASMC(2, gains(sgn="sat", phi=0.5))
    ctrl.reset(DT)
    tau = ctrl.step(measurement(ed=(-0.96, 1.28)))
    # S/φ = (−1.92, 2.56): clipped to (−1, 1).
    np.testing.assert_allclose(tau, [-(-1.92 - 421.0), -(3.84 + 421.0)], rtol=REL)


def test_lambda_scale_multiplies_only_the_switching_term():
    _, tau = first_step(Lambda_scale=(0.5, 1.0))
    np.testing.assert_allclose(tau, [-(1.92 + 0.5 * 421), -(3.84 + 421)], rtol=REL)
    # every κ_j below 1 (a light robot's every joint): each still scales its own switching term
    _, tau = first_step(Lambda_scale=(0.5, 0.25))
    np.testing.assert_allclose(tau, [-(1.92 + 0.5 * 421), -(3.84 + 0.25 * 421)], rtol=REL)


def test_sliding_integral_advances_by_forward_euler_of_eq9():
    ctrl, _ = first_step()
    ctrl.step(measurement())
    # S_2 = ė + dt(λ1‖e‖^(p−1) e + λ2‖ė‖^(q−1) ė), p = q/(2 − q) = 1/3, q = 1/2:
    a = 4.0 * 1.2 ** (1 / 3 - 1)  # λ1‖e‖^(p−1)
    b = 9.0 * 1.6 ** (0.5 - 1)  # λ2‖ė‖^(q−1)
    np.testing.assert_allclose(ctrl.S, ED + DT * (a * E + b * ED), rtol=REL)


def test_explicit_p_is_used_in_the_integral():
    ctrl, _ = first_step(p=0.8)
    ctrl.step(measurement())
    a = 4.0 * 1.2 ** (0.8 - 1)
    b = 9.0 * 1.6 ** (0.5 - 1)
    np.testing.assert_allclose(ctrl.S, ED + DT * (a * E + b * ED), rtol=REL)


def test_zero_error_leaves_the_integral_at_zero():
    ctrl = ASMC(2, gains())
    ctrl.reset(DT)
    for _ in range(3):
        tau = ctrl.step(measurement(e=(0.0, 0.0), ed=(0.0, 0.0)))
    assert np.all(np.isfinite(tau))
    np.testing.assert_array_equal(ctrl.S, [0.0, 0.0])
    np.testing.assert_array_equal(tau, [0.0, 0.0])


def test_zero_velocity_error_integrates_the_position_term_only():
    ctrl = ASMC(2, gains())
    ctrl.reset(DT)
    ctrl.step(measurement(ed=(0.0, 0.0)))
    ctrl.step(measurement(ed=(0.0, 0.0)))
    np.testing.assert_allclose(ctrl.S, DT * 4.0 * 1.2 ** (1 / 3 - 1) * E, rtol=REL)


def test_zero_position_error_integrates_the_velocity_term_only():
    ctrl = ASMC(2, gains())
    ctrl.reset(DT)
    ctrl.step(measurement(e=(0.0, 0.0)))
    ctrl.step(measurement(e=(0.0, 0.0)))
    np.testing.assert_allclose(ctrl.S, ED + DT * 9.0 * 1.6 ** (0.5 - 1) * ED, rtol=REL)


def _adapted_by_ode(omega0, gamma, rho, drive, dt):
    """Integrate eq 17, dΩ̂/dt = ρ·drive − γΩ̂, numerically over one period (a second algorithm)."""
    sol = scipy.integrate.solve_ivp(
        lambda _t, w: rho * drive - gamma * w, (0.0, dt), [omega0], rtol=1e-12, atol=1e-14
    )
    return sol.y[0, -1]


def test_adaptive_law_matches_an_ode_solver_over_one_period():
    ctrl, _ = first_step()
    norm_s, norm_phi = 1.6, 2.0  # ‖S‖ = ‖ė‖ on the first step
    omega0, gamma, rho = (1.0, 10.0, 100.0), (1.0, 2.0, 4.0), (3.0, 5.0, 7.0)
    expected = [
        _adapted_by_ode(omega0[i], gamma[i], rho[i], norm_s * norm_phi**i, DT) for i in range(3)
    ]
    # solve_ivp at rtol 1e-12 on a scalar linear ODE: agreement to ~1e-10 relative.
    np.testing.assert_allclose(ctrl.omega_hat, expected, rtol=1e-9)


def test_adaptive_gains_decay_at_their_leakage_rates_without_error():
    ctrl = ASMC(2, gains())
    ctrl.reset(DT)
    steps = 50
    for _ in range(steps):
        ctrl.step(measurement(e=(0.0, 0.0), ed=(0.0, 0.0)))
    # t = 50 · 0.01 = 0.5 s. S = 0 → Ω̂_i(t) = Ω̂_i(0) e^(−γ_i t): (e^(−0.5), 10 e^(−1), 100 e^(−2)).
    expected = [math.exp(-0.5), 10 * math.exp(-1.0), 100 * math.exp(-2.0)]
    np.testing.assert_allclose(ctrl.omega_hat, expected, rtol=1e-12)
    # Λ of the last step used the gains before its own update: one period less of decay.
    assert ctrl.Lambda == pytest.approx(expected[0] * math.exp(DT), rel=1e-12)


def test_adaptive_gains_settle_at_rho_drive_over_gamma():
    # Hold S and Φ constant: e = 0 and ė = 0 except S from a frozen integral is impossible, so
    # use ė constant with a tiny λ2 (integral growth 1e-12 per step, negligible over 2000 steps).
    ctrl = ASMC(2, gains(lambda2=1e-10, lambda1=1e-10))
    ctrl.reset(DT)
    for _ in range(2000):  # 20 s = 20 time constants of the slowest γ = 1
        ctrl.step(measurement(e=(0.0, 0.0)))
    # Steady state of eq 17: Ω̂_i = ρ_i ‖S‖ ‖Φ‖^(i−1)/γ_i with ‖S‖ = ‖Φ‖ = 1.6:
    expected = [3.0 * 1.6 / 1.0, 5.0 * 1.6 * 1.6 / 2.0, 7.0 * 1.6 * 1.6**2 / 4.0]
    np.testing.assert_allclose(ctrl.omega_hat, expected, rtol=1e-6)  # e^(−20) ≈ 2e-9 left


def test_reset_restores_the_initial_state():
    ctrl, tau = first_step()
    ctrl.step(measurement())
    ctrl.reset(DT)
    np.testing.assert_array_equal(ctrl.omega_hat, [1.0, 10.0, 100.0])
    np.testing.assert_array_equal(ctrl.S, [0.0, 0.0])
    assert ctrl.Lambda == 0.0
    again = ctrl.step(measurement())
    np.testing.assert_array_equal(again, tau)


@pytest.mark.parametrize("dt", [0.0, -1e-3, float("nan"), float("inf")])
def test_reset_refuses_a_bad_period(dt):
    with pytest.raises(ConfigError, match="control period"):
        ASMC(2, gains()).reset(dt)


def test_anti_windup_freezes_the_winding_joint_and_the_adaptation():
    ctrl = ASMC(2, gains(anti_windup=True))
    ctrl.reset(DT)
    tau1 = ctrl.step(measurement()).copy()  # τ_prev = 0 = last command (reset): no windup
    omega1 = ctrl.omega_hat
    # The drive applied 1 N·m more than commanded on joint 0, 1 N·m less on joint 1:
    # excess = command − applied = (−1, +1). Both increments δ_j of this step are > 0
    # (δ_1 = dt(4·1.2^(−2/3)(−0.96) + 9·1.6^(−1/2)·1.28) > 0): δ_0·(−1) < 0 winds up → frozen,
    # δ_1·(+1) > 0 → advances.
    applied = tau1 - np.array([-1.0, 1.0])
    ctrl.step(measurement(tau_prev=applied))
    a = 4.0 * 1.2 ** (1 / 3 - 1)
    b = 9.0 * 1.6 ** (0.5 - 1)
    incr1 = DT * (a * E + b * ED)  # the first step's increment (no windup then)
    incr2 = incr1.copy()
    incr2[0] = 0.0
    decay = np.exp(-np.array([1.0, 2.0, 4.0]) * DT)
    np.testing.assert_allclose(ctrl.omega_hat, decay * omega1, rtol=REL)  # decays only
    tau2 = ctrl._tau.copy()  # noqa: SLF001 - the last command, to apply it exactly next step
    ctrl.step(measurement(tau_prev=tau2))
    np.testing.assert_allclose(ctrl.S, ED + incr1 + incr2, rtol=REL)


def test_without_anti_windup_a_saturated_step_still_integrates_and_adapts():
    ctrl = ASMC(2, gains())
    ctrl.reset(DT)
    tau1 = ctrl.step(measurement()).copy()
    omega1 = ctrl.omega_hat
    ctrl.step(measurement(tau_prev=tau1 - np.array([-1.0, 1.0])))
    assert np.all(ctrl.omega_hat != np.exp(-np.array([1.0, 2.0, 4.0]) * DT) * omega1)
    a = 4.0 * 1.2 ** (1 / 3 - 1)
    b = 9.0 * 1.6 ** (0.5 - 1)
    ctrl.step(measurement())
    np.testing.assert_allclose(ctrl.S, ED + 2 * DT * (a * E + b * ED), rtol=REL)


def test_anti_windup_without_an_excess_is_the_plain_law():
    plain, aw = ASMC(2, gains()), ASMC(2, gains(anti_windup=True))
    for ctrl in (plain, aw):
        ctrl.reset(DT)
    for _ in range(5):
        t_plain = plain.step(measurement(tau_prev=plain._tau)).copy()  # noqa: SLF001
        t_aw = aw.step(measurement(tau_prev=aw._tau)).copy()  # noqa: SLF001
        np.testing.assert_array_equal(t_plain, t_aw)


def test_p_defaults_to_the_homogeneity_condition():
    # Bhat & Bernstein: p = q/(2 − q); q = 0.5 → 1/3, q = 0.8 → 2/3.
    assert ASMCGains(q=0.5).p_effective == pytest.approx(1 / 3, rel=REL)
    assert ASMCGains(q=0.8).p_effective == pytest.approx(2 / 3, rel=REL)
    assert ASMCGains(q=0.8, p=0.25).p_effective == 0.25


def test_from_bandwidth_by_hand():
    # ω_c = 10, e* = 0.04, q = 1/2 (p = 1/3): λ1 = 100·0.04^(2/3), λ2 = 20·(0.4)^(1/2), Γ = 4·10·M̄.
    g = ASMCGains.from_bandwidth(10.0, [2.0, 0.5], error_scale=0.04)
    assert g.lambda1 == pytest.approx(100 * 0.04 ** (2 / 3), rel=REL)
    assert g.lambda2 == pytest.approx(20 * 0.4**0.5, rel=REL)
    assert g.Gamma == pytest.approx((80.0, 20.0), rel=REL)
    g = ASMCGains.from_bandwidth(10.0, [1.0], error_scale=0.04, sliding_factor=2.0, q=0.8)
    # p = 0.8/1.2 = 2/3: λ1 = 100·0.04^(1/3), λ2 = 20·0.4^0.2, Γ = 2·10·1.
    assert g.lambda1 == pytest.approx(100 * 0.04 ** (1 / 3), rel=REL)
    assert g.lambda2 == pytest.approx(20 * 0.4**0.2, rel=REL)
    assert g.Gamma == pytest.approx((20.0,), rel=REL)
    g = ASMCGains.from_bandwidth(10.0, [1.0], error_scale=0.04, p=0.5)
    assert g.lambda1 == pytest.approx(100 * 0.04**0.5, rel=REL)


def test_the_defaults_are_the_documented_rule():
    """Class docstring: ω_c = 25 rad/s, e* = 1°, M̄ = (4.805, 1.501, 0.1487), Ω̂(0) = γ = 1."""
    g = ASMCGains()
    rule = ASMCGains.from_bandwidth(25.0, (4.805, 1.501, 0.1487))
    # λ's are printed to 4 significant digits (rel 2e-4); M̄_knee = 0.1487 to 4 digits too, a
    # rounding of up to 0.00005/0.1487 = 3.4e-4 in Γ_knee: rel 5e-4.
    assert g.lambda1 == pytest.approx(rule.lambda1, rel=2e-4)
    assert g.lambda2 == pytest.approx(rule.lambda2, rel=2e-4)
    assert g.Gamma == pytest.approx(rule.Gamma, rel=5e-4)
    assert g.omega_hat0 == (1.0, 1.0, 1.0) and g.gamma == (1.0, 1.0, 1.0)
    assert g.rho == (300.0, 300.0, 300.0)
    assert (g.sgn, g.phi, g.q, g.anti_windup) == ("tanh", 0.5, 0.5, False)
    assert g.p_effective == pytest.approx(1 / 3, rel=REL)
    assert g.Lambda_scale == 1.0


def test_anti_windup_on_one_joint_leaves_the_other_joint_integrating():
    ctrl = ASMC(2, gains(anti_windup=True))
    ctrl.reset(DT)
    tau1 = ctrl.step(measurement()).copy()
    # Only joint 0 is off its command (excess (−1, 0)): joint 1 (excess 0) must integrate.
    tau2 = ctrl.step(measurement(tau_prev=tau1 - np.array([-1.0, 0.0]))).copy()
    a = 4.0 * 1.2 ** (1 / 3 - 1)
    b = 9.0 * 1.6 ** (0.5 - 1)
    incr = DT * (a * E + b * ED)
    # The torque returned on the frozen step is the plain law of that step's S and Λ:
    # S_2 = ė + incr (the first step's increment), Λ_2 from Ω̂ after the first update.
    s2 = ED + incr
    np.testing.assert_allclose(ctrl.S, s2, rtol=REL)
    np.testing.assert_allclose(tau2, -(np.array([2.0, 3.0]) * s2 + ctrl.Lambda), rtol=REL)
    ctrl.step(measurement(tau_prev=tau2))
    np.testing.assert_allclose(ctrl.S, ED + incr + np.array([0.0, incr[1]]), rtol=REL)
