<?xml version="1.0"?>
<!-- Cylindrical PRP arm: a lift along z, a turn about z, a reach along -x. -->
<robot name="prismatic">
  <link name="base"/>
  <link name="carriage"/>
  <link name="turret"/>
  <link name="ram"/>
  <joint name="lift" type="prismatic">
    <parent link="base"/><child link="carriage"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.5" effort="100" velocity="0.25"/>
  </joint>
  <joint name="turn" type="revolute">
    <parent link="carriage"/><child link="turret"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/>
  </joint>
  <joint name="reach" type="prismatic">
    <parent link="turret"/><child link="ram"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.4" upper="0" effort="100" velocity="0.2"/>
  </joint>
</robot>
