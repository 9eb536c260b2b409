<?xml version="1.0"?>
<!--
  exo_leg_2dof_sagittal: the shipped 3-DOF leg without its hip abduction joint: a fixed-pelvis right
  leg moving in the sagittal plane only (hip flexion, knee flexion), like most treadmill gait
  trainers (the Lokomat's hip and knee drives). Links, masses, inertias, limits and the frame
  convention are those of exo_leg_3dof.urdf, whose header gives every source and reason; the
  abduction bracket (0.5 kg) is gone.
-->
<robot name="exo_leg_2dof_sagittal">
  <material name="frame_grey"><color rgba="0.55 0.57 0.60 1.0"/></material>
  <material name="thigh_blue"><color rgba="0.20 0.45 0.75 1.0"/></material>
  <material name="shank_orange"><color rgba="0.90 0.55 0.20 1.0"/></material>
  <material name="joint_dark"><color rgba="0.15 0.15 0.15 1.0"/></material>

  <link name="pelvis">
    <inertial>
      <origin xyz="0 0.09 0.05" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/>
    </inertial>
    <visual>
      <origin xyz="0 0.09 0.06" rpy="0 0 0"/>
      <geometry><box size="0.14 0.30 0.10"/></geometry>
      <material name="frame_grey"/>
    </visual>
  </link>

  <joint name="hip_flexion" type="revolute">
    <parent link="pelvis"/>
    <child link="thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5236" upper="1.9199" effort="150" velocity="8.0"/>
  </joint>

  <link name="thigh">
    <inertial>
      <origin xyz="0 0 -0.225" rpy="0 0 0"/>
      <mass value="8.78"/>
      <inertia ixx="0.19245" ixy="0" ixz="0" iyy="0.19245" iyz="0" izz="0.03947"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.45"/></geometry>
      <material name="thigh_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.05" length="0.10"/></geometry>
      <material name="joint_dark"/>
    </visual>
  </link>

  <joint name="knee_flexion" type="revolute">
    <parent link="thigh"/>
    <child link="shank"/>
    <origin xyz="0 0 -0.45" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.0873" upper="2.0944" effort="100" velocity="8.0"/>
  </joint>

  <link name="shank">
    <inertial>
      <origin xyz="0 0 -0.185" rpy="0 0 0"/>
      <mass value="11.58"/>
      <inertia ixx="0.10097" ixy="0" ixz="0" iyy="0.10589" iyz="0" izz="0.01728"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.375"/></geometry>
      <material name="shank_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.045" length="0.10"/></geometry>
      <material name="joint_dark"/>
    </visual>
  </link>

  <!-- The foot is folded into the shank's inertia (docs/method/plant.md#robot-and-limb); this
       link only marks the ankle and draws a sole. -->
  <joint name="ankle_fixed" type="fixed">
    <parent link="shank"/>
    <child link="foot"/>
    <origin xyz="0 0 -0.375" rpy="0 0 0"/>
  </joint>

  <link name="foot">
    <visual>
      <origin xyz="0.05 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="0.24 0.09 0.05"/></geometry>
      <material name="shank_orange"/>
    </visual>
  </link>
</robot>
