<?xml version="1.0"?>
<!-- One-joint arm of Li et al. (T-RO 2017), section V-B, swinging in the vertical x-z plane.
     The paper gives no link parameters ("a light robot link"): a 0.3 m link of 0.5 kg,
     centre of mass at 0.15 m, is chosen; q = 0 hangs straight down. See README.md. -->
<robot name="one_joint">
  <link name="base"/>
  <link name="link">
    <inertial>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00375" ixy="0" ixz="0" iyy="0.00375" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.3"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.3"/></geometry>
    </collision>
  </link>
  <link name="handle"/>
  <joint name="joint" type="revolute">
    <parent link="base"/><child link="link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.5708" upper="1.5708" effort="40" velocity="6"/>
  </joint>
  <joint name="handle_fixed" type="fixed">
    <parent link="link"/><child link="handle"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
  </joint>
</robot>
