<?xml version="1.0"?>
<!-- A mobile base: a floating joint from the world to the arm's base. -->
<robot name="floating_joint">
  <link name="world"/><link name="base"/><link name="tool"/>
  <joint name="free_flyer" type="floating">
    <parent link="world"/><child link="base"/>
  </joint>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="tool"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
