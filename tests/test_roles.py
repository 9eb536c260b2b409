"""Joint roles from the geometry (exopin.model.roles), the mapping and schedule they drive.

The expected answers are read off each URDF's axes by hand (their header comments give each
joint's clinical sign); for example-robot-data's g1 (left leg) they were checked by forward
kinematics: hip pitch turns about +y, so +0.1 rad moves the foot 67 mm posterior (extension
positive); hip roll turns about +x (0.98) and moves the left foot 63 mm to the left (abduction
positive); the knee turns about +y and moves the foot posterior (flexion positive); ankle pitch
turns about +y and lowers a point anterior of the ankle (plantarflexion positive). Human's
left_hip_Z turns about -y in the pelvis frame (flexion positive), left_hip_X about +x (abduction
of a left leg), left_knee_Z about +y (flexion positive).
"""

import re
from pathlib import Path

import numpy as np
import pytest

from exopin.errors import TrajectoryError
from exopin.impedance.default import default_key
from exopin.impedance.targets import ImpedanceTargets
from exopin.model.robot import PassiveJoint, load_robot
from exopin.model.roles import assignment_lines, default_rules, identify_joints, parse_name
from exopin.reference import (
    JointMap,
    crouch_table,
    load_reference,
    map_table,
    resolve_mapping,
    schwartz_table,
)

ROOT = Path(__file__).resolve().parents[1]
FAMILY = ROOT / "tests" / "data" / "family"
G1_LEG = [
    "left_hip_pitch_joint",
    "left_hip_roll_joint",
    "left_knee_joint",
    "left_ankle_pitch_joint",
]

# (source, load_robot keywords, {joint: (role, column, sign, side)})
KNOWN = [
    ("urdf/exo_leg_3dof.urdf", {}, {
        "hip_abduction": ("hip", "hip_abduction", 1, "right"),
        "hip_flexion": ("hip", "hip_flexion", 1, "right"),
        "knee_flexion": ("knee", "knee_flexion", 1, "right")}),
    ("urdf/exo_leg_2dof_sagittal.urdf", {}, {
        "hip_flexion": ("hip", "hip_flexion", 1, "right"),
        "knee_flexion": ("knee", "knee_flexion", 1, "right")}),
    ("urdf/exo_leg_4dof_ankle.urdf", {"passive": {"ankle_flexion": PassiveJoint(60, 0, 0.5)}}, {
        "hip_abduction": ("hip", "hip_abduction", 1, "right"),
        "hip_flexion": ("hip", "hip_flexion", 1, "right"),
        "knee_flexion": ("knee", "knee_flexion", 1, "right")}),
    ("tests/data/child_leg.urdf", {}, {
        "r_hip_adduction": ("hip", "hip_abduction", -1, "right"),
        "r_hip_flexion": ("hip", "hip_flexion", 1, "right"),
        "r_knee": ("knee", "knee_flexion", 1, "right")}),
    ("tests/data/family/large_adult_leg.urdf", {}, {
        "hip_adduction_r": ("hip", "hip_abduction", -1, "right"),
        "hip_flexion_r": ("hip", "hip_flexion", 1, "right"),
        "knee_angle_r": ("knee", "knee_flexion", -1, "right")}),
    ("tests/data/family/exo_2dof_pitch.urdf", {}, {
        "HipPitch": ("hip", "hip_flexion", -1, "right"),
        "KneePitch": ("knee", "knee_flexion", -1, "right")}),
    ("tests/data/family/exo_leg_4dof_active_ankle.urdf", {}, {
        "left_hip_roll": ("hip", "hip_abduction", 1, "left"),
        "left_hip_pitch": ("hip", "hip_flexion", 1, "left"),
        "left_knee_pitch": ("knee", "knee_flexion", 1, "left"),
        "left_ankle_dorsiflexion": ("ankle", "ankle_flexion", 1, "left")}),
    ("human", {"joints": ["left_hip_Z", "left_hip_X", "left_knee_Z"]}, {
        "left_hip_Z": ("hip", "hip_flexion", 1, "left"),
        "left_hip_X": ("hip", "hip_abduction", 1, "left"),
        "left_knee_Z": ("knee", "knee_flexion", 1, "left")}),
    ("g1", {"joints": G1_LEG}, {
        "left_hip_pitch_joint": ("hip", "hip_flexion", -1, "left"),
        "left_hip_roll_joint": ("hip", "hip_abduction", 1, "left"),
        "left_knee_joint": ("knee", "knee_flexion", 1, "left"),
        "left_ankle_pitch_joint": ("ankle", "ankle_flexion", -1, "left")}),
]  # fmt: skip


def _load(source, kw):
    path = ROOT / source
    return load_robot(path if path.suffix == ".urdf" else source, **kw)


@pytest.mark.parametrize(("source", "kw", "expected"), KNOWN, ids=[k[0] for k in KNOWN])
def test_roles_and_signs_match_the_known_answer(source, kw, expected):
    roles = identify_joints(_load(source, kw))
    got = {r.name: (r.role, r.column, r.sign, r.side) for r in roles}
    assert got == expected
    assert all(r.agrees for r in roles)


def test_axis_letter_names_leave_the_plane_to_the_geometry():
    roles = identify_joints(_load("human", {"joints": ["left_hip_Z", "left_hip_X"]}))
    assert [r.how for r in roles] == ["geometry", "geometry"]
    # unit axes from the model's rotations: measured exact; 1e-6 allows a model file's rounded
    # rotation, far below the 0.7 between two different axes
    np.testing.assert_allclose(roles[0].axis_in_base, [0, -1, 0], atol=1e-6)
    np.testing.assert_allclose(roles[1].axis_in_base, [1, 0, 0], atol=1e-6)


@pytest.mark.parametrize(
    ("name", "role", "plane", "side"),
    [
        ("hip_flexion", "hip", "sagittal", None),
        ("r_hip_adduction", "hip", "frontal", "right"),
        ("knee_angle_l", "knee", "sagittal", "left"),
        ("left_hip_roll_joint", "hip", "frontal", "left"),
        ("HipPitch", "hip", "sagittal", None),
        ("LKneeAngles", "knee", "sagittal", "left"),
        ("RHip_Flex", "hip", "sagittal", "right"),
        ("ankle_dorsiflexion", "ankle", "sagittal", None),
        ("plantarflexion_right", "ankle", "sagittal", "right"),
        ("hip_yaw", "hip", "transverse", None),
        ("left_hip_Z", "hip", None, "left"),
        ("left_knee_Z", "knee", None, "left"),
        ("j1", None, None, None),
    ],
)
def test_names_in_the_usual_conventions(name, role, plane, side):
    hint = parse_name(name)
    assert (hint.role, hint.plane, hint.side) == (role, plane, side)


def _renamed(tmp_path, source, names):
    """The URDF with its revolute joints renamed (comments, which name them, dropped)."""
    text = re.sub(r"<!--.*?-->", "", (ROOT / source).read_text(), flags=re.S)
    old = re.findall(r'<joint name="([^"]+)" type="revolute"', text)
    for a, b in zip(old, names, strict=True):
        text = text.replace(f'"{a}"', f'"{b}"')
    path = tmp_path / Path(source).name
    path.write_text(text)
    return load_robot(path)


def test_meaningless_names_get_their_roles_from_the_geometry(tmp_path):
    robot = _renamed(tmp_path, "tests/data/family/exo_leg_4dof_active_ankle.urdf",
                     ["left_j1", "left_j2", "left_j3", "left_j4"])  # fmt: skip
    roles = identify_joints(robot)
    assert [(r.role, r.column, r.sign, r.how) for r in roles] == [
        ("hip", "hip_abduction", 1, "geometry"),
        ("hip", "hip_flexion", 1, "geometry"),
        ("knee", "knee_flexion", 1, "geometry"),
        ("ankle", "ankle_flexion", 1, "geometry"),
    ]
    pitch = identify_joints(_renamed(tmp_path, "tests/data/family/exo_2dof_pitch.urdf",
                                     ["j1", "j2"]))  # fmt: skip
    assert [(r.role, r.column, r.sign, r.side) for r in pitch] == [
        ("hip", "hip_flexion", -1, "right"),
        ("knee", "knee_flexion", -1, "right"),
    ]
    # and they map onto the Schwartz table by role
    maps = resolve_mapping(schwartz_table(), ("j1", "j2"), roles=pitch)
    assert maps == (JointMap("hip_flexion", -1.0), JointMap("knee_flexion", -1.0))


def test_a_knee_alone_is_still_a_knee(tmp_path):
    robot = load_robot(ROOT / "urdf/exo_leg_3dof.urdf", joints=["knee_flexion"])
    assert identify_joints(robot)[0].role == "knee"
    robot = _renamed(tmp_path, "urdf/exo_leg_3dof.urdf", ["a", "b", "c"])
    robot = load_robot(robot.urdf_path, joints=["c"])
    assert (identify_joints(robot)[0].role, identify_joints(robot)[0].sign) == ("knee", 1)


def test_pitch_exo_reads_minus_the_schwartz_hip_flexion():
    pitch = load_robot(FAMILY / "exo_2dof_pitch.urdf")
    roles = identify_joints(pitch)
    table = schwartz_table()
    degrees = map_table(table, pitch.joint_names, roles=roles)
    np.testing.assert_array_equal(degrees[:, 0], -table.column("hip_flexion"))
    np.testing.assert_array_equal(degrees[:, 1], -table.column("knee_flexion"))
    ref = load_reference("natural", pitch.joint_names, roles=roles)
    leg = load_reference("natural", ("hip_flexion", "knee_flexion"))
    t = np.linspace(0.0, 1.1, 7)
    # the same spline negated: measured identical; 1e-12 rad of rounding slack
    np.testing.assert_allclose(ref.evaluate(t)[0], -leg.evaluate(t)[0], rtol=0, atol=1e-12)


def test_opensim_second_on_the_default_leg_is_unchanged():
    leg = load_robot(ROOT / "urdf/exo_leg_3dof.urdf")
    roles = identify_joints(leg)
    table = crouch_table()
    by_role = resolve_mapping(table, leg.joint_names, roles=roles)
    by_name = resolve_mapping(table, leg.joint_names)
    assert by_role == by_name == (
        JointMap("hip_adduction_r", -1.0), JointMap("hip_flexion_r", 1.0),
        JointMap("knee_angle_r", -1.0),
    )  # fmt: skip
    a = load_reference("second", leg.joint_names, roles=roles)
    b = load_reference("second", leg.joint_names)
    t = np.linspace(0.0, 2.0, 11)
    for x, y in zip(a.evaluate(t), b.evaluate(t), strict=True):
        assert np.array_equal(x, y)


def test_opensim_columns_follow_side_and_geometric_sign():
    g1 = load_robot("g1", joints=G1_LEG)
    maps = resolve_mapping(crouch_table(), g1.joint_names, roles=identify_joints(g1))
    assert maps == (
        JointMap("hip_flexion_l", -1.0), JointMap("hip_adduction_l", -1.0),
        JointMap("knee_angle_l", -1.0), JointMap("ankle_angle_l", -1.0),
    )  # fmt: skip
    adult = load_robot(FAMILY / "large_adult_leg.urdf")
    roles = identify_joints(adult)
    # same-named OpenSim columns; on Schwartz, the clinical columns with the geometric signs
    assert resolve_mapping(crouch_table(), adult.joint_names, roles=roles) == (
        JointMap("hip_adduction_r", 1.0), JointMap("hip_flexion_r", 1.0),
        JointMap("knee_angle_r", 1.0),
    )  # fmt: skip
    assert resolve_mapping(schwartz_table(), adult.joint_names, roles=roles) == (
        JointMap("hip_abduction", -1.0), JointMap("hip_flexion", 1.0),
        JointMap("knee_flexion", -1.0),
    )  # fmt: skip


def test_mapping_error_shows_the_toml_fix():
    with pytest.raises(TrajectoryError) as info:
        resolve_mapping(schwartz_table(), ("HipPitch", "KneePitch"))
    text = str(info.value)
    assert "add to your config:\n[trajectory.mapping]\n" in text.lower()
    assert 'HipPitch = { column = "hip_flexion", sign = +1 }' in text
    assert 'KneePitch = { column = "knee_flexion", sign = +1 }' in text


def test_mapping_error_with_roles_gives_the_geometric_sign(tmp_path):
    # a hip rotation joint (axis -z): the Schwartz table has no hip rotation column
    text = (ROOT / "urdf/exo_leg_3dof.urdf").read_text()
    text = text.replace('<axis xyz="-1 0 0"/>', '<axis xyz="0 0 -1"/>').replace(
        '"hip_abduction"', '"hip_yaw"'
    )
    path = tmp_path / "yaw.urdf"
    path.write_text(text)
    robot = load_robot(path)
    roles = identify_joints(robot)
    assert (roles[0].motion, roles[0].column) == ("rotation", "hip_rotation")
    # axis -z: a point anterior of the right hip moves to the right (lateral): external rotation
    assert roles[0].sign == -1
    with pytest.raises(
        TrajectoryError, match=r'hip_yaw = \{ column = "hip_rotation", sign = -1 \}'
    ):
        resolve_mapping(schwartz_table(), robot.joint_names, roles=roles)


def test_default_schedule_by_role():
    g1 = load_robot("g1", joints=G1_LEG)
    rules = default_rules(g1)
    assert rules == {
        "left_hip_pitch_joint": "hip", "left_hip_roll_joint": "abduction",
        "left_knee_joint": "knee", "left_ankle_pitch_joint": "ankle",
    }  # fmt: skip
    targets = ImpedanceTargets.default(g1.joint_names, rules=rules)
    # each role's schedule value at φ = 0 (measured exact; default rtol 1e-7)
    np.testing.assert_allclose(np.diag(targets.K_d(0.0)[0]), [400, 500, 350, 200])


def test_design_cache_key_includes_the_chosen_schedules(tmp_path):
    robot = _renamed(tmp_path, "urdf/exo_leg_3dof.urdf", ["j1", "j2", "j3"])
    rules = default_rules(robot)
    assert rules == {"j1": "abduction", "j2": "hip", "j3": "knee"}
    by_name = ImpedanceTargets.default(robot.joint_names)  # every joint "generic" by name
    by_role = ImpedanceTargets.default(robot.joint_names, rules=rules)
    assert np.diag(by_name.K_d(0.0)[0]).tolist() == [300, 300, 300]
    assert np.diag(by_role.K_d(0.0)[0]).tolist() == [500, 400, 350]
    assert default_key(robot.joint_names, 1.1) != default_key(robot.joint_names, 1.1, rules=rules)
    # the default leg's joints get by role what they got by name
    leg = load_robot(ROOT / "urdf/exo_leg_3dof.urdf")
    assert default_rules(leg) == {
        "hip_abduction": "abduction",
        "hip_flexion": "hip",
        "knee_flexion": "knee",
    }


def test_assignment_lines_say_what_and_why():
    pitch = load_robot(FAMILY / "exo_2dof_pitch.urdf")
    roles = identify_joints(pitch)
    maps = resolve_mapping(schwartz_table(), pitch.joint_names, roles=roles)
    lines = assignment_lines(pitch, roles=roles, maps=maps)
    assert len(lines) == 2
    assert lines[0].startswith("joint HipPitch: column hip_flexion, sign -1, schedule hip (")
    assert "axis +y" in lines[0] and "moves the foot posterior" in lines[0]
    assert lines[1].startswith("joint KneePitch: column knee_flexion, sign -1, schedule knee")
