<?xml version="1.0"?>
<!-- Two revolute joints with fixed joints before, between and after them, unnormalised
     axes, and side branches (a camera, a gripper finger) that are not on the chain
     base -> tool. The fixed transforms must fold into the neighbouring joints:
       mount(fixed) j1(axis 0 0 2) bracket(fixed) j2(axis 1 1 0) flange(fixed). -->
<robot name="fixed_middle">
  <link name="base"/>
  <link name="pedestal"/>
  <link name="link1"/>
  <link name="bracket"/>
  <link name="link2"/>
  <link name="tool"/>
  <link name="camera"/>
  <link name="finger"/>
  <joint name="mount" type="fixed">
    <parent link="base"/><child link="pedestal"/>
    <origin xyz="0.1 0.2 0.3" rpy="0.1 0.2 0.3"/>
  </joint>
  <joint name="j1" type="revolute">
    <parent link="pedestal"/><child link="link1"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 2"/>
    <limit lower="-2" upper="2" effort="1" velocity="1.5"/>
  </joint>
  <joint name="bracket_joint" type="fixed">
    <parent link="link1"/><child link="bracket"/>
    <origin xyz="0.4 0 0" rpy="1.5707963267948966 0 0.3"/>
  </joint>
  <joint name="camera_joint" type="fixed">
    <parent link="link1"/><child link="camera"/>
    <origin xyz="0 0.1 0.1" rpy="0 0 0"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="bracket"/><child link="link2"/>
    <origin xyz="0 0.2 0" rpy="0 0.5 0"/>
    <axis xyz="1 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1.5"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="link2"/><child link="tool"/>
    <origin xyz="0 0 0.1" rpy="0 0 -0.7"/>
  </joint>
  <joint name="finger_joint" type="prismatic">
    <parent link="link2"/><child link="finger"/>
    <origin xyz="0 0.05 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="0.1"/>
  </joint>
</robot>
