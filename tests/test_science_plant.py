"""The plant's integrator against independent references: an adaptive ODE solver, its own
convergence order, and its two RK4 code paths (with and without state-dependent torques).

Tolerances: each is the measured error times a margin, stated where it is used.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.integrate

from exopin.model.plant import Plant

Q0 = np.array([0.2, -0.5, 0.8])
V0 = np.array([0.5, -1.0, 2.0])
TAU = np.array([5.0, -20.0, 3.0])


def _reference(model, q0, v0, force, horizon, extra=None):
    """θ, θ̇ at ``horizon`` by scipy's DOP853 at rtol 1e-12 (a second algorithm)."""
    data = model.createData()
    n = model.nv

    def rhs(_t, y):
        q, v = y[:n], y[n:]
        f = force if extra is None else force + extra(q, v)
        return np.concatenate([v, pin.aba(model, data, q, v, f)])

    sol = scipy.integrate.solve_ivp(
        rhs, (0.0, horizon), np.concatenate([q0, v0]), method="DOP853", rtol=1e-12, atol=1e-12
    )
    return sol.y[:n, -1], sol.y[n:, -1]


def _simulate(plant, steps, tau=TAU, tau_e=None, tau_d=None):
    plant.reset(Q0, V0)
    for _ in range(steps):
        plant.step(tau, tau_e, tau_d)
    return plant.q.copy(), plant.v.copy()


def test_rk4_matches_an_adaptive_solver_and_is_fourth_order(leg):
    model = leg.model
    horizon = 0.2
    q_ref, v_ref = _reference(model, Q0, V0, TAU, horizon)
    errors = []
    for dt in (4e-3, 2e-3):
        q, v = _simulate(Plant(model, dt=dt, effort_limit=np.inf), int(round(horizon / dt)))
        errors.append(np.max(np.abs(np.concatenate([q - q_ref, v - v_ref]))))
    # Measured ~1e-8 at 2 ms; halving dt divides a 4th-order global error by 16 (here 13–19).
    assert errors[1] < 1e-6
    assert 12.0 < errors[0] / errors[1] < 20.0


def test_substeps_are_the_same_as_a_finer_step(leg):
    model = leg.model
    coarse = Plant(model, dt=4e-3, substeps=2, effort_limit=np.inf)
    fine = Plant(model, dt=2e-3, effort_limit=np.inf)
    q_c, v_c = _simulate(coarse, 25)
    q_f, v_f = _simulate(fine, 50)
    np.testing.assert_allclose(q_c, q_f, rtol=0, atol=1e-12)  # same arithmetic, rounding only
    np.testing.assert_allclose(v_c, v_f, rtol=0, atol=1e-12)
    assert coarse.t == pytest.approx(0.1, rel=1e-12)


def test_both_rk4_paths_agree(leg):
    """A negligible friction (1e-300) selects the state-dependent path; it must be the same RK4."""
    model = leg.model
    plain = Plant(model, dt=2e-3, effort_limit=np.inf)
    other = Plant(model, dt=2e-3, effort_limit=np.inf, friction=(1e-300, 0.0, 0.01))
    q_p, v_p = _simulate(plain, 50)
    q_o, v_o = _simulate(other, 50)
    # Two algebraically equal forms of RK4: differences are rounding, measured ~1e-15.
    np.testing.assert_allclose(q_o, q_p, rtol=0, atol=1e-11)
    np.testing.assert_allclose(v_o, v_p, rtol=0, atol=1e-11)


def test_friction_path_matches_an_adaptive_solver(leg):
    model = leg.model
    b, c, eps = np.array([2.0, 3.0, 1.0]), np.array([1.0, 4.0, 0.5]), 0.5

    def friction(_q, v):
        return -b * v - c * np.tanh(v / eps)

    q_ref, v_ref = _reference(model, Q0, V0, TAU, 0.1, friction)
    plant = Plant(model, dt=1e-3, effort_limit=np.inf, friction=(b, c, eps))
    q, v = _simulate(plant, 100)
    # RK4 at 1 ms over 0.1 s: measured ~1e-10; 1e-7 is 1000× that.
    np.testing.assert_allclose(q, q_ref, rtol=0, atol=1e-7)
    np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-7)


def test_passive_spring_matches_an_adaptive_solver(leg):
    model = leg.model
    k, rest, damp = 40.0, 0.3, 0.7
    plant = Plant(
        model,
        dt=1e-3,
        effort_limit=np.inf,
        actuated=np.array([0, 1]),
        passive=(np.array([2]), np.array([k]), np.array([rest]), np.array([damp])),
    )
    plant.reset(Q0, V0)
    for _ in range(100):
        plant.step(TAU[:2], np.array([1.0, -1.0]), np.array([0.5, 0.5]))

    def spring(q, v):
        return np.array([0.0, 0.0, -k * (q[2] - rest) - damp * v[2]])

    force = np.array([TAU[0] + 1.0 - 0.5, TAU[1] - 1.0 - 0.5, 0.0])
    q_ref, v_ref = _reference(model, Q0, V0, force, 0.1, spring)
    np.testing.assert_allclose(plant.q, q_ref, rtol=0, atol=1e-7)  # as above
    np.testing.assert_allclose(plant.v, v_ref, rtol=0, atol=1e-7)
    q_act, v_act = plant.active_state()
    np.testing.assert_array_equal(q_act, plant.q[:2])
    np.testing.assert_array_equal(v_act, plant.v[:2])
    # Spring energy ½k(θ − rest)² by hand.
    assert plant.spring_energy() == pytest.approx(0.5 * k * (plant.q[2] - rest) ** 2, rel=1e-12)


def test_saturation_clips_at_each_joints_limit(leg):
    plant = Plant(leg.model, effort_limit=np.array([10.0, 20.0, 30.0]))
    plant.reset(Q0, V0)
    applied = plant.step(np.array([15.0, -25.0, 5.0]))
    np.testing.assert_array_equal(applied, [10.0, -20.0, 5.0])
    np.testing.assert_array_equal(plant.saturate(np.array([-15.0, 25.0, -30.0])), [-10, 20, -30])
    # The saturated torque is what drives the plant: same state as commanding the clipped value.
    other = Plant(leg.model, effort_limit=np.array([10.0, 20.0, 30.0]))
    other.reset(Q0, V0)
    other.step(np.array([10.0, -20.0, 5.0]))
    np.testing.assert_array_equal(plant.v, other.v)


def test_default_limits_are_the_urdf_efforts(leg):
    plant = Plant(leg.model)
    np.testing.assert_array_equal(plant.effort_limit, leg.model.effortLimit)


def test_energy_of_a_state_by_hand_at_rest(leg):
    plant = Plant(leg.model)
    q = np.array([0.1, 0.2, 0.3])
    plant.reset(q)
    np.testing.assert_array_equal(plant.v, 0.0)
    data = leg.model.createData()
    potential = pin.computePotentialEnergy(leg.model, data, q)
    assert plant.energy() == pytest.approx(potential, rel=1e-12)  # no kinetic energy at rest
    plant.reset(q, V0, t0=2.0)
    assert plant.t == 2.0
    mass = pin.crba(leg.model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    kinetic = 0.5 * V0 @ mass @ V0
    assert plant.energy() == pytest.approx(kinetic + potential, rel=1e-12)


def test_spring_and_friction_together_match_an_adaptive_solver(leg):
    model = leg.model
    k, rest, damp = 40.0, 0.3, 0.7
    b, c, eps = np.array([2.0, 3.0]), np.array([1.0, 4.0]), 0.5
    plant = Plant(
        model,
        dt=1e-3,
        effort_limit=np.inf,
        actuated=np.array([0, 1]),
        passive=(np.array([2]), np.array([k]), np.array([rest]), np.array([damp])),
        friction=(b, c, eps),
    )
    plant.reset(Q0, V0)
    for _ in range(100):
        plant.step(TAU[:2])

    def extra(q, v):
        out = np.zeros(3)
        out[:2] = -b * v[:2] - c * np.tanh(v[:2] / eps)  # friction on the actuated joints only
        out[2] = -k * (q[2] - rest) - damp * v[2]
        return out

    q_ref, v_ref = _reference(model, Q0, V0, np.array([TAU[0], TAU[1], 0.0]), 0.1, extra)
    np.testing.assert_allclose(plant.q, q_ref, rtol=0, atol=1e-7)  # RK4 at 1 ms: ~1e-10
    np.testing.assert_allclose(plant.v, v_ref, rtol=0, atol=1e-7)


def test_default_step_is_one_millisecond(leg):
    plant = Plant(leg.model)
    assert plant.dt == 1e-3 and plant.substeps == 1
    plant.reset(Q0, V0)
    plant.step(np.zeros(3))
    assert plant.t == 1e-3
