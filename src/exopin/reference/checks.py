"""Plausibility checks of a gait reference: wrong units, a partial cycle, a range-of-motion miss.

A reference can be well-formed (finite, increasing phases) and still not be what the user meant.
These checks catch the usual mistakes, each with the number that triggered it:

- **percent written as a fraction** (error): a ``percent`` column whose rows all lie within
  0..:data:`FRACTION_MAX` is a fraction of the cycle written where percent (0-100) is expected;
  read as percent it would be a gait squeezed into 1 % of the cycle.
- **partial cycle** (error): the rows of a ``percent`` table leave a gap of more than
  100 − :data:`MIN_COVERAGE_PERCENT` % between the last row and the first row of the next
  cycle, wider than twice the largest step between rows: the table covers part of a cycle (the
  periodic spline would invent the rest). A ``time`` column is one whole cycle by definition.
- **radians in a degrees file** (warning): a hip or knee flexion joint whose values span less
  than :data:`RADIAN_LIKE_DEG` "degrees" with every value below it in magnitude: walking flexes
  the hip by about 40° and the knee by about 60°, which in radians are 0.7 and 1.05. A warning,
  not an error: a deliberately small motion (a posture, a test) cannot be told apart.
- **outside the range of motion** (:func:`check_range_of_motion`): θ_d past the joint's limits
  (the URDF's ∩ ``[limits] rom_*_deg``) by more than the motion-limit band is a warning when the
  excess is at most :data:`GROSS_EXCESS_DEG`: the motion limits soft-clip the reference into the
  range anyway (a clinician's narrower range of motion is a legitimate use), but the controllers
  then track a clipped gait and the errors against θ_d include the gap. Beyond that excess it is
  an error: the clip flattens the gait at the limit for much of the cycle, so what runs is no
  longer the gait asked for, and no measured gait misses a joint's range by that much; it is a
  units, sign, offset or mapping mistake.

The shipped references pass every check on every robot of the family (tests/data/family).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from exopin.errors import TrajectoryError
from exopin.reference.table import GaitTable

if TYPE_CHECKING:  # pragma: no cover
    from exopin.model.roles import JointRole
    from exopin.reference.trajectory import GaitTrajectory

#: A percent column whose every row is at most this looks like a fraction of the cycle.
FRACTION_MAX = 1.0
#: A percent table must cover at least this much of the cycle [%].
MIN_COVERAGE_PERCENT = 90.0
#: A hip/knee flexion span and peak below this many "degrees" look like radians (π ≈ 3.14).
RADIAN_LIKE_DEG = 3.2
#: Past the range of motion by more than this [deg] is refused, not clipped with a warning.
GROSS_EXCESS_DEG = 30.0
#: Phases at which θ_d is checked against the range of motion, over one cycle.
ROM_SAMPLES = 2001


class ReferenceWarning(UserWarning):
    """A reference that runs but is probably not what was meant (one ``warning:`` line)."""


def check_table(table: GaitTable) -> None:
    """Refuse a percent table written as a fraction or covering part of a cycle.

    Raises:
        TrajectoryError: with the phases that triggered it and what to do.
    """
    if table.duration is not None:  # a time column: one whole cycle by the cycle rule
        return
    percent = np.asarray(table.percent, dtype=float)
    first, last = float(percent[0]), float(percent[-1])
    if last <= FRACTION_MAX:
        raise TrajectoryError(
            f"{table.source}: the percent column runs from {first:g} to {last:g}: that looks "
            "like a fraction of the cycle (0..1), not percent (0..100); multiply it by 100, or "
            "name the column 'time' (a time column is one whole cycle)"
        )
    wrap = 100.0 - (last - first)  # from the last row to the first row of the next cycle
    step = float(np.max(np.diff(percent)))
    if wrap > 100.0 - MIN_COVERAGE_PERCENT and wrap > 2.0 * step:
        raise TrajectoryError(
            f"{table.source}: the rows cover {first:g}..{last:g} % of the gait cycle, "
            f"{last - first:g} % of it (at least {MIN_COVERAGE_PERCENT:g} % is needed): a "
            f"partial cycle, with no samples over the {wrap:g} % from {last:g} % to "
            f"{first + 100:g} %; give one whole cycle (0..100 %), or a 'time' column spanning "
            "exactly one cycle"
        )


def _flexion_joint(name: str, role: JointRole | None) -> str | None:
    """``"hip"``/``"knee"`` for a hip or knee flexion joint, else None."""
    if role is not None:
        if role.role in ("hip", "knee") and role.motion == "flexion":
            return role.role
        return None
    low = name.lower()
    if "knee" in low:
        return "knee"
    if "hip" in low and "flex" in low:
        return "hip"
    return None


def check_units(
    degrees: np.ndarray,
    joint_names: Sequence[str],
    source: str,
    roles: Sequence[JointRole] | None = None,
) -> list[str]:
    """Warn about hip/knee flexion samples that look like radians; return the warnings.

    Args:
        degrees: the samples mapped onto the robot's joints [deg], shape (m, n).
        joint_names: the joints.
        source: the reference, for messages.
        roles: the joints' roles, or None (the joints are then told by name).
    """
    out = []
    degrees = np.asarray(degrees, dtype=float)
    for j, name in enumerate(joint_names):
        kind = _flexion_joint(name, None if roles is None else roles[j])
        if kind is None:
            continue
        column = degrees[:, j]
        span = float(column.max() - column.min())
        peak = float(np.abs(column).max())
        if 0.0 < span < RADIAN_LIKE_DEG and peak < RADIAN_LIKE_DEG:
            typical = 40 if kind == "hip" else 60
            out.append(
                f"{source}: {name} spans only {span:.3g} deg (|θ| ≤ {peak:.3g}): walking moves "
                f"the {kind} by about {typical} deg, so these look like radians; if they are, "
                "convert them to degrees (× 57.3), or for an OpenSim file write inDegrees=no"
            )
    for text in out:
        warnings.warn(text, ReferenceWarning, stacklevel=2)
    return out


def check_range_of_motion(
    reference: GaitTrajectory,
    lower: np.ndarray,
    upper: np.ndarray,
    band: float,
    clipped: bool = True,
) -> list[str]:
    """Check θ_d over one cycle against the range of motion; return the warnings issued.

    Args:
        reference: θ_d.
        lower: the lower end of the range of motion per joint [rad] (the URDF's ∩
            ``[limits]``).
        upper: its upper end [rad].
        band: the motion-limit band w [rad]: an excess up to w is what the soft clip absorbs.
        clipped: whether the motion limits are on (``limits.enabled``).

    Raises:
        TrajectoryError: θ_d is past a limit by more than :data:`GROSS_EXCESS_DEG`.
    """
    phase = np.linspace(0.0, 1.0, ROM_SAMPLES)
    q = np.asarray(reference.evaluate(phase * reference.period)[0], dtype=float)
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    above, below = q - upper, lower - q
    out = []
    for j, name in enumerate(reference.joint_names):
        hi, lo = float(above[:, j].max()), float(below[:, j].max())
        excess = max(hi, lo)
        if not excess > band:
            continue
        k = int(np.argmax(above[:, j] if hi >= lo else below[:, j]))
        side, limit = ("upper", upper[j]) if hi >= lo else ("lower", lower[j])
        what = (
            f"{reference.name}: {name} reaches {np.degrees(q[k, j]):.1f} deg at "
            f"{100 * phase[k]:.0f} % of the cycle, {np.degrees(excess):.1f} deg past its {side} "
            f"limit {np.degrees(limit):.1f} deg (the URDF's limit ∩ limits.rom_{side}_deg)"
        )
        if np.degrees(excess) > GROSS_EXCESS_DEG:
            raise TrajectoryError(
                f"{what}: more than {GROSS_EXCESS_DEG:g} deg past the range of motion is no gait "
                "this joint can follow (the motion limits would flatten it at the limit); check "
                "the file's units and the [trajectory.mapping] sign and offset_deg of this joint, "
                "or the robot's limits"
            )
        if clipped:
            text = (
                f"{what}: the motion limits clip it into the range, so the controllers track a "
                "clipped gait and the errors against θ_d include the gap; check the reference "
                "or widen the range of motion"
            )
        else:
            text = (
                f"{what}, and limits.enabled = false: the joint is commanded out of its range "
                "(the supervisor may stop the run); check the reference or switch the motion "
                "limits on"
            )
        out.append(text)
    for text in out:
        warnings.warn(text, ReferenceWarning, stacklevel=2)
    return out


def check_reference_range(config, robot, reference, limits, supervisor) -> list[str]:
    """:func:`check_range_of_motion` for a world being built (``exopin.scenario.build_world``).

    Args:
        config: the configuration (``[limits] band_deg`` when the motion limits are off).
        robot: the nominal robot (its URDF limits, when neither limits nor supervisor are on).
        reference: θ_d.
        limits: the motion limits (:class:`exopin.control.shaping.MotionLimits`), or None.
        supervisor: the safety supervisor (its range of motion), or None.
    """
    if limits is not None:
        lower, upper, band = limits.lower, limits.upper, limits.band
    else:
        band = np.radians(float(config.get("limits", {}).get("band_deg", 5.0)))
        if supervisor is not None:
            lower, upper = supervisor.rom_lower, supervisor.rom_upper
        else:
            lower, upper = robot.lower_limits, robot.upper_limits
    return check_range_of_motion(reference, lower, upper, band, clipped=limits is not None)
