"""The torque demand of a reference: RNEA along θ_d against a closed form and the limits."""

import numpy as np

from exopin.model.feasibility import demand_report, reference_torque
from exopin.reference import GaitTrajectory, load_reference


def test_static_reference_needs_the_gravity_torque(leg):
    """A constant posture needs exactly G(θ): hip flexion 30°, straight knee."""
    percent = np.array([0.0, 50.0, 100.0])
    posture = np.tile([0.0, 30.0, 0.0], (3, 1))
    ref = GaitTrajectory(percent, posture, leg.joint_names, 1.1)
    _, tau = reference_torque(leg, ref, samples=10)
    g = 9.81 * (8.78 * 0.225 + 11.58 * (0.45 + 0.185)) * np.sin(np.radians(30.0))
    # RNEA against the hand sum m g c sin θ (45.8 N·m): measured equal; 1e-9 relative is
    # rounding slack
    np.testing.assert_allclose(tau[:, 1], g, rtol=1e-9)
    # the inclined shank would fall back toward the vertical (flexing the knee): holding it
    # takes an extension torque (default rtol 1e-7; measured equal)
    np.testing.assert_allclose(tau[:, 2], -9.81 * 11.58 * 0.185 * np.sin(np.radians(30.0)))
    np.testing.assert_allclose(tau[:, 0], 0.0, atol=1e-9)  # measured exactly 0


def test_natural_gait_is_feasible_and_a_fast_one_is_not(leg):
    natural = load_reference("natural", leg.joint_names, period=1.1)
    report = demand_report(leg, natural)
    assert report["warnings"] == []
    assert max(report["fraction_of_limit"]) < 1.0  # within every drive's limit
    fast = demand_report(leg, natural.with_period(0.4))  # inertial torques grow as 1/T²
    assert any("hip_flexion" in w for w in fast["warnings"])
    assert fast["peak_torque_nm"][1] > report["peak_torque_nm"][1]
