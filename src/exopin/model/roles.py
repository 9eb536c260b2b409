"""What each active joint of a robot is: hip, knee or ankle, which plane, which side, which sign.

:func:`identify_joints` reads a :class:`~exopin.model.robot.Robot`'s geometry at the neutral pose
(all joint angles zero) in the base frame: the root of the fixed-base model (exopin's URDFs: the
pelvis, x anterior, y left, z up; example-robot-data models loaded reduced: the locked free-flyer
base, the same axes).

* **Role** (hip, knee, ankle) comes from the joint's place along its leg. The joint centres of the
  leg (active, passive and locked joints alike: a locked joint stays in the model as a frame) are
  grouped where they coincide (within 12 % of the leg's length), and the segments between the
  groups and down to the foot (the point of the leg farthest from its first joint) are measured.
  A group with no long segment (≥ 25 % of the leg, 35 % for the one from the base) above it is the
  hip, with one the knee (the thigh is above), with two or more the ankle (thigh and shank).
  A chain that does not hang down from the base (an arm) has no role.
* **Plane** comes from the axis a = R_j s_j (R_j the joint's orientation in the base frame, s_j its
  axis): along ±y sagittal (flexion/extension), ±x frontal (ab/adduction), ±z transverse
  (rotation); an axis more than about 37° off every base axis is *oblique*.
* **Side**: the y of the leg's first joint relative to the body's midline (the base body's centre
  of mass), more than 2 cm apart; else the name (``left_``, ``l_``, ``L``..., ``_r``, ...); else
  the leg is taken for a right leg, exopin's convention.
* **Sign** is always found by moving the joint by +0.1 rad with forward kinematics and watching
  where the distal segment goes: hip flexion moves the foot anterior (+x), knee flexion moves it
  posterior, abduction moves it lateral (−y for a right leg, +y for a left one), dorsiflexion
  raises a point 10 cm anterior of the ankle on the foot, internal rotation moves a point 10 cm
  anterior of the joint toward the midline, inversion moves a point 10 cm below the ankle toward
  the midline. ``sign = +1`` when a positive angle is the clinical positive direction.

Names decide role and plane where they are unambiguous (clinical names ``hip_flexion``,
``knee``, ``ankle_dorsiflexion``; ``roll``/``pitch``/``yaw``; OpenSim's ``hip_adduction_r``,
``knee_angle_l``; Plug-in Gait's ``RHipAngles``; CamelCase ``HipPitch``; side prefixes and
suffixes); axis letters (``left_hip_Z``) and meaningless names leave them to the geometry. Where
both speak, :attr:`JointRole.agrees` says whether they agree. The sign never comes from a name: a
name does not say whether its axis is flexion- or extension-positive.

The role chooses the column of a gait table (:mod:`exopin.reference.mapping`) and the default
impedance schedule (:mod:`exopin.impedance.targets`); :func:`assignment_lines` says what each
joint got and why.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:  # pragma: no cover
    from exopin.model.robot import Robot
    from exopin.reference.mapping import JointMap
    from exopin.reference.trajectory import GaitTrajectory

#: The test rotation of a joint [rad] when its sign is found by forward kinematics.
PROBE_ANGLE = 0.1
#: Lever [m] of the virtual test points (anterior of the ankle, below it, anterior of the joint).
PROBE_LEVER = 0.1

_PLANE_OF_AXIS = ("frontal", "sagittal", "transverse")  # base x, y, z
_MOTION = {
    ("hip", "sagittal"): "flexion",
    ("hip", "frontal"): "abduction",
    ("hip", "transverse"): "rotation",
    ("knee", "sagittal"): "flexion",
    ("knee", "frontal"): "abduction",
    ("knee", "transverse"): "rotation",
    ("ankle", "sagittal"): "dorsiflexion",
    ("ankle", "frontal"): "inversion",
    ("ankle", "transverse"): "rotation",
}
_COLUMN = {
    ("hip", "flexion"): "hip_flexion",
    ("hip", "abduction"): "hip_abduction",
    ("hip", "rotation"): "hip_rotation",
    ("knee", "flexion"): "knee_flexion",
    ("knee", "abduction"): "knee_abduction",
    ("knee", "rotation"): "knee_rotation",
    ("ankle", "dorsiflexion"): "ankle_flexion",
    ("ankle", "inversion"): "ankle_inversion",
    ("ankle", "rotation"): "ankle_rotation",
}
#: What the clinical positive direction of each motion does, for the reason text.
_POSITIVE = {
    ("hip", "flexion"): ("the foot", "anterior", "posterior"),
    ("knee", "flexion"): ("the foot", "posterior", "anterior"),
    ("ankle", "dorsiflexion"): ("a point anterior of the ankle", "up", "down"),
    "abduction": ("the foot", "lateral", "medial"),
    "rotation": ("a point anterior of the joint", "medial", "lateral"),
    "inversion": ("a point below the ankle", "medial", "lateral"),
}


@dataclass(frozen=True)
class JointRole:
    """What one active joint is, and how that was found.

    Attributes:
        name: the joint name.
        role: ``"hip"``, ``"knee"``, ``"ankle"`` or ``"unknown"``.
        motion: ``"flexion"``, ``"abduction"``, ``"rotation"``, ``"dorsiflexion"``,
            ``"inversion"`` or ``"unknown"``; the clinical positive direction of the quantity.
        plane: ``"sagittal"``, ``"frontal"``, ``"transverse"`` (``"oblique"`` axes get the
            nearest plane and say so in :attr:`reason`).
        column: the clinical quantity, e.g. ``"hip_flexion"``, ``"hip_abduction"``,
            ``"knee_flexion"``, ``"ankle_flexion"`` (+ = dorsiflexion); None without a role.
        sign: +1 when a positive joint angle is the clinical positive direction (flexion,
            abduction, dorsiflexion, internal rotation, inversion), −1 when it is the opposite.
        side: ``"left"`` or ``"right"``.
        axis_in_base: the joint axis in the base frame at the neutral pose, unit vector.
        how: ``"name"`` when the name decided role and plane, ``"geometry"`` otherwise.
        reason: one sentence saying how role, plane, side and sign were found.
        agrees: False when the name and the geometry disagree on role or plane, or the
            distal segment barely moves in the clinical direction (the sign is then unsure).
    """

    name: str
    role: str
    motion: str
    plane: str
    column: str | None
    sign: int
    side: str
    axis_in_base: tuple[float, float, float]
    how: str
    reason: str
    agrees: bool = True

    @property
    def schedule(self) -> str:
        """The key of :data:`exopin.impedance.targets.DEFAULT_SCHEDULES` for this role."""
        return schedule_of(self.role, self.motion)


def schedule_of(role: str, motion: str) -> str:
    """The default impedance schedule of a role and motion (see :mod:`exopin.impedance.targets`).

    Hip flexion: ``"hip"``; hip abduction or rotation (frontal, transverse): ``"abduction"``;
    any knee joint: ``"knee"``; any ankle joint: ``"ankle"``; anything else: ``"generic"``.
    """
    if role == "hip":
        return "hip" if motion == "flexion" else "abduction"
    if role in ("knee", "ankle"):
        return role
    return "generic"


# --- names ---------------------------------------------------------------------------------------

_SIDE_TOKENS = {"left": "left", "l": "left", "lt": "left", "right": "right", "r": "right",
                "rt": "right"}  # fmt: skip
_ROLE_TOKENS = {"hip": "hip", "knee": "knee", "ankle": "ankle"}
_PLANE_TOKENS = {
    "flexion": "sagittal", "extension": "sagittal", "flex": "sagittal", "ext": "sagittal",
    "pitch": "sagittal", "fe": "sagittal", "dorsiflexion": "sagittal", "dorsi": "sagittal",
    "plantarflexion": "sagittal", "plantar": "sagittal", "df": "sagittal", "pf": "sagittal",
    "abduction": "frontal", "adduction": "frontal", "abd": "frontal", "add": "frontal",
    "roll": "frontal", "aa": "frontal", "inversion": "frontal", "eversion": "frontal",
    "subtalar": "frontal", "varus": "frontal", "valgus": "frontal",
    "rotation": "transverse", "rot": "transverse", "yaw": "transverse", "twist": "transverse",
}  # fmt: skip
_IMPLIED_ROLE = {"dorsiflexion": "ankle", "dorsi": "ankle", "plantarflexion": "ankle",
                 "plantar": "ankle", "df": "ankle", "pf": "ankle", "subtalar": "ankle",
                 "inversion": "ankle", "eversion": "ankle"}  # fmt: skip


def name_tokens(name: str) -> list[str]:
    """Split a joint name into lower-case words: ``"RHip_Flex"`` → ``["r", "hip", "flex"]``."""
    spaced = re.sub(r"([a-z0-9])([A-Z])", r"\1 \2", name)
    spaced = re.sub(r"([A-Z])([A-Z][a-z])", r"\1 \2", spaced)
    return [t.lower() for t in re.split(r"[^A-Za-z0-9]+", spaced) if t]


@dataclass(frozen=True)
class NameHint:
    """What a joint's name says (None where it says nothing)."""

    role: str | None
    plane: str | None
    side: str | None


def parse_name(name: str) -> NameHint:
    """What a joint name says about role, plane and side, in the usual conventions.

    Examples: ``hip_flexion`` (hip, sagittal), ``r_hip_adduction`` (hip, frontal, right),
    ``knee_angle_l`` (knee, sagittal, left), ``left_hip_roll_joint`` (hip, frontal, left),
    ``HipPitch`` (hip, sagittal), ``LKneeAngles`` (knee, sagittal, left), ``left_hip_Z`` (hip,
    plane not said: an axis letter depends on the frames), ``j1`` (nothing).
    """
    tokens = name_tokens(name)
    side = None
    if tokens and tokens[0] in _SIDE_TOKENS:
        side, tokens = _SIDE_TOKENS[tokens[0]], tokens[1:]
    elif len(tokens) > 1 and tokens[-1] in _SIDE_TOKENS:
        side, tokens = _SIDE_TOKENS[tokens[-1]], tokens[:-1]
    roles = {_ROLE_TOKENS[t] for t in tokens if t in _ROLE_TOKENS}
    roles |= {_IMPLIED_ROLE[t] for t in tokens if t in _IMPLIED_ROLE}
    planes = {_PLANE_TOKENS[t] for t in tokens if t in _PLANE_TOKENS}
    role = roles.pop() if len(roles) == 1 else None
    plane = planes.pop() if len(planes) == 1 else None
    if plane is None and not planes and role in ("knee", "ankle"):
        # a knee or ankle joint without a plane word (``knee``, ``knee_angle_r``,
        # ``ankle_angle_l``, ``LKneeAngles``) is the sagittal one, unless an axis letter is
        # all there is (``left_knee_Z``): that depends on the frames
        if not any(t in ("x", "y", "z") for t in tokens):
            plane = "sagittal"
    return NameHint(role, plane, side)


# --- geometry ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Leg:
    """The geometry of one joint's leg at the neutral pose (base frame) [m]."""

    role: str | None
    role_reason: str
    side: str | None
    side_reason: str
    foot_joint: int  # the joint whose body carries the foot point
    foot_local: np.ndarray  # the foot point in that joint's frame


def _parent_frame(model: pin.Model, i: int) -> int:
    """The frame a frame hangs from.

    ``buildReducedModel`` leaves the frame of a locked joint pointing at itself; its parent is
    then the nearest earlier frame on the same joint (frames are stored in tree order).
    """
    parent = model.frames[i].parentFrame
    if i == 0 or parent < i:
        return parent
    joint = model.frames[i].parentJoint
    return next((j for j in range(i - 1, -1, -1) if model.frames[j].parentJoint == joint), 0)


def _frame_children(model: pin.Model) -> dict[int, list[int]]:
    children: dict[int, list[int]] = {}
    for i in range(1, len(model.frames)):
        children.setdefault(_parent_frame(model, i), []).append(i)
    return children


def _movable_frames(model: pin.Model, robot: Robot) -> set[int]:
    """Frames of joints that move or could (active, passive, locked revolute joints)."""
    names = set(robot.locked) | set(robot.passive) | set(robot.joint_names)
    return {
        i
        for i, f in enumerate(model.frames)
        if f.name in names and f.type in (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT)
    }


def _ancestors(model: pin.Model, frame: int) -> list[int]:
    """Frames from the root down to ``frame`` (inclusive)."""
    path = [frame]
    while path[-1] != 0:
        path.append(_parent_frame(model, path[-1]))
    return path[::-1]


def _leg_geometry(
    robot: Robot, model: pin.Model, data: pin.Data, joint: str, flip: int = 1
) -> _Leg:
    frame_id = model.getFrameId(joint, pin.FrameType.JOINT)
    movable = _movable_frames(model, robot)
    above = [f for f in _ancestors(model, frame_id) if f in movable]
    root_frame = above[0]
    children = _frame_children(model)
    # every point of the leg below its first joint: frame origins and body centres of mass
    below, stack = [], [root_frame]
    while stack:
        f = stack.pop()
        below.append(f)
        stack.extend(children.get(f, []))
    root = data.oMf[root_frame].translation
    points = []
    for f in below:
        points.append((f, data.oMf[f].translation.copy()))
    bodies = {
        model.frames[f].parentJoint for f in below if model.frames[f].type == pin.FrameType.BODY
    }
    for j in sorted(bodies):
        if j and model.inertias[j].mass > 0.0:
            com = data.oMi[j].act(model.inertias[j].lever)
            points.append((model.getFrameId(model.names[j], pin.FrameType.JOINT), com))
    # only points this joint moves: in a model reduced to one leg, frames of the locked other
    # leg may hang below the same root (attached to the base) and must not be taken for its foot
    moved_by = set(model.subtrees[model.getJointId(joint)])
    own = [(f, p) for f, p in points if model.frames[f].parentJoint in moved_by]
    points = own or points
    dist = [np.linalg.norm(p - root) for _, p in points]
    k = int(np.argmax(dist))
    foot_frame, foot = points[k]
    foot_joint = model.frames[foot_frame].parentJoint
    foot_local = data.oMi[foot_joint].actInv(foot)
    length = float(dist[k])
    # the chain from the base to the foot: its movable frames, grouped where they coincide
    chain = [f for f in _ancestors(model, foot_frame) if f in movable]
    if frame_id not in chain:  # the foot is on another branch: use this joint's own subtree
        chain = above
    side, side_reason = _side_from_geometry(model, data, root, flip)
    if length < 1e-6:
        return _Leg(None, "the joint moves no point of the leg", side, side_reason, foot_joint,
                    foot_local)  # fmt: skip
    drop = root - foot
    if drop[2] < 0.5 * length:
        return _Leg(
            None,
            "its chain does not hang down from the base (not a leg)",
            side, side_reason, foot_joint, foot_local,
        )  # fmt: skip
    groups: list[list[int]] = []
    for f in chain:
        p = data.oMf[f].translation
        if groups and np.linalg.norm(p - data.oMf[groups[-1][0]].translation) < 0.12 * length:
            groups[-1].append(f)
        else:
            groups.append([f])
    centres = [data.oMf[g[0]].translation for g in groups]
    base_segment = float(np.linalg.norm(centres[0]))
    segments = [float(np.linalg.norm(b - a)) for a, b in zip(centres, centres[1:], strict=False)]
    segments.append(float(np.linalg.norm(foot - centres[-1])))
    total = sum(segments)
    long_above = 1 if base_segment >= 0.35 * total else 0
    role = None
    for i, g in enumerate(groups):
        if frame_id in g:
            role = ("hip", "knee", "ankle")[min(long_above, 2)]
            position = np.linalg.norm(centres[i] - root) / length
            reason = (
                f"{long_above} long segment(s) above it on the way down the leg, its centre "
                f"{100 * position:.0f} % of the way from the leg's first joint to the foot"
            )
            break
        if segments[i] >= 0.25 * total:
            long_above += 1
    return _Leg(role, reason, side, side_reason, foot_joint, foot_local)


def _side_from_geometry(
    model: pin.Model, data: pin.Data, hip: np.ndarray, flip: int = 1
) -> tuple[str | None, str]:
    base = model.inertias[0]
    midline = float(base.lever[1]) if base.mass > 0.0 else 0.0
    offset = flip * (float(hip[1]) - midline)
    if abs(offset) > 0.02:
        side = "left" if offset > 0 else "right"
        return side, f"its hip is {100 * abs(offset):.0f} cm to the {side} of the body's midline"
    return None, "the leg is on the body's midline"


def _axis_in_base(model: pin.Model, data: pin.Data, joint_id: int) -> np.ndarray:
    J = pin.getJointJacobian(model, data, joint_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    axis = np.asarray(J).reshape(6, -1)[3:, model.joints[joint_id].idx_v]
    return axis / np.linalg.norm(axis)


def _describe_axis(axis: np.ndarray) -> str:
    k = int(np.argmax(np.abs(axis)))
    if abs(axis[k]) > 0.999:
        return f"{'+' if axis[k] > 0 else '-'}{'xyz'[k]}"
    return "(" + ", ".join(f"{a:+.2f}" for a in axis) + ")"


def _probe(
    model: pin.Model, q0: np.ndarray, joint_id: int, body: int, local: np.ndarray
) -> np.ndarray:
    """Displacement [m] of a point fixed to joint ``body``'s frame when ``joint_id`` turns +δ."""
    data = model.createData()
    pin.forwardKinematics(model, data, q0)
    before = data.oMi[body].act(local)
    q = q0.copy()
    q[model.joints[joint_id].idx_q] += PROBE_ANGLE
    pin.forwardKinematics(model, data, q)
    return data.oMi[body].act(local) - before


#: A knee whose range of motion on one side is at least this many times the other side's, and
#: at least :data:`KNEE_FLEXION_RANGE` [rad], tells which way the leg flexes (knees bend one way).
KNEE_RANGE_ASYMMETRY = 3.0
KNEE_FLEXION_RANGE = 1.0


def _anterior(robot: Robot, model: pin.Model, data: pin.Data, q0: np.ndarray) -> tuple[int, str]:
    """+1 when the base frame's +x is anterior (exopin's convention), −1 when it is posterior.

    Knees bend one way only: a sagittal knee whose range of motion is strongly one-sided flexes
    to that side, and knee flexion moves the foot posterior. If moving such a knee toward its
    large side moves the foot along +x, the base frame faces backwards (iCub's root frame, say:
    x backward, y right); the frame is then read turned by 180° about z. Without such a knee the
    convention (+x anterior) stands.
    """
    votes = []
    for name in robot.joint_names:
        if parse_name(name).role != "knee" and "knee" not in name.lower():
            continue
        jid = model.getJointId(name)
        axis = _axis_in_base(model, data, jid)
        if abs(axis[1]) < 0.8:  # not a sagittal knee
            continue
        i = model.joints[jid].idx_q
        lo, hi = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
        if not (np.isfinite(lo) and np.isfinite(hi)):
            continue
        if hi >= KNEE_FLEXION_RANGE and hi >= KNEE_RANGE_ASYMMETRY * max(-lo, 0.0):
            flex = 1.0
        elif -lo >= KNEE_FLEXION_RANGE and -lo >= KNEE_RANGE_ASYMMETRY * max(hi, 0.0):
            flex = -1.0
        else:
            continue
        leg = _leg_geometry(robot, model, data, name, 1)
        moved = _probe(model, q0, jid, leg.foot_joint, leg.foot_local)
        if abs(moved[0]) > 1e-4:
            votes.append(-1 if flex * moved[0] > 0.0 else 1)
    if votes and sum(votes) < 0:
        return -1, (
            "the base frame faces backwards (its knees flex toward +x): read turned 180° about z"
        )
    return 1, ""


def identify_joints(robot: Robot) -> tuple[JointRole, ...]:
    """Identify every active joint of a robot (module docstring): one :class:`JointRole` each.

    Args:
        robot: the robot (its plant model, passive joints included, is read at the neutral pose).

    Returns:
        One role per active joint, in :attr:`Robot.joint_names` order.
    """
    model = robot.plant
    data = model.createData()
    q0 = pin.neutral(model)
    pin.forwardKinematics(model, data, q0)
    pin.updateFramePlacements(model, data)
    pin.computeJointJacobians(model, data, q0)
    flip, flip_reason = _anterior(robot, model, data, q0)
    roles = []
    for name in robot.joint_names:
        jid = model.getJointId(name)
        axis = _axis_in_base(model, data, jid)
        hint = parse_name(name)
        leg = _leg_geometry(robot, model, data, name, flip)
        k = int(np.argmax(np.abs(axis)))
        geo_plane = _PLANE_OF_AXIS[k]
        oblique = abs(axis[k]) < 0.8
        notes = []
        # role and plane: the name where it says, else the geometry; note disagreements
        role = hint.role or leg.role or "unknown"
        plane = hint.plane or geo_plane
        by_name = hint.role is not None and hint.plane is not None
        agrees = True
        if hint.role and leg.role and hint.role != leg.role:
            agrees = False
            notes.append(f"the name says {hint.role} but the geometry says {leg.role}")
        if hint.plane and hint.plane != geo_plane:
            agrees = False
            notes.append(f"the name says {hint.plane} but the axis is {geo_plane}")
        if oblique:
            notes.append(f"the axis is oblique, taken as {geo_plane}")
        side = leg.side or hint.side or "right"
        side_reason = (
            leg.side_reason
            if leg.side
            else f"side from the name ({hint.side})"
            if hint.side
            else "no side in geometry or name: taken as a right leg"
        )
        if leg.side and hint.side and leg.side != hint.side:
            agrees = False
            notes.append(f"the name says {hint.side} but the hip is on the {leg.side}")
        motion = _MOTION.get((role, plane), "unknown")
        column = _COLUMN.get((role, motion))
        sign, move = 1, ""
        if motion != "unknown":
            sign, move, sure = _sign(model, data, q0, jid, role, motion, side, leg, flip)
            if not sure:
                agrees = False
                notes.append("the test point barely moves in the clinical direction")
        where = f"axis {_describe_axis(axis)} in the base frame"
        reason = (
            (f"name says {role} {plane}, geometry: {where}" if by_name else f"geometry: {where}")
            + (f", {move}" if move else "")
            + (f"; {role} because {leg.role_reason}" if leg.role and not hint.role else "")
            + (f"; {leg.role_reason}" if leg.role is None and not hint.role else "")
            + f"; {side_reason}"
            + (f"; {flip_reason}" if flip_reason else "")
            + (f"; WARNING: {', '.join(notes)}" if notes else "")
        )
        roles.append(
            JointRole(
                name=name,
                role=role,
                motion=motion,
                plane=plane,
                column=column,
                sign=sign,
                side=side,
                axis_in_base=tuple(float(a) for a in axis),
                how="name" if by_name else "geometry",
                reason=reason,
                agrees=agrees,
            )  # fmt: skip
        )
    return tuple(roles)


def _sign(model, data, q0, jid, role, motion, side, leg, flip=1) -> tuple[int, str, bool]:
    """The clinical sign of joint ``jid`` by forward kinematics; and a phrase saying so.

    ``flip`` = −1 reads the base frame turned by 180° about z (anterior −x, left −y).
    """
    lateral = flip * (np.array([0.0, -1.0, 0.0]) if side == "right" else np.array([0.0, 1.0, 0.0]))
    centre = data.oMi[jid].translation
    if motion in ("flexion", "abduction"):
        body, local = leg.foot_joint, leg.foot_local
        direction = {
            "flexion": flip * np.array([1.0, 0.0, 0.0] if role != "knee" else [-1.0, 0.0, 0.0]),
            "abduction": lateral,
        }[motion]
    else:
        point = centre + PROBE_LEVER * (
            np.array([0.0, 0.0, -1.0]) if motion == "inversion" else flip * np.array([1.0, 0, 0])
        )
        body, local = jid, data.oMi[jid].actInv(point)
        direction = np.array([0.0, 0.0, 1.0]) if motion == "dorsiflexion" else -lateral
    moved = _probe(model, q0, jid, body, local)
    along = float(moved @ direction)
    size = float(np.linalg.norm(moved))
    sign = 1 if along >= 0.0 else -1
    what, positive, negative = _POSITIVE.get((role, motion)) or _POSITIVE[motion]
    phrase = (
        f"moving it +{PROBE_ANGLE:g} rad moves {what} {positive if sign > 0 else negative} "
        f"({1000 * abs(along):.0f} mm)"
    )
    return sign, phrase, size > 0.0 and abs(along) >= 0.5 * size


def default_rules(robot: Robot, roles: Sequence[JointRole] | None = None) -> dict[str, str]:
    """The default impedance schedule of each active joint, by role: joint → schedule key."""
    roles = identify_joints(robot) if roles is None else roles
    return {r.name: r.schedule for r in roles}


# --- what each joint got -------------------------------------------------------------------------


def toml_key(name: str) -> str:
    """A TOML key for a joint name: bare if it can be, else quoted."""
    return name if re.fullmatch(r"[A-Za-z0-9_-]+", name) else '"' + name.replace('"', '\\"') + '"'


def assignment_lines(
    robot: Robot,
    reference: GaitTrajectory | None = None,
    roles: Sequence[JointRole] | None = None,
    maps: Sequence[JointMap] | None = None,
    schedules: Mapping[str, str] | None = None,
) -> list[str]:
    """One line per active joint: its column, sign and schedule, and why.

    Args:
        robot: the robot.
        reference: the gait reference (its :attr:`GaitTrajectory.maps` give column and sign).
        roles: the joints' roles (default: :func:`identify_joints`).
        maps: the reference's joint maps (default: those of ``reference``, if it has them).
        schedules: the impedance schedule of each joint (default: by role).

    Returns:
        Lines like ``joint HipPitch: column hip_flexion, sign -1, schedule hip (geometry: axis
        +y in the base frame, moving it +0.1 rad moves the foot posterior ...)``.
    """
    roles = identify_joints(robot) if roles is None else tuple(roles)
    if maps is None and reference is not None:
        maps = getattr(reference, "maps", None)
    schedules = default_rules(robot, roles) if schedules is None else schedules
    lines = []
    for i, r in enumerate(roles):
        if maps is not None:
            m = maps[i]
            got = f"column {m.column}, sign {m.sign:+.0f}" + (
                f", offset {m.offset_deg:g} deg" if m.offset_deg else ""
            )
        else:
            got = f"{r.column or 'no column'}, sign {r.sign:+d}"
        lines.append(
            f"joint {r.name}: {got}, schedule {schedules.get(r.name, r.schedule)} "
            f"({r.role} {r.motion}, {r.side}; {r.reason})"
        )
    return lines


def print_assignments(config: Mapping[str, Any], robot: Robot | None = None, file=None) -> None:
    """Print :func:`assignment_lines` of a configuration's robot and reference (to stdout).

    They go to standard output with the run's other reports, so that standard error carries only
    warnings and the one ``error:`` line of a refused input.

    Args:
        config: the loaded configuration (:func:`exopin.io.config.load_config`).
        robot: its robot (default: :func:`exopin.scenario.build_robot` of ``config``).
        file: where to print (default: stdout).

    Raises:
        TrajectoryError: a joint the reference cannot map (the message shows the TOML fix).
    """
    from exopin.reference.mapping import resolve_mapping
    from exopin.reference.sources import reference_table
    from exopin.scenario.nominal import build_robot

    robot = build_robot(config) if robot is None else robot
    roles = identify_joints(robot)
    source = config["scenario"]["trajectory"]
    table = reference_table(source)
    maps = resolve_mapping(
        table, robot.joint_names, config.get("trajectory", {}).get("mapping") or None, roles=roles
    )
    for line in assignment_lines(robot, roles=roles, maps=maps):
        print(line, file=file or sys.stdout)
