"""What a robot is and what a gait asks of it, joint by joint, and the configuration to run it.

:func:`inspect_robot` gives, for each active joint: its axis in the base (pelvis) frame at the
neutral pose, role, plane, side and clinical sign and how they were found
(:func:`exopin.model.roles.identify_joints`); its scales (:mod:`exopin.model.scales`): effective
inertia 1/(M⁻¹)_jj [kg·m²] of the nominal model over the reference's poses (min, mean, max), the
peak gravity torque g_j(θ_d) and the peak reference torque demand τ_j = RNEA(θ_d, θ̇_d, θ̈_d) [N·m]
against the effort limit, its size and drive ratios (measured along the natural gait, as the
gains are); the gains the configuration gives it; and :func:`proposed_config` writes the
``[robot]``, ``[trajectory.mapping]`` and ``[impedance]`` tables that ``scripts/simulate.py
--config`` accepts unchanged (``scripts/inspect_robot.py`` prints and writes them).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from exopin.impedance.targets import DEFAULT_SCHEDULES, PROFILE_NAMES
from exopin.model.robot import Robot
from exopin.model.roles import JointRole, identify_joints, toml_key
from exopin.model.scales import inertia_and_torques, joint_scales
from exopin.reference import GaitTrajectory, JointMap, reference_table, resolve_mapping


@dataclass(frozen=True)
class JointReport:
    """One active joint: what it is and what the gait asks of it.

    Attributes:
        role: what the joint is (:class:`exopin.model.roles.JointRole`).
        mapping: the column and sign it reads from the reference.
        schedule: its default impedance schedule (a key of ``DEFAULT_SCHEDULES``).
        inertia: effective inertia 1/(M⁻¹)_jj over the gait (min, mean, max) [kg·m²].
        gravity_peak: max_φ |g_j(θ_d(φ))| [N·m].
        demand_peak: max_φ |τ_j| of the reference, τ = RNEA(θ_d, θ̇_d, θ̈_d) [N·m].
        effort_limit: the actuator limit [N·m].
        size_ratio, drive_ratio: s_j and e_j against the reference joint
        (:mod:`exopin.model.scales`,
            along the natural gait).
        gains: the gains the configuration's multipliers give this joint, one line.
    """

    role: JointRole
    mapping: JointMap
    schedule: str
    inertia: tuple[float, float, float]
    gravity_peak: float
    demand_peak: float
    effort_limit: float
    size_ratio: float = 1.0
    drive_ratio: float = 1.0
    gains: str = ""

    @property
    def demand_fraction(self) -> float:
        """Peak demand over the effort limit."""
        return self.demand_peak / self.effort_limit


def inspect_robot(
    robot: Robot, config: Mapping[str, Any], reference: GaitTrajectory | None = None
) -> tuple[JointReport, ...]:
    """Inspect every active joint of a robot against a configuration's gait.

    Args:
        robot: the robot.
        config: the loaded configuration (its scenario trajectory and period, and
            ``[trajectory.mapping]``).
        reference: the gait reference (default: :func:`exopin.scenario.build_reference`).

    Raises:
        TrajectoryError: a joint the reference cannot map (the message shows the TOML fix).
    """
    from exopin.scenario.nominal import build_reference

    roles = identify_joints(robot)
    maps = resolve_mapping(
        reference_table(config["scenario"]["trajectory"]),
        robot.joint_names,
        config.get("trajectory", {}).get("mapping") or None,
        roles=roles,
    )
    reference = build_reference(config, robot) if reference is None else reference
    scales = joint_scales(robot, reference, [r.column for r in roles])
    inertia, gravity, demand = inertia_and_torques(robot, reference)  # of this gait
    gains = _joint_gains(config, robot, scales)
    return tuple(
        JointReport(
            role=r,
            mapping=maps[j],
            schedule=r.schedule,
            inertia=(
                float(inertia[:, j].min()),
                float(inertia[:, j].mean()),
                float(inertia[:, j].max()),
            ),
            gravity_peak=float(gravity[j]),
            demand_peak=float(demand[j]),
            effort_limit=float(robot.effort_limits[j]),
            size_ratio=float(scales.size_ratio[j]),
            drive_ratio=float(scales.drive_ratio[j]),
            gains=gains[j],
        )  # fmt: skip
        for j, r in enumerate(roles)
    )


def _joint_gains(config: Mapping[str, Any], robot: Robot, scales) -> list[str]:
    """Per joint, the physical gains the configuration's multipliers give it (one line each)."""
    from exopin.scenario.gains import gains_for

    asmc, smc, astsm = (gains_for(n, config, robot, scales) for n in ("asmc", "smc", "astsm"))
    kappa = np.broadcast_to(np.asarray(asmc.Lambda_scale, dtype=float), (robot.n,))
    return [
        f"ASMC Γ = {asmc.Gamma[j]:.4g} N·m·s/rad, Λ factor κ = {kappa[j]:.3g}; "
        f"SMC K = {np.broadcast_to(smc.K, (robot.n,))[j]:.3g} N·m; "
        f"ASTSM α(0) = {np.broadcast_to(astsm.alpha0, (robot.n,))[j]:.3g}"
        for j in range(robot.n)
    ]


def format_report(robot: Robot, reports: Sequence[JointReport], trajectory: str) -> str:
    """The human-readable report of :func:`inspect_robot`."""
    lines = [robot.summary(), f"gait: {trajectory}"]
    for rep in reports:
        r, m = rep.role, rep.mapping
        ax = ", ".join(f"{a:+.3f}" for a in r.axis_in_base)
        lo, mean, hi = rep.inertia
        lines += [
            f"{r.name}:",
            f"  axis in the base frame at neutral ({ax}); {r.role} {r.motion} ({r.plane}), "
            f"{r.side} leg, sign {r.sign:+d} (role and plane by {r.how}; sign by geometry)",
            f"  how: {r.reason}",
            f"  reference: column {m.column}, sign {m.sign:+.0f}"
            + (f", offset {m.offset_deg:g} deg" if m.offset_deg else "")
            + f"; default impedance schedule {rep.schedule!r}",
            f"  effective inertia 1/(M^-1)_jj over the gait: min {lo:.3f}, mean {mean:.3f}, "
            f"max {hi:.3f} kg m^2; size ×{rep.size_ratio:.3g}, drive ×{rep.drive_ratio:.3g} of "
            f"the reference {r.column or 'knee'} (exopin.model.scales)",
            f"  gains (the configuration's multipliers of each rule): {rep.gains}",
            f"  gravity torque peak {rep.gravity_peak:.1f} N m; reference torque demand peak "
            f"{rep.demand_peak:.1f} N m of the {rep.effort_limit:.0f} N m limit "
            f"({100 * rep.demand_fraction:.0f} %)"
            + ("  WARNING: above the limit" if rep.demand_fraction > 1.0 else ""),
        ]
    return "\n".join(lines)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(float(value)) if isinstance(value, float) else str(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, Sequence):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return (
            "{ "
            + ", ".join(f"{toml_key(str(k))} = {_toml_value(v)}" for k, v in value.items())
            + " }"
        )
    raise TypeError(f"no TOML for {value!r}")


def proposed_config(
    robot: Robot,
    config: Mapping[str, Any],
    reports: Sequence[JointReport],
    urdf: str,
) -> str:
    """The TOML to run this robot, which ``scripts/simulate.py --config`` accepts unchanged.

    Tables: ``[scenario]`` (the trajectory), ``[robot]``, ``[trajectory.mapping]`` and
    ``[impedance]`` (comments naming each joint's default schedule: the table has no key for it).

    Args:
        robot: the robot.
        config: the configuration inspected (its ``[robot]`` table is carried over).
        reports: :func:`inspect_robot` of it.
        urdf: what ``robot.urdf`` is to say (an absolute path or an example-robot-data name).
    """
    section = dict(config.get("robot", {}))
    section["urdf"] = urdf
    section["joints"] = list(robot.joint_names)
    lines = [
        f"# exopin configuration proposed by exopin inspect for {robot.source}",
        "",
        "[scenario]",
        f"trajectory = {_toml_value(config['scenario']['trajectory'])}   # the mapping below "
        "is for this gait's columns",
        "",
        "[robot]",
    ]
    for key in ("urdf", "joints"):
        lines.append(f"{key} = {_toml_value(section[key])}")
    for key in ("lock_at_deg", "passive", "effort_limit"):
        if section.get(key):
            lines.append(f"{key} = {_toml_value(section[key])}")
    lines += ["", "[trajectory.mapping]", "# θ_joint = sign · column + offset_deg; sign from the "
              "joint's geometry (exopin inspect)"]  # fmt: skip
    for rep in reports:
        m = rep.mapping
        entry = {"column": m.column, "sign": int(m.sign)}
        if m.offset_deg:
            entry["offset_deg"] = m.offset_deg
        lines.append(f"{toml_key(rep.role.name)} = {_toml_value(entry)}   # {rep.role.role} "
                     f"{rep.role.motion}, {rep.role.side}")  # fmt: skip
    lines += ["", "[impedance]", "# the default schedule of each joint, chosen from its role "
              "(exopin.impedance.targets.DEFAULT_SCHEDULES):"]  # fmt: skip
    k_index = 1 + PROFILE_NAMES.index("K_d")
    for rep in reports:
        k = DEFAULT_SCHEDULES[rep.schedule][k_index]
        lines.append(
            f"# {rep.role.name}: {rep.schedule!r}, K_d {k[0]:g} (stance) -> {min(k):g} (swing) "
            "N m/rad; override with [impedance.joints." + toml_key(rep.role.name) + "]"
        )
    return "\n".join(lines) + "\n"
