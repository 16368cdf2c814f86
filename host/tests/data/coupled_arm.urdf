<?xml version="1.0"?>
<!-- A 4-joint arm whose wrist pitch mimics the elbow with multiplier -1 and offset 0.1
     (a parallelogram-style coupling: the tool keeps the pitch shoulder + 0.1 whatever
     the elbow), so the chain base_link -> tool0 has 3 independent joints. The wrist's
     range [-1, 1] narrows the elbow's [-2.5, 2.5] to [-0.9, 1.1]. A two-finger gripper
     hangs off link4: finger_right mimics finger_left, off the chain to tool0 (held at
     zero there), and a coordinate of the chain base_link -> finger_right. -->
<robot name="coupled_arm">
  <link name="base_link"/>
  <link name="link1">
    <inertial><origin xyz="0 0 0.1"/><mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.008"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.15 0 0"/><mass value="1.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.012"/></inertial>
  </link>
  <link name="link3">
    <inertial><origin xyz="0.12 0 0"/><mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/></inertial>
  </link>
  <link name="link4">
    <inertial><origin xyz="0.04 0 0"/><mass value="0.4"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/></inertial>
  </link>
  <link name="tool0"/>
  <link name="finger_left">
    <inertial><mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/></inertial>
  </link>
  <link name="finger_right">
    <inertial><mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/></inertial>
  </link>
  <joint name="yaw" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="2"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="2"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="2"/>
  </joint>
  <joint name="wrist" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/>
    <mimic joint="elbow" multiplier="-1" offset="0.1"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link4"/><child link="tool0"/>
    <origin xyz="0.08 0 0.02" rpy="0 0 0"/>
  </joint>
  <joint name="finger_left_joint" type="prismatic">
    <parent link="link4"/><child link="finger_left"/>
    <origin xyz="0.06 0.01 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.03" effort="10" velocity="0.1"/>
  </joint>
  <joint name="finger_right_joint" type="prismatic">
    <parent link="link4"/><child link="finger_right"/>
    <origin xyz="0.06 -0.01 0" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.03" effort="10" velocity="0.1"/>
    <mimic joint="finger_left_joint"/>
  </joint>
</robot>
