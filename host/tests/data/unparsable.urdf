<?xml version="1.0"?>
<!-- Truncated XML: the robot element is never closed. -->
<robot name="unparsable">
  <link name="base"/><link name="tool"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="tool"/>
