<?xml version="1.0"?>
<!--
  exo_leg_4dof_active_ankle: a fixed-pelvis LEFT leg with four active joints: left_hip_roll (abduction
  positive: axis +x moves the left foot to the left, +y), left_hip_pitch (flexion positive: axis -y),
  left_knee_pitch (flexion positive: axis +y) and left_ankle_dorsiflexion (toes up positive: axis -y),
  driven by a 1 kg ankle module (foot + plate; the foot is no longer folded into the shank).
  Written for exopin's robot family (tests/data/family). Body height 1.75 m, 75 kg; lengths from
  Winter (2009) Table 4.1 (thigh 0.4287 m, leg 0.4305 m); masses: thigh 10.0 % + 1 kg = 8.50 kg, leg 4.65 % + 2 kg =
  5.49 kg, foot and ankle plate 1.0 kg with its CoM 5 cm anterior and 4 cm below the ankle and the
  inertia of a 0.26 m foot (radii of gyration 0.257 / 0.245 / 0.124 of its length, de Leva 1996).
  Frame: x anterior, y left, z up. Effort limits: hip 100 / 150, knee 100, ankle 20 N m (the foot's own
  gravity torque is about 0.5 N m; 20 N m leaves room for a patient's push-off resistance).
-->
<robot name="exo_leg_4dof_active_ankle">
  <material name="frame_grey"><color rgba="0.55 0.57 0.60 1.0"/></material>
  <material name="thigh_blue"><color rgba="0.20 0.45 0.75 1.0"/></material>
  <material name="shank_orange"><color rgba="0.90 0.55 0.20 1.0"/></material>
  <link name="pelvis">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><box size="0.14 0.30 0.10"/></geometry>
      <material name="frame_grey"/>
    </visual>
  </link>
  <joint name="left_hip_roll" type="revolute">
    <parent link="pelvis"/>
    <child link="left_hip_bracket"/>
    <origin xyz="0 0 0.0000" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3491" upper="0.5236" effort="100" velocity="8.0"/>
  </joint>
  <link name="left_hip_bracket">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="left_hip_pitch" type="revolute">
    <parent link="left_hip_bracket"/>
    <child link="left_thigh"/>
    <origin xyz="0 0 0.0000" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5236" upper="1.9199" effort="150" velocity="8.0"/>
  </joint>
  <link name="left_thigh">
    <inertial>
      <origin xyz="0.0000 0 -0.1856" rpy="0 0 0"/>
      <mass value="8.5000"/>
      <inertia ixx="0.169090" ixy="0" ixz="0" iyy="0.169090" iyz="0" izz="0.034682"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2144" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.4287"/></geometry>
      <material name="thigh_blue"/>
    </visual>
  </link>
  <joint name="left_knee_pitch" type="revolute">
    <parent link="left_thigh"/>
    <child link="left_shank"/>
    <origin xyz="0 0 -0.4287" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.0873" upper="2.0944" effort="100" velocity="8.0"/>
  </joint>
  <link name="left_shank">
    <inertial>
      <origin xyz="0.0000 0 -0.1864" rpy="0 0 0"/>
      <mass value="5.4875"/>
      <inertia ixx="0.063055" ixy="0" ixz="0" iyy="0.066130" iyz="0" izz="0.010789"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2152" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.4305"/></geometry>
      <material name="shank_orange"/>
    </visual>
  </link>
  <joint name="left_ankle_dorsiflexion" type="revolute">
    <parent link="left_shank"/>
    <child link="left_foot"/>
    <origin xyz="0 0 -0.4305" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5236" upper="0.3491" effort="20" velocity="10.0"/>
  </joint>
  <link name="left_foot">
    <inertial>
      <origin xyz="0.05 0 -0.04" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001039" ixy="0" ixz="0" iyy="0.004465" iyz="0" izz="0.004058"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.24 0.09 0.05"/></geometry>
      <material name="shank_orange"/>
    </visual>
  </link>
</robot>
