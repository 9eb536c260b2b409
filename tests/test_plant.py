"""The plant against physics: a pendulum's closed form, energy conservation, ABA against RNEA."""

import numpy as np
import pinocchio as pin
import pytest
from conftest import write_urdf
from scipy.special import ellipk

from exopin.errors import ConfigError
from exopin.model.plant import Plant
from exopin.model.robot import load_robot

M, L, I_COM = 2.0, 0.5, 0.01  # pendulum: mass [kg], CoM distance [m], inertia about CoM [kg m^2]
PENDULUM = f"""
  <link name="base"/>
  <link name="bob">
    <inertial><origin xyz="0 0 {-L}"/><mass value="{M}"/>
      <inertia ixx="{I_COM}" ixy="0" ixz="0" iyy="{I_COM}" iyz="0" izz="{I_COM}"/></inertial>
  </link>
  <joint name="swing" type="revolute"><parent link="base"/><child link="bob"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.2" upper="3.2" effort="10" velocity="50"/></joint>"""


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    return load_robot(write_urdf(tmp_path_factory.mktemp("p") / "pendulum.urdf", PENDULUM))


def test_pendulum_acceleration_closed_form(pendulum):
    plant = Plant(pendulum.model)
    i_pivot = I_COM + M * L**2
    for theta, tau in ((0.3, 0.0), (1.2, 0.7), (-2.0, -1.5)):
        a = plant.acceleration(np.array([theta]), np.zeros(1), np.array([tau]))
        # I θ̈ = τ − m g l sin θ; rel: one ABA pass, a few ulp (measured ≤ 2.1e-16)
        assert a[0] == pytest.approx((tau - M * 9.81 * L * np.sin(theta)) / i_pivot, rel=1e-12)


def test_pendulum_large_amplitude_period(pendulum):
    theta0 = 1.0
    i_pivot = I_COM + M * L**2
    omega = np.sqrt(M * 9.81 * L / i_pivot)
    period = 4.0 * ellipk(np.sin(theta0 / 2) ** 2) / omega  # exact period, scipy's K(m), m = k²
    plant = Plant(pendulum.model, dt=1e-3)
    plant.reset(np.array([theta0]))
    crossings, prev = [], theta0
    while len(crossings) < 4:
        plant.step(np.zeros(1))
        if prev > 0 >= plant.q[0] or prev < 0 <= plant.q[0]:
            # linear interpolation of the zero crossing within the step
            crossings.append(plant.t - plant.dt * plant.q[0] / (plant.q[0] - prev))
        prev = plant.q[0]
    measured = crossings[3] - crossings[1]  # one full period between every other crossing
    # RK4 phase error ~ (ω dt)⁴ ≈ (4.4e-3)⁴ ≈ 4e-10, the crossing's interpolation is exact to
    # O(dt² θ̈) with θ̈ = 0 there: measured 3.1e-10. rel 1e-8 (was 1e-5; 30× margin) fails a
    # second-order integrator, whose error would be ~(ω dt)² ≈ 2e-5.
    assert measured == pytest.approx(period, rel=1e-8)


def test_energy_conserved_without_torque(leg):
    plant = Plant(leg.model, dt=1e-3)
    plant.reset(np.array([0.2, 0.6, 0.9]), np.array([0.5, -1.0, 2.0]))
    e0 = plant.energy()
    energies = []
    for _ in range(10_000):  # 10 s
        plant.step(np.zeros(3))
        energies.append(plant.energy())
    drift = np.max(np.abs(np.array(energies) - e0)) / abs(e0)
    print(f"relative energy drift over 10 s at 1 ms RK4: {drift:.2e}")
    # measured 5.0e-10 (RK4's truncation, not rounding); 1e-8 (was 1e-6) leaves 20×.
    assert drift < 1e-8
    assert np.ptp(plant.q) > 0  # it actually moved


def test_energy_balance_with_torque(leg):
    """dE/dt = τᵀθ̇: the work of a constant torque equals the change of energy."""
    plant = Plant(leg.model, dt=1e-4, effort_limit=np.inf)
    plant.reset(np.array([0.0, 0.3, 0.5]))
    tau = np.array([1.0, 5.0, -3.0])
    e0, work = plant.energy(), 0.0
    for _ in range(5000):
        v0 = plant.v.copy()
        plant.step(tau)
        work += tau @ (0.5 * (v0 + plant.v)) * plant.dt
    # The trapezoidal work at 0.1 ms is O(dt²): measured |ΔE − W| = 3.3e-9 J of W = 0.24 J
    # (1.4e-8 relative). rel 1e-6, abs 1e-9 (were 1e-4, 1e-6) leave 70×.
    assert plant.energy() - e0 == pytest.approx(work, rel=1e-6, abs=1e-9)


def test_aba_against_rnea(leg):
    plant = Plant(leg.model)
    rng = np.random.default_rng(0)
    data = leg.model.createData()
    for _ in range(20):
        q, v, tau = rng.normal(size=3), rng.normal(size=3), rng.normal(scale=20, size=3)
        a = plant.acceleration(q, v, tau)
        # torques of order 20 N·m: RNEA ∘ ABA agree to ~1e-12 relative (measured 3.2e-14 N·m);
        # 1e-9 leaves room for another BLAS, far below any physics error
        np.testing.assert_allclose(pin.rnea(leg.model, data, q, v, a), tau, atol=1e-9)


def test_saturation_at_effort_limits(leg):
    plant = Plant(leg.model)
    applied = plant.step(np.array([500.0, -500.0, 10.0]))
    np.testing.assert_array_equal(applied, [100.0, -150.0, 10.0])


def test_disturbance_and_interaction_enter_with_their_signs(leg):
    """τ_e adds to τ and τ_d subtracts: equal τ_e and τ_d cancel exactly."""
    a, b = Plant(leg.model), Plant(leg.model)
    a.reset(np.array([0.1, 0.2, 0.3]))
    b.reset(np.array([0.1, 0.2, 0.3]))
    push = np.array([3.0, -2.0, 1.0])
    a.step(np.zeros(3), tau_e=push, tau_d=push)
    b.step(np.zeros(3))
    np.testing.assert_array_equal(a.q, b.q)
    c = Plant(leg.model)
    c.reset(np.array([0.1, 0.2, 0.3]))
    c.step(push)
    d = Plant(leg.model)
    d.reset(np.array([0.1, 0.2, 0.3]))
    d.step(np.zeros(3), tau_e=push)
    # τ + τ_e against τ_e alone: the same sum, measured identical; 1e-14 ≈ 50 ulp of slack
    np.testing.assert_allclose(c.v, d.v, rtol=1e-14)


def test_substeps_converge(leg):
    """RK4 is fourth order: halving the step shrinks the error about 16×."""

    def final(substeps):
        plant = Plant(leg.model, dt=0.02, substeps=substeps)
        plant.reset(np.array([0.3, 0.8, 1.0]), np.array([1.0, 2.0, -2.0]))
        for _ in range(50):
            plant.step(np.zeros(3))
        return plant.q.copy()

    reference = final(64)
    e1 = np.linalg.norm(final(1) - reference)
    e2 = np.linalg.norm(final(2) - reference)
    # ideal 16 (2⁴); measured 20.4 at this coarse 20 ms step; third order gives 8, fifth 32
    assert 8 < e1 / e2 < 32


def test_bad_step(leg):
    with pytest.raises(ConfigError):
        Plant(leg.model, dt=0.0)
    with pytest.raises(ConfigError):
        Plant(leg.model, substeps=0)
