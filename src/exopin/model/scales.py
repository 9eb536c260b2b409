r"""Per-joint scales of a robot: the units in which exopin's gains and world settings carry over.

exopin's gains were tuned on one robot, the shipped adult 3-DOF leg (``urdf/exo_leg_3dof.urdf``)
walking the natural gait. A robot of another size (a child's exoskeleton, an active 1 kg ankle,
a humanoid's leg) needs gains of *its* size. This module computes, once per robot and reference,
the scales every per-joint quantity is measured in, and nothing else reads the robot for them:

- the **effective inertia** :math:`\bar M_j`: the mean over one gait cycle of
  :math:`1/(\hat M^{-1}(θ))_{jj}`, the inertia joint j feels when every joint is driven, along
  the normative natural gait mapped onto the robot (:func:`scale_gait`: the same for every run
  of the robot, whatever its reference), with its minimum and maximum;
- the **effort limit** :math:`\bar τ_j` [N·m] of its actuator;
- the **gravity** and **torque demand** of that gait (peak :math:`|G_j(θ)|` and peak
  :math:`|\mathrm{RNEA}(θ, \dot θ, \ddot θ)_j|` over the cycle) [N·m];
- its **role** (the clinical quantity it drives, :func:`exopin.model.roles.identify_joints`) and the
  **reference joint** of that role: the same quantity of the shipped adult leg (hip abduction,
  hip flexion, knee flexion computed from that leg and the natural gait, here, at run time), or,
  for roles the shipped leg has not, a stated adult value (:data:`EXTRA_REFERENCE_JOINTS`);
- the **size ratio** :math:`s_j = \bar M_j / \bar M_j^{\mathrm{ref}}` and the **drive ratio**
  :math:`e_j = \bar τ_j / \bar τ_j^{\mathrm{ref}}` against that reference joint. Both are exactly 1
  on the shipped adult leg.

How they are used (the rules, stated once; the modules that apply them cite this one):

- accelerations, bandwidths and angles carry over unchanged: CTC's K_p, K_v, SMC's and ASTSM's
  sliding surfaces, ASTSM's super-twisting gains (acceleration units), the observer's ω0 and h,
  ASMC's λ1, λ2 and φ;
- torques that exist because of the joint's inertia or the patient's limb scale with
  :math:`s_j`: ASMC's Γ_j = Γ̃·4ω_c M̄_j, SMC's switching gain, the patient's cuff stiffness and
  damping, the interaction limits of the safety supervisor;
- torques that exist because of the drive scale with :math:`e_j`: the bounded disturbance
  (friction and ripple of the gearing);
- ASMC's switching term Λ sgn(S) (eq 15) is one torque for all joints in the paper; here it is
  multiplied per joint by :math:`κ_j = \min(1, \bar M_j / \bar M_{\mathrm{knee}}^{\mathrm{ref}})`,
  so that no joint gets more switching gain per unit of inertia than the lightest joint the
  gains were tuned on (the adult knee). On the shipped leg κ = (1, 1, 1): the paper's law.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from exopin.errors import RobotError
from exopin.model.robot import Robot
from exopin.reference import GaitTrajectory

__all__ = [
    "EXTRA_REFERENCE_JOINTS",
    "JointScales",
    "ReferenceJoint",
    "inertia_and_torques",
    "joint_scales",
    "reference_joints",
    "scale_gait",
]

#: Phases of the cycle at which the inertia and the torques are sampled.
_SAMPLES = 100


@dataclass(frozen=True)
class ReferenceJoint:
    """The adult joint of one role that exopin's shipped numbers are given for.

    Attributes:
        inertia: its effective inertia M̄ [kg·m²].
        effort: its actuator's effort limit [N·m].
        source: where the numbers come from.
    """

    inertia: float
    effort: float
    source: str


#: Reference joints of the roles the shipped adult leg does not have (an ankle, a hip rotation).
#: Ankle: an adult foot (1.1 kg, centre of mass 5 cm anterior and 4 cm below the ankle, radius of
#: gyration 0.257 of a 0.26 m foot about the flexion axis: de Leva 1996) with a light orthosis
#: plate: 0.0049 + 1.1·(0.05² + 0.04²) ≈ 0.0094, rounded to 0.010 kg·m²; a 20 N·m ankle drive.
#: Hip rotation: the leg about its long axis, of the order of the hip-abduction joint's share of
#: the thigh and shank's longitudinal inertia (0.04 + 0.017 kg·m² of the shipped leg) plus the
#: cuffs: 0.1 kg·m², with the abduction drive's 100 N·m.
EXTRA_REFERENCE_JOINTS: dict[str, ReferenceJoint] = {
    "ankle_flexion": ReferenceJoint(0.010, 20.0, "adult foot and orthosis (exopin.model.scales)"),
    "ankle_inversion": ReferenceJoint(0.010, 20.0, "adult foot and orthosis (exopin.model.scales)"),
    "hip_rotation": ReferenceJoint(
        0.1, 100.0, "adult leg about its long axis (exopin.model.scales)"
    ),
}

#: The role whose reference inertia bounds ASMC's switching gain per unit inertia (see the module
#: docstring): the lightest joint the shipped gains were tuned on.
SWITCHING_REFERENCE = "knee_flexion"


@dataclass(frozen=True)
class JointScales:
    """The scales of every active joint of one robot along one reference (module docstring).

    Attributes:
        joint_names: the active joints, in the robot's order.
        columns: the clinical quantity of each joint (``"hip_flexion"``...; None if unknown).
        inertia: effective inertia M̄_j, the cycle mean [kg·m²], shape (n,).
        inertia_min, inertia_max: its extremes over the cycle [kg·m²].
        effort: effort limits [N·m].
        gravity_peak: peak |G_j(θ_d)| over the cycle [N·m].
        demand_peak: peak |RNEA(θ_d, θ̇_d, θ̈_d)_j| over the cycle [N·m].
        reference_inertia, reference_effort: of each joint's reference joint.
        size_ratio: s_j = M̄_j / M̄_j^ref.
        drive_ratio: e_j = τ̄_j / τ̄_j^ref.
        switching_scale: κ_j = min(1, M̄_j / M̄_knee^ref), ASMC's per-joint factor of Λ.
    """

    joint_names: tuple[str, ...]
    columns: tuple[str | None, ...]
    inertia: np.ndarray
    inertia_min: np.ndarray
    inertia_max: np.ndarray
    effort: np.ndarray
    gravity_peak: np.ndarray
    demand_peak: np.ndarray
    reference_inertia: np.ndarray
    reference_effort: np.ndarray

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    @property
    def size_ratio(self) -> np.ndarray:
        """s_j = M̄_j / M̄_j^ref (1 on the shipped adult leg)."""
        return self.inertia / self.reference_inertia

    @property
    def drive_ratio(self) -> np.ndarray:
        """e_j = τ̄_j / τ̄_j^ref (1 on the shipped adult leg)."""
        return self.effort / self.reference_effort

    @property
    def switching_scale(self) -> np.ndarray:
        """κ_j = min(1, M̄_j / M̄^ref of the adult knee) (see the module docstring)."""
        knee = reference_joints()[SWITCHING_REFERENCE].inertia
        return np.minimum(1.0, self.inertia / knee)

    def lines(self) -> list[str]:
        """One line per joint: the scales and the reference joint they are measured against."""
        out = []
        for j, name in enumerate(self.joint_names):
            out.append(
                f"{name}: M̄ = {self.inertia[j]:.4g} kg·m² "
                f"[{self.inertia_min[j]:.3g}, {self.inertia_max[j]:.3g}], "
                f"effort {self.effort[j]:.4g} N·m, demand {self.demand_peak[j]:.3g} N·m, "
                f"size ×{self.size_ratio[j]:.3g} and drive ×{self.drive_ratio[j]:.3g} of the "
                f"reference {self.columns[j] or 'joint (role unknown: the adult knee)'}"
            )
        return out


def _cycle_samples(reference: GaitTrajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(_SAMPLES) / _SAMPLES * reference.period
    return reference.evaluate(t)


def inertia_and_torques(robot: Robot, reference: GaitTrajectory):
    """Effective inertia, gravity and torque demand of the nominal model along ``reference``.

    Returns:
        1/(M̂⁻¹)_jj [kg·m²] at 100 phases of one cycle, shape (100, n), and the peak |G_j| and
        peak |RNEA_j| [N·m] over them, shape (n,) each.
    """
    model = robot.model
    data = model.createData()
    q, qd, qdd = _cycle_samples(reference)
    inv_diag = np.empty_like(q)
    gravity = np.empty_like(q)
    demand = np.empty_like(q)
    for k in range(len(q)):
        pin.computeMinverse(model, data, q[k])
        minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
        inv_diag[k] = np.diag(minv)
        gravity[k] = pin.computeGeneralizedGravity(model, data, q[k])
        demand[k] = pin.rnea(model, data, q[k], qd[k], qdd[k])
    if not np.all(np.isfinite(inv_diag)) or np.any(inv_diag <= 0.0):
        raise RobotError(
            f"robot {robot.name!r}: its joint-space inertia is singular along the reference; "
            "check the URDF's link inertias"
        )
    return 1.0 / inv_diag, np.abs(gravity).max(axis=0), np.abs(demand).max(axis=0)


@functools.lru_cache(maxsize=1)
def reference_joints() -> dict[str, ReferenceJoint]:
    """The reference joint of every role: the shipped adult leg's, and :data:`EXTRA_...`.

    The shipped leg's are computed here from ``urdf/exo_leg_3dof.urdf`` along the natural gait
    (Schwartz et al. 2008, free speed, T = 1.1 s), exactly as :func:`joint_scales` computes any
    robot's, so that the shipped leg's ratios are 1 exactly.
    """
    from exopin.model.robot import default_urdf, load_robot

    robot = load_robot(default_urdf())
    inertia = inertia_and_torques(robot, scale_gait(robot))[0].mean(axis=0)  # as joint_scales
    out = {
        name: ReferenceJoint(
            float(inertia[j]),
            float(robot.effort_limits[j]),
            f"the shipped adult leg ({default_urdf().name}), natural gait",
        )
        for j, name in enumerate(robot.joint_names)
    }
    out.update(EXTRA_REFERENCE_JOINTS)
    return out


def scale_gait(robot: Robot, columns: Sequence[str | None] | None = None) -> GaitTrajectory | None:
    """The gait the scales are measured along: the normative natural gait on ``robot``'s joints.

    Scales are properties of the robot, not of the run: they are measured along one gait for
    every run (Schwartz et al. 2008, free speed, T = 1.1 s, mapped onto the joints by their roles),
    so the same robot gets the same gains on any reference, and the shipped leg's ratios are 1 on
    every gait. None when the natural gait cannot be mapped onto the joints (a joint of unknown
    role with no column of its own).
    """
    from exopin.errors import TrajectoryError
    from exopin.model.roles import identify_joints
    from exopin.reference import load_reference

    roles = identify_joints(robot)
    try:
        return load_reference("natural", robot.joint_names, period=1.1, roles=roles)
    except TrajectoryError:
        return None


def joint_scales(
    robot: Robot,
    fallback: GaitTrajectory | Callable[[], GaitTrajectory] | None = None,
    columns: Sequence[str | None] | None = None,
) -> JointScales:
    """The scales of ``robot``'s active joints (module docstring), along :func:`scale_gait`.

    Args:
        robot: the nominal robot.
        fallback: the gait to measure along when the natural gait cannot be mapped onto the
            robot (the run's own reference θ_d, say), or a function returning it; None: such a
            robot is an error.
        columns: the clinical quantity of each joint; None identifies them
            (:func:`exopin.model.roles.identify_joints`). A joint of unknown role is measured
            against the adult knee (the lightest reference, so its gains are the most cautious).

    Returns:
        The :class:`JointScales`.
    """
    if columns is None:
        from exopin.model.roles import identify_joints

        columns = [r.column for r in identify_joints(robot)]
    columns = tuple(columns)
    if len(columns) != robot.n:
        raise RobotError(f"{len(columns)} joint roles given for {robot.n} joints")
    gait = scale_gait(robot)
    if gait is None:
        if fallback is None:
            raise RobotError(
                f"robot {robot.name!r}: the natural gait cannot be mapped onto its joints, so "
                "their scales need a reference of the run; give one"
            )
        gait = fallback() if callable(fallback) else fallback
    inertia, gravity, demand = inertia_and_torques(robot, gait)
    refs = reference_joints()
    chosen = [refs.get(c) or refs[SWITCHING_REFERENCE] for c in columns]
    return JointScales(
        joint_names=robot.joint_names,
        columns=columns,
        inertia=inertia.mean(axis=0),
        inertia_min=inertia.min(axis=0),
        inertia_max=inertia.max(axis=0),
        effort=np.asarray(robot.effort_limits, dtype=float).copy(),
        gravity_peak=gravity,
        demand_peak=demand,
        reference_inertia=np.array([r.inertia for r in chosen]),
        reference_effort=np.array([r.effort for r in chosen]),
    )
