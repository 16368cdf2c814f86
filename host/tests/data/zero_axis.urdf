<?xml version="1.0"?>
<!-- A revolute joint whose axis is the zero vector. -->
<robot name="zero_axis">
  <link name="base"/><link name="tool"/>
  <joint name="bad_axis" type="revolute">
    <parent link="base"/><child link="tool"/><axis xyz="0 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
