"""The shipped leg against paper Table 1, the clinical sign convention, and the loader's errors."""

import numpy as np
import pinocchio as pin
import pytest
from conftest import write_urdf

from exopin.errors import JointNotFound, RobotError, RobotFileNotFound
from exopin.model.robot import load_robot

LINK = """
  <link name="{name}">
    <inertial><origin xyz="0 0 -0.2"/><mass value="{mass}"/>
      <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>
  </link>"""
JOINT = """
  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
    <origin xyz="0 0 -0.4"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="50" velocity="5"/></joint>"""


def test_table1_masses_lengths_and_centres_of_mass(leg):
    m = leg.model
    thigh, shank = m.getJointId("hip_flexion"), m.getJointId("knee_flexion")
    # Table 1's printed values, read from the URDF's text: measured exact (the default
    # tolerances, rel 1e-6 / rtol 1e-7, are rounding slack; the next digit would be 1e-3 off)
    assert m.inertias[thigh].mass == pytest.approx(8.78)
    assert m.inertias[shank].mass == pytest.approx(11.58)
    np.testing.assert_allclose(m.inertias[thigh].lever, [0, 0, -0.225])
    np.testing.assert_allclose(m.inertias[shank].lever, [0, 0, -0.185])
    # thigh length = knee joint's placement below the hip
    np.testing.assert_allclose(m.jointPlacements[shank].translation, [0, 0, -0.450])
    foot = m.getFrameId("foot")
    np.testing.assert_allclose(m.frames[foot].placement.translation, [0, 0, -0.375])
    assert leg.joint_names == ("hip_abduction", "hip_flexion", "knee_flexion")
    assert np.all(leg.effort_limits > 0) and np.all(leg.lower_limits < leg.upper_limits)


def _foot(leg, q):
    data = leg.model.createData()
    pin.framesForwardKinematics(leg.model, data, np.asarray(q, float))
    return data.oMf[leg.model.getFrameId("foot")].translation.copy()


def test_clinical_signs_move_the_foot_the_right_way(leg):
    rest = _foot(leg, [0, 0, 0])
    np.testing.assert_allclose(rest, [0, 0, -0.825], atol=1e-12)  # 0.45 + 0.375: measured exact
    # 0.3 rad about the hip moves the foot 0.825·sin 0.3 = 0.244 m, about the knee
    # 0.375·sin 0.3 = 0.111 m (measured): the thresholds 0.2 m and 0.1 m take the sign and
    # most of the size
    # abduction of a right leg: the foot moves to the right (−y) and up
    abducted = _foot(leg, [0.3, 0, 0])
    assert abducted[1] < -0.2 and abducted[2] > rest[2]
    # hip flexion: the foot moves forward (+x)
    assert _foot(leg, [0, 0.3, 0])[0] > 0.2
    # knee flexion with the thigh vertical: the foot moves backward (−x), in the sagittal plane
    # (|y| measured exactly 0; 1e-12 m of slack)
    flexed = _foot(leg, [0, 0, 0.3])
    assert flexed[0] < -0.1 and abs(flexed[1]) < 1e-12
    # gravity pulls the flexed hip back toward extension: G_hip = dV/dq > 0 at positive flexion
    g = pin.computeGeneralizedGravity(leg.model, leg.model.createData(), np.array([0, 0.3, 0]))
    assert g[1] > 0


def test_reduced_model_keeps_named_joints(leg):
    reduced = load_robot(
        leg.urdf_path, joints=["hip_flexion", "knee_flexion"], lock_at={"hip_abduction": 0.1}
    )
    assert reduced.joint_names == ("hip_flexion", "knee_flexion")
    assert reduced.locked == {"hip_abduction": 0.1}
    # the locked abduction tilts the leg sideways: the foot is off the sagittal plane
    data = reduced.model.createData()
    pin.framesForwardKinematics(reduced.model, data, np.zeros(2))
    # 0.825·sin 0.1 = 0.082 m off the plane (measured); 0.05 m takes the sign and most of it
    assert data.oMf[reduced.model.getFrameId("foot")].translation[1] < -0.05


def test_example_robot_data_human_left_leg():
    human = load_robot("human", joints=["left_hip_X", "left_hip_Y", "left_knee_Z"])
    assert human.n == 3 and human.source == "example-robot-data:human"
    assert sum(human.link_masses().values()) > 10.0  # a human leg's mass (measured 13.72 kg)


def test_missing_file(tmp_path):
    with pytest.raises(RobotFileNotFound, match="does not exist"):
        load_robot(tmp_path / "nope.urdf")


def test_malformed_xml(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(RobotError, match="XML"):
        load_robot(path)


def test_unknown_joint_lists_the_available_ones(leg):
    with pytest.raises(JointNotFound) as info:
        load_robot(leg.urdf_path, joints=["hip_flexion", "ankle"])
    assert "ankle" in str(info.value) and "knee_flexion" in str(info.value)
    assert info.value.available == list(leg.joint_names)


def test_unknown_model_name():
    with pytest.raises(RobotError, match="neither a URDF file nor a model"):
        load_robot("no_such_robot")


def _two_links(mass="2.0", ixx="0.02", iyy="0.02", izz="0.002", kind="revolute"):
    return (
        '  <link name="base"/>'
        + LINK.format(name="link", mass=mass, ixx=ixx, iyy=iyy, izz=izz)
        + JOINT.format(name="j", kind=kind, parent="base", child="link")
    )


def test_valid_minimal_urdf_loads(tmp_path):
    robot = load_robot(write_urdf(tmp_path / "ok.urdf", _two_links()))
    assert robot.joint_names == ("j",)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"mass": "0"}, "positive mass"),
        ({"mass": "-1"}, "positive mass"),
        ({"ixx": "-0.01"}, "non-physical inertia"),
        ({"ixx": "0.01", "iyy": "0.01", "izz": "0.05"}, "triangle"),
    ],
)
def test_non_physical_links(tmp_path, kwargs, message):
    with pytest.raises(RobotError, match=message):
        load_robot(write_urdf(tmp_path / "bad.urdf", _two_links(**kwargs)))


def test_model_without_revolute_joint(tmp_path):
    with pytest.raises(RobotError, match="revolute"):
        load_robot(write_urdf(tmp_path / "prismatic.urdf", _two_links(kind="prismatic")))


def test_summary_names_every_joint(leg):
    text = leg.summary()
    for name in leg.joint_names:
        assert name in text


def test_geometry_loads_for_the_shipped_leg(leg):
    robot = load_robot(leg.urdf_path, geometry=True)
    names = {g.name for g in robot.visual_model.geometryObjects}
    assert len(names) >= 6  # pelvis, hip bracket, thigh (2), shank (2), foot
    reduced = load_robot(leg.urdf_path, joints=["hip_flexion", "knee_flexion"], geometry=True)
    assert reduced.visual_model.ngeoms == robot.visual_model.ngeoms


def test_a_floating_base_model_without_joints_is_refused_with_an_example():
    with pytest.raises(RobotError) as info:
        load_robot("human")
    message = str(info.value)
    assert "root_joint (FreeFlyer)" in message and "choose the joints to actuate" in message
    assert 'robot = { urdf = "human", joints = ["left_hip_Z", "left_knee_Z"] }' in message
    assert "left_ankle_Z" in message  # the revolute joints are listed
    assert "\n" not in message


def test_sdf_model_is_refused_when_pinocchio_cannot_read_sdf():
    if hasattr(pin, "buildModelFromSdf"):
        pytest.skip("this Pinocchio reads SDF")
    with pytest.raises(RobotError, match=r"'cassie' is described in SDF .* give a URDF"):
        load_robot("cassie", joints=["hip_flexion_left"])


def test_links_named_like_their_joints_are_renamed_for_the_reduction():
    """anymal_c names links like joints; Pinocchio's reduction refused the shared frame names."""
    robot = load_robot("anymal_c", joints=["LF_HFE", "LF_KFE"])
    assert robot.joint_names == ("LF_HFE", "LF_KFE")
    names = [f.name for f in robot.model.frames]
    assert len(names) == len(set(names)) and "LF_KFE_link" in names


def test_point_mass_bodies_may_be_locked_but_not_actuated():
    """icub gives some bodies no rotational inertia: fine locked, not as an active body alone."""
    from exopin.model.robot import _check_inertias

    robot = load_robot("icub", joints=["l_hip_pitch", "l_knee"])
    assert robot.n == 2
    model = pin.Model(robot.model)
    inertia = model.inertias[1]
    model.inertias[1] = pin.Inertia(inertia.mass, inertia.lever, np.zeros((3, 3)))
    _check_inertias(model, "test", strict=False)  # a point mass is fine in the full model
    with pytest.raises(RobotError, match="non-physical inertia"):
        _check_inertias(model, "test")  # but not as the body of an active joint


def test_inverted_position_limits_are_refused(tmp_path):
    body = _two_links().replace('lower="-1" upper="1"', 'lower="1" upper="-1"')
    with pytest.raises(RobotError, match="lower position limit above the upper one"):
        load_robot(write_urdf(tmp_path / "limits.urdf", body))


def test_joint_names_keep_the_listed_order_and_pickle(leg):
    import pickle

    robot = load_robot(leg.urdf_path, joints=["knee_flexion", "hip_flexion"])
    assert robot.joint_names == ("hip_flexion", "knee_flexion")
    assert robot.joint_names.listed == ("knee_flexion", "hip_flexion")
    again = pickle.loads(pickle.dumps(robot.joint_names))
    assert again.listed == robot.joint_names.listed and again == robot.joint_names
    assert "follow the order of [robot] joints: knee_flexion, hip_flexion" in robot.summary()
    assert "in model order" in leg.summary() and "per-joint lists" not in leg.summary()
