"""Can the actuators follow the reference at all? The torque a gait demands of the nominal model.

Before any controller runs, the inverse dynamics of the nominal model along θ_d (RNEA with no
patient and no disturbance) give the torque that perfect tracking needs. Where it exceeds the
URDF's effort limits, every controller must saturate there, whatever its gains: a property of
the reference (its speed, or a kink in the data), not of the controller.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from exopin.model.robot import Robot
from exopin.reference import GaitTrajectory


def reference_torque(robot: Robot, reference: GaitTrajectory, samples: int = 1000):
    """τ = RNEA(θ_d, θ̇_d, θ̈_d) of the nominal model over one cycle.

    Returns:
        (phase, tau): phases in [0, 1), shape (samples,), and torques [N·m], (samples, n).
    """
    phase = np.arange(samples) / samples
    q, qd, qdd = reference.evaluate(phase * reference.period)
    data = robot.model.createData()
    tau = np.array([pin.rnea(robot.model, data, q[i], qd[i], qdd[i]) for i in range(samples)])
    return phase, tau


def demand_report(robot: Robot, reference: GaitTrajectory) -> dict:
    """Peak torque demand per joint, its phase, and the warnings where it exceeds the limits."""
    phase, tau = reference_torque(robot, reference)
    peak = np.abs(tau).max(axis=0)
    where = phase[np.abs(tau).argmax(axis=0)]
    limit = robot.effort_limits
    warnings = [
        f"the reference needs {peak[j]:.0f} N·m at {name} ({100 * where[j]:.0f} % of the cycle) "
        f"but the actuator gives {limit[j]:.0f} N·m: every controller will saturate there"
        for j, name in enumerate(robot.joint_names)
        if peak[j] > limit[j]
    ]
    return {
        "peak_torque_nm": peak.tolist(),
        "peak_phase": where.tolist(),
        "fraction_of_limit": (peak / limit).tolist(),
        "warnings": warnings,
    }
