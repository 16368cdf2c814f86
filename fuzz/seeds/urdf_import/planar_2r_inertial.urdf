<?xml version="1.0"?>
<!-- Planar 2R arm with inertias, for `chasles dynamics` against the textbook closed form
     (Spong, Hutchinson & Vidyasagar §7.4). Unit links, joints about z at x = 0 and x = 1.
     Link 1: 2.0 kg, centre of mass at x = 0.4, I_zz = 0.05 about it. Link 2: 1.0 kg at
     x = 0.3, I_zz = 0.02. The tool (fixed joint at x = 1 of link 2) carries a 0.5 kg
     point mass, which folds into link 2. A camera off link 1 (revolute joint, off the
     chain, at zero) adds 0.25 kg at x = 0.5 of link 1, with I_zz = 0.001. -->
<robot name="planar_2r_inertial">
  <link name="base">
    <inertial><mass value="10"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.045" iyz="0" izz="0.05"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <!-- rotated about z: I_zz is unchanged, the others mix -->
      <origin xyz="0.3 0 0" rpy="0 0 0.7"/>
      <mass value="1.0"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.018" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <link name="tool">
    <inertial><mass value="0.5"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <link name="camera">
    <inertial><mass value="0.25"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="10" velocity="2.0"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link2"/><child link="tool"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="camera_tilt" type="revolute">
    <parent link="link1"/><child link="camera"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
