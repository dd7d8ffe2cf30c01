<?xml version="1.0"?>
<!--
  The first three joints of pybullet's kuka_iiwa/model.urdf (pybullet_data), as shipped there:
  the root link lbr_iiwa_link_0 has mass 0 and a non-zero inertia tensor (rejected by rtdic's
  physics check before issue 13, although a link welded to the world cannot affect the
  dynamics), and every joint has <dynamics damping="0.5"/>. Link lbr_iiwa_mount is fixed to the
  root (welded too); lbr_iiwa_tip is fixed to link 3 (it moves). Masses, inertias, origins and
  limits are pybullet's; the tip frame is rtdic's. Used by tests/model/test_urdf_check.py and
  tests/sim/test_friction.py.
-->
<robot name="welded_root">
  <link name="lbr_iiwa_link_0">
    <inertial>
      <origin rpy="0 0 0" xyz="-0.1 0 0.07"/>
      <mass value="0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <joint name="lbr_iiwa_mount_joint" type="fixed">
    <parent link="lbr_iiwa_link_0"/>
    <child link="lbr_iiwa_mount"/>
    <origin rpy="0 0 0" xyz="0 0 0.05"/>
  </joint>
  <link name="lbr_iiwa_mount">
    <inertial>
      <mass value="0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="lbr_iiwa_joint_1" type="revolute">
    <parent link="lbr_iiwa_link_0"/>
    <child link="lbr_iiwa_link_1"/>
    <origin rpy="0 0 0" xyz="0 0 0.1575"/>
    <axis xyz="0 0 1"/>
    <limit effort="300" lower="-2.96705972839" upper="2.96705972839" velocity="10"/>
    <dynamics damping="0.5"/>
  </joint>
  <link name="lbr_iiwa_link_1">
    <inertial>
      <origin rpy="0 0 0" xyz="0 -0.03 0.12"/>
      <mass value="4"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.09" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <joint name="lbr_iiwa_joint_2" type="revolute">
    <parent link="lbr_iiwa_link_1"/>
    <child link="lbr_iiwa_link_2"/>
    <origin rpy="1.57079632679   0 3.14159265359" xyz="0 0 0.2025"/>
    <axis xyz="0 0 1"/>
    <limit effort="300" lower="-2.09439510239" upper="2.09439510239" velocity="10"/>
    <dynamics damping="0.5"/>
  </joint>
  <link name="lbr_iiwa_link_2">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0003 0.059 0.042"/>
      <mass value="4"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.018" iyz="0" izz="0.044"/>
    </inertial>
  </link>
  <joint name="lbr_iiwa_joint_3" type="revolute">
    <parent link="lbr_iiwa_link_2"/>
    <child link="lbr_iiwa_link_3"/>
    <origin rpy="1.57079632679 0 3.14159265359" xyz="0 0.2045 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="300" lower="-2.96705972839" upper="2.96705972839" velocity="10"/>
    <dynamics damping="0.5"/>
  </joint>
  <link name="lbr_iiwa_link_3">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0.03 0.13"/>
      <mass value="3"/>
      <inertia ixx="0.08" ixy="0" ixz="0" iyy="0.075" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="lbr_iiwa_tip_joint" type="fixed">
    <parent link="lbr_iiwa_link_3"/>
    <child link="lbr_iiwa_tip"/>
    <origin rpy="0 0 0" xyz="0 0 0.2"/>
  </joint>
  <link name="lbr_iiwa_tip"/>
</robot>
