<?xml version="1.0"?>
<robot name="r">
  <link name="base"></link>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><child link="l1"/></joint>
</robot>
