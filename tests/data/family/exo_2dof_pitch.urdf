<?xml version="1.0"?>
<!--
  exo_2dof_pitch: a sagittal hip-knee exoskeleton leg (a right leg, fixed pelvis) with the naming
  and sign convention of many robot descriptions: joints HipPitch and KneePitch, both positive in
  EXTENSION. HipPitch turns about +y (a positive angle moves the foot backward: hip extension),
  KneePitch about -y (a positive angle moves the foot forward relative to the thigh: knee
  extension; its range -120 .. +5 deg therefore holds flexion in the negative angles).
  Written for exopin's robot family (tests/data/family). Body height 1.70 m, 70 kg; lengths from
  Winter (2009) Table 4.1 (thigh 0.245 H = 0.4165 m, leg 0.246 H = 0.4182 m); masses: thigh 10.0 % of body
  mass + 1.5 kg of exoskeleton = 8.50 kg, leg + foot 6.1 % + 2 kg = 6.27 kg; CoM at 0.433 of each
  segment; radii of gyration of de Leva (1996). Frame: x anterior, y left, z up.
  Effort limits 120 N m (hip) and 80 N m (knee): drives of the size of the Lokomat's.
-->
<robot name="exo_2dof_pitch">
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
  <joint name="HipPitch" type="revolute">
    <parent link="pelvis"/>
    <child link="Thigh"/>
    <origin xyz="0 0 0.0000" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.9199" upper="0.5236" effort="120" velocity="8.0"/>
  </joint>
  <link name="Thigh">
    <inertial>
      <origin xyz="0.0000 0 -0.1803" rpy="0 0 0"/>
      <mass value="8.5000"/>
      <inertia ixx="0.159603" ixy="0" ixz="0" iyy="0.159603" iyz="0" izz="0.032736"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2082" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.4165"/></geometry>
      <material name="thigh_blue"/>
    </visual>
  </link>
  <joint name="KneePitch" type="revolute">
    <parent link="Thigh"/>
    <child link="Shank"/>
    <origin xyz="0 0 -0.4165" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0944" upper="0.0873" effort="80" velocity="8.0"/>
  </joint>
  <link name="Shank">
    <inertial>
      <origin xyz="0.0000 0 -0.1811" rpy="0 0 0"/>
      <mass value="6.2700"/>
      <inertia ixx="0.067988" ixy="0" ixz="0" iyy="0.071304" iyz="0" izz="0.011633"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2091" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.4182"/></geometry>
      <material name="shank_orange"/>
    </visual>
  </link>
  <joint name="AnkleFixed" type="fixed">
    <parent link="Shank"/>
    <child link="Foot"/>
    <origin xyz="0 0 -0.4182" rpy="0 0 0"/>
  </joint>
  <link name="Foot">
    <visual>
      <origin xyz="0.05 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="0.24 0.09 0.05"/></geometry>
      <material name="shank_orange"/>
    </visual>
  </link>
</robot>
