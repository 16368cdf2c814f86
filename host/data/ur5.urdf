<?xml version="1.0"?>
<!--
  UR5-class arm for chasles, written from the published UR5 standard DH parameters
  (not Universal Robots' own description; no meshes):

    joint   a [m]      alpha [rad]   d [m]      theta offset
      1     0           pi/2         0.089159   0
      2    -0.425       0            0          0
      3    -0.39225     0            0          0
      4     0           pi/2         0.10915    0
      5     0          -pi/2         0.09465    0
      6     0           0            0.0823     0

  The link frames are the DH frames, so this file and the DH table give the same poses
  and Jacobians with no fixed offset. DH: i-1_T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i),
  regrouped as [Tx(a_{i-1}) Rx(alpha_{i-1}) Tz(d_i)] Rz(q_i), so joint i's URDF origin is
    xyz = (a_{i-1}, -d_i sin(alpha_{i-1}), d_i cos(alpha_{i-1})), rpy = (alpha_{i-1}, 0, 0)
  and joint i turns about the z axis of its frame. Link i's frame is DH frame i before its
  Tx(a_i) Rx(alpha_i); tool0 is DH frame 6 (a_6 = alpha_6 = 0: it coincides with
  wrist_3_link, joined by a fixed joint as in ROS descriptions).

  Limits: +-2 pi on every joint, 3.15 rad/s (UR5 data sheet: 180 deg/s).

  Inertias: masses and centres of mass are Universal Robots' published UR5 values
  ("Parameters for calculations of kinematics and dynamics", given in DH frame i),
  moved into link i's frame by Tx(a_i) Rx(alpha_i); the rotational inertias are the
  uniform-cylinder approximations of ROS's ur_description (radius 0.06 m, lengths 0.15,
  0.425, 0.39225, 0.12, 0.12; wrist 3: radius 0.0375 m, length 0.0345 m), each cylinder
  along its link (x for the upper arm and forearm, the joint axis z otherwise). The base
  link's inertial (4 kg) is fixed to the base and does not enter the joint torques.
-->
<robot name="ur5">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.00443333333" ixy="0" ixz="0" iyy="0.00443333333" iyz="0" izz="0.0072"/>
    </inertial>
  </link>
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 -0.00193 -0.02561" rpy="0 0 0"/>
      <mass value="3.7"/>
      <inertia ixx="0.0102675" ixy="0" ixz="0" iyy="0.0102675" iyz="0" izz="0.00666"/>
    </inertial>
  </link>
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="-0.2125 0 0.11336" rpy="0 0 0"/>
      <mass value="8.393"/>
      <inertia ixx="0.0151074" ixy="0" ixz="0" iyy="0.133885835" iyz="0" izz="0.133885835"/>
    </inertial>
  </link>
  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.24225 0 0.0265" rpy="0 0 0"/>
      <mass value="2.275"/>
      <inertia ixx="0.004095" ixy="0" ixz="0" iyy="0.0312168035" iyz="0" izz="0.0312168035"/>
    </inertial>
  </link>
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 -0.01634 -0.0018" rpy="0 0 0"/>
      <mass value="1.219"/>
      <inertia ixx="0.0025599" ixy="0" ixz="0" iyy="0.0025599" iyz="0" izz="0.0021942"/>
    </inertial>
  </link>
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0.01634 -0.0018" rpy="0 0 0"/>
      <mass value="1.219"/>
      <inertia ixx="0.0025599" ixy="0" ixz="0" iyy="0.0025599" iyz="0" izz="0.0021942"/>
    </inertial>
  </link>
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0 -0.001159" rpy="0 0 0"/>
      <mass value="0.1879"/>
      <inertia ixx="8.4695925e-05" ixy="0" ixz="0" iyy="8.4695925e-05" iyz="0" izz="0.000132117187"/>
    </inertial>
  </link>
  <link name="tool0"/>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.089159" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150.0" velocity="3.15"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150.0" velocity="3.15"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.425 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150.0" velocity="3.15"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.39225 0 0.10915" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.15"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 -0.09465 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.15"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0.0823 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.15"/>
  </joint>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
