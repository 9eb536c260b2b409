<?xml version="1.0"?>
<!--
  exo_leg_3dof: a fixed-pelvis right-leg gait-rehabilitation exoskeleton with three active joints
  (hip abduction, hip flexion, knee flexion), after Bakhtiari, Haghjoo & Taghizadeh (2024),
  "Model-free adaptive variable impedance control of gait rehabilitation exoskeleton", Table 1.

  Frame: x anterior, y to the left, z up; gravity is -z. The pelvis link is the fixed base and its
  origin is the right hip joint centre. Every joint angle is positive in the clinical sense for a
  right leg: abduction moves the foot to the right (-y), hip flexion moves it forward (+x), knee
  flexion moves the foot backward relative to the thigh. Hence the axes (-1 0 0), (0 -1 0), (0 1 0).

  Inertial parameters (each link is the robot link together with the patient's limb segment,
  paper section 2):
  - Thigh: L2 = 0.450 m, m2 = 8.78 kg, centre of mass 0.225 m below the hip (Table 1).
  - Shank (foot folded in): L3 = 0.375 m, m3 = 11.58 kg, centre of mass 0.185 m below the knee
    (Table 1). Table 1 makes the shank heavier than the thigh, the reverse of human segment ratios
    (Winter 2009: thigh 10.0 %, leg 4.65 % of body mass); it is plausible only as robot link plus limb
    (a knee actuator and shank cuff hanging on the shank), and is kept as the paper prints it.
  - Moments of inertia about the centre of mass from radii of gyration as fractions of segment
    length, de Leva P. (1996), "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
    J. Biomechanics 29(9):1223-1230, Table 4 (males):
      thigh: r_sagittal = r_transverse = 0.329, r_longitudinal = 0.149
      shank: r_sagittal = 0.255 (flexion axis, y), r_transverse = 0.249 (x), r_longitudinal = 0.103
    I = m (r L)^2:
      thigh: Ixx = Iyy = 8.78 (0.329 * 0.450)^2 = 0.19245, Izz = 8.78 (0.149 * 0.450)^2 = 0.03947
      shank: Ixx = 11.58 (0.249 * 0.375)^2 = 0.10097, Iyy = 11.58 (0.255 * 0.375)^2 = 0.10589,
             Izz = 11.58 (0.103 * 0.375)^2 = 0.01728                                  [kg m^2]
  - hip_abduction_link: the bracket between the two hip actuators, on the hip joint centre. The
    paper gives it no mass; 0.5 kg with a small inertia is a stated assumption (it only adds a
    little rotational inertia about the abduction axis).

  Joint limits (radians), a clinical range of motion that covers normal and crouch gait:
    hip_abduction  -20 deg (adduction) .. +30 deg; normal gait spans about -7..+5 deg of
                   abduction, crouch gait about -17..+7 deg (Schwartz 2008; OpenSim crouch2.mot).
    hip_flexion    -30 deg (extension) .. +110 deg; gait spans about -17..+42 deg.
    knee_flexion    -5 deg (hyperextension stop) .. +120 deg; gait spans 0..75 deg.
  Velocity limits 8 rad/s: the knee reaches about 6-7 rad/s (350-400 deg/s) in swing at fast speeds.
  Effort limits (N m), reasoned from this leg's own gravity load with the pelvis fixed: the static
  hip torque with the straight leg horizontal is 9.81 (8.78 * 0.225 + 11.58 * 0.635) = 91.5 N m and
  about 46 N m at 30 deg of flexion; the knee's largest static torque is 9.81 * 11.58 * 0.185 = 21 N m.
  The limits leave room for the inertial torques of swing and for patient resistance, and lie in
  the range of the peak ratings of powered hip and knee exoskeleton drives (about 100-150 N m):
    hip_abduction 100, hip_flexion 150, knee_flexion 100.
  Visual geometry: simple primitives (boxes, cylinders) for Meshcat.
-->
<robot name="exo_leg_3dof">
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

  <joint name="hip_abduction" type="revolute">
    <parent link="pelvis"/>
    <child link="hip_abduction_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.3491" upper="0.5236" effort="100" velocity="8.0"/>
  </joint>

  <link name="hip_abduction_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.045" length="0.12"/></geometry>
      <material name="joint_dark"/>
    </visual>
  </link>

  <joint name="hip_flexion" type="revolute">
    <parent link="hip_abduction_link"/>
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
