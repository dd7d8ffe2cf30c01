<?xml version="1.0"?>
<!--
  A Cartesian robot: three prismatic joints along the world x, y and z axes carrying one body
  of 2 kg (the last one; the two carriages weigh 1 g each, point masses: MuJoCo refuses a
  moving body without mass), a point mass with no rotation. The minimal plant for contact
  studies (issue 23): no arm coupling, a joint-space inertia that does not change with posture,
  M = diag(2.002, 2.001, 2) kg. The end-effector frame `tool` sits at the body's
  centre (contract). Joints start at 0 with the frame at the world origin.
-->
<robot name="cartesian3">
  <material name="rail_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="body_orange"><color rgba="0.90 0.55 0.15 1"/></material>

  <link name="base_link"/>

  <joint name="x" type="prismatic">
    <parent link="base_link"/>
    <child link="carriage_x"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="10"/>
  </joint>
  <link name="carriage_x">
    <inertial>
      <mass value="0.001"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <geometry><box size="0.04 0.02 0.02"/></geometry>
      <material name="rail_grey"/>
    </visual>
  </link>

  <joint name="y" type="prismatic">
    <parent link="carriage_x"/>
    <child link="carriage_y"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="10"/>
  </joint>
  <link name="carriage_y">
    <inertial>
      <mass value="0.001"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <geometry><box size="0.02 0.04 0.02"/></geometry>
      <material name="rail_grey"/>
    </visual>
  </link>

  <joint name="z" type="prismatic">
    <parent link="carriage_y"/>
    <child link="body"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1000" velocity="10"/>
  </joint>
  <link name="body">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="body_orange"/>
    </visual>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="body"/>
    <child link="tool"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
