<?xml version="1.0"?>
<!-- Two 2R arms on a torso that turns about z, as a humanoid's upper body: the case of a
     real robot file (Romeo's) whose right arm has a physically impossible inertia.
     r_upper's principal moments (0.01, 0.01, 0.03) violate the triangle inequality
     (0.01 + 0.01 < 0.03): no mass distribution has them. The left arm's chain from
     `base` moves the torso, which carries the right arm (joints at zero); the right
     arm's own chain moves r_upper itself. -->
<robot name="two_arms">
  <link name="base"/>
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.2"/>
      <mass value="4"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <link name="l_upper">
    <inertial>
      <origin xyz="0 0 -0.15"/>
      <mass value="1.2"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <link name="l_lower">
    <inertial>
      <origin xyz="0 0 -0.12"/>
      <mass value="1"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <link name="l_hand"/>
  <link name="r_upper">
    <inertial>
      <origin xyz="0 0 -0.15"/>
      <mass value="1.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <link name="r_lower">
    <inertial>
      <origin xyz="0 0 -0.12"/>
      <mass value="1"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <link name="r_hand"/>
  <joint name="torso_yaw" type="revolute">
    <parent link="base"/><child link="torso"/>
    <origin xyz="0 0 0.8"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="50" velocity="1"/>
  </joint>
  <joint name="l_shoulder" type="revolute">
    <parent link="torso"/><child link="l_upper"/>
    <origin xyz="0 0.2 0.3"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="20" velocity="2"/>
  </joint>
  <joint name="l_elbow" type="revolute">
    <parent link="l_upper"/><child link="l_lower"/>
    <origin xyz="0 0 -0.3"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2.5" effort="10" velocity="2"/>
  </joint>
  <joint name="l_wrist" type="fixed">
    <parent link="l_lower"/><child link="l_hand"/>
    <origin xyz="0 0 -0.25"/>
  </joint>
  <joint name="r_shoulder" type="revolute">
    <parent link="torso"/><child link="r_upper"/>
    <origin xyz="0 -0.2 0.3"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="20" velocity="2"/>
  </joint>
  <joint name="r_elbow" type="revolute">
    <parent link="r_upper"/><child link="r_lower"/>
    <origin xyz="0 0 -0.3"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2.5" effort="10" velocity="2"/>
  </joint>
  <joint name="r_wrist" type="fixed">
    <parent link="r_lower"/><child link="r_hand"/>
    <origin xyz="0 0 -0.25"/>
  </joint>
</robot>
