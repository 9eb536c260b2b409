<?xml version="1.0"?>
<!--
  large_adult_leg: a fixed-pelvis right leg for a large adult (body height 1.90 m, 100 kg), written
  for exopin's robot family (tests/data/family). Segment lengths from Winter D.A. (2009),
  Biomechanics and Motor Control of Human Movement, 4th ed., Table 4.1: thigh 0.245 H = 0.4655 m,
  leg 0.246 H = 0.4674 m. Masses: thigh 10.0 % of body mass + 2 kg of exoskeleton link and cuff =
  12.00 kg; leg 4.65 % + foot 1.45 % (folded into the shank) + 3 kg of knee drive and cuff =
  9.10 kg. Centres of mass at 0.433 / 0.433 of the segment from the proximal joint (Winter);
  radii of gyration of de Leva (1996) Table 4 (thigh 0.329 / 0.329 / 0.149, shank 0.255 / 0.249 /
  0.103 of the segment length).
  Joint names follow OpenSim's Gait2392 convention, and so do the signs: hip_adduction_r is
  positive in adduction (axis +x: the right foot moves to the left, +y), hip_flexion_r positive in
  flexion (axis -y), knee_angle_r positive in EXTENSION (axis -y: OpenSim's knee angle is negative
  in flexion). Frame: x anterior, y left, z up.
  Effort limits: the static hip torque with the straight leg horizontal is
  9.81 (12.00*0.202 + 9.10*0.668) = 83 N m; gait needs far less (see
  scripts/inspect_robot.py): hip_adduction_r 150, hip_flexion_r 200, knee_angle_r 150 N m.
-->
<robot name="large_adult_leg">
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
  <joint name="hip_adduction_r" type="revolute">
    <parent link="pelvis"/>
    <child link="hip_frame"/>
    <origin xyz="0 0 0.0000" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5236" upper="0.3491" effort="150" velocity="8.0"/>
  </joint>
  <link name="hip_frame">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="hip_flexion_r" type="revolute">
    <parent link="hip_frame"/>
    <child link="femur_r"/>
    <origin xyz="0 0 0.0000" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5236" upper="1.9199" effort="200" velocity="8.0"/>
  </joint>
  <link name="femur_r">
    <inertial>
      <origin xyz="0.0000 0 -0.2016" rpy="0 0 0"/>
      <mass value="12.0000"/>
      <inertia ixx="0.281457" ixy="0" ixz="0" iyy="0.281457" iyz="0" izz="0.057729"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2328" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.4655"/></geometry>
      <material name="thigh_blue"/>
    </visual>
  </link>
  <joint name="knee_angle_r" type="revolute">
    <parent link="femur_r"/>
    <child link="tibia_r"/>
    <origin xyz="0 0 -0.4655" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0944" upper="0.0873" effort="150" velocity="8.0"/>
  </joint>
  <link name="tibia_r">
    <inertial>
      <origin xyz="0.0000 0 -0.2024" rpy="0 0 0"/>
      <mass value="9.1000"/>
      <inertia ixx="0.123259" ixy="0" ixz="0" iyy="0.129270" iyz="0" izz="0.021091"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2337" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.4674"/></geometry>
      <material name="shank_orange"/>
    </visual>
  </link>
  <joint name="ankle_r" type="fixed">
    <parent link="tibia_r"/>
    <child link="foot_r"/>
    <origin xyz="0 0 -0.4674" rpy="0 0 0"/>
  </joint>
  <link name="foot_r">
    <visual>
      <origin xyz="0.05 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="0.24 0.09 0.05"/></geometry>
      <material name="shank_orange"/>
    </visual>
  </link>
</robot>
