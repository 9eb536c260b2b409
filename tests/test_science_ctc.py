"""CTC against a second algorithm: M(θ) from CRBA and C θ̇ + G from nonLinearEffects.

CTC computes τ = M̂(θ̈_r − K_v ė − K_p e) + Ĉθ̇ + Ĝ with one RNEA call; here the same law is
assembled from the mass matrix (``pin.crba``) and the bias forces (``pin.nonLinearEffects``),
and the exact-model closed form is checked with the forward dynamics (``pin.aba``): the joint
acceleration CTC produces is θ̈_r − K_v ė − K_p e. Tolerance: RNEA, CRBA and ABA agree to
~1e-12 relative in double precision on this 3-link leg; 1e-9 leaves a margin of 1000.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from exopin.control.base import Measurement
from exopin.control.ctc import CTC, CTCGains
from exopin.errors import ConfigError

RTOL = 1e-9  # see the module docstring


def _measurement(n: int, rng: np.random.Generator) -> Measurement:
    m = Measurement(n)
    m.q_ref[:] = rng.uniform(-0.5, 0.5, n)
    m.qd_ref[:] = rng.uniform(-1.0, 1.0, n)
    m.qdd_ref[:] = rng.uniform(-3.0, 3.0, n)
    m.q[:] = m.q_ref + rng.uniform(-0.2, 0.2, n)
    m.qd[:] = m.qd_ref + rng.uniform(-0.5, 0.5, n)
    return m


def _by_crba(model, m, kp, kv):
    data = model.createData()
    mass = pin.crba(model, data, m.q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    bias = pin.nonLinearEffects(model, data, m.q, m.qd)
    a = m.qdd_ref - kv * (m.qd - m.qd_ref) - kp * (m.q - m.q_ref)
    return mass @ a + bias


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ctc_equals_mass_matrix_times_command_plus_bias(leg, seed):
    model = leg.model
    rng = np.random.default_rng(seed)
    kp, kv = np.array([100.0, 200.0, 300.0]), np.array([7.0, 11.0, 13.0])
    ctrl = CTC(model, CTCGains(Kp=kp, Kv=kv))
    ctrl.reset(1e-3)
    m = _measurement(model.nv, rng)
    np.testing.assert_allclose(ctrl.step(m), _by_crba(model, m, kp, kv), rtol=RTOL, atol=1e-9)


def test_ctc_on_the_exact_model_imposes_the_linear_error_dynamics(leg):
    model = leg.model
    ctrl = CTC(model, CTCGains(Kp=400.0, Kv=40.0))
    ctrl.reset(1e-3)
    m = _measurement(model.nv, np.random.default_rng(3))
    tau = ctrl.step(m)
    qdd = pin.aba(model, model.createData(), m.q, m.qd, tau)
    e, ed = m.q - m.q_ref, m.qd - m.qd_ref
    # ë = θ̈ − θ̈_r = −K_v ė − K_p e.
    np.testing.assert_allclose(qdd - m.qdd_ref, -40.0 * ed - 400.0 * e, rtol=1e-8, atol=1e-8)


def test_ctc_gains_rule():
    assert CTCGains.from_bandwidth(10.0) == CTCGains(Kp=100.0, Kv=20.0)
    default = CTCGains()
    # ω_c = 25 rad/s: K_p = 625, K_v = 50.
    assert (default.Kp, default.Kv) == (625.0, 50.0)


def test_ctc_refuses_a_non_model_and_a_bad_period(leg):
    with pytest.raises(ConfigError, match="pinocchio.Model"):
        CTC("not a model")
    with pytest.raises(ConfigError, match="control period"):
        CTC(leg.model).reset(0.0)
