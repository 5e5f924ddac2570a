<?xml version="1.0"?>
<!-- Two-link arm of Li et al. (T-RO 2017), section V-A, in the vertical x-z plane (gravity -z).
     l1 = l2 = 0.42 m, lc1 = lc2 = 0.21 m, m1 = m2 = 2 kg, I1 = I2 = 0.5 kg m^2 (about the
     centre of mass, about the joint axis). Joint axes are -y so that positive angles turn
     the arm from +x towards +z (counter-clockwise seen in the x-z plane). See README.md. -->
<robot name="two_link">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.21 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/>
    </inertial>
    <visual>
      <origin xyz="0.21 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.02" length="0.42"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.21 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.02" length="0.42"/></geometry>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.21 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/>
    </inertial>
    <visual>
      <origin xyz="0.21 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.02" length="0.42"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.21 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.02" length="0.42"/></geometry>
    </collision>
  </link>
  <link name="end_effector"/>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="200" velocity="10"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.42 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="200" velocity="10"/>
  </joint>
  <joint name="ee_fixed" type="fixed">
    <parent link="link2"/><child link="end_effector"/>
    <origin xyz="0.42 0 0" rpy="0 0 0"/>
  </joint>
  <!-- SEA parameters of section V-A: K = 50 N m/rad, B = 0.2 kg m^2, D_theta = 1 N m s/rad.
       link_damping (D_q) is not given by the paper: 2.5 N m s/rad, the smallest round value for which the paper gains meet (62) at w = 0 (needs D_q > 2.03); see README.md. -->
  <transmission name="joint1_sea">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor1"><mechanicalReduction>1</mechanicalReduction></actuator>
    <sea stiffness="50" rotor_inertia="0.2" rotor_damping="1.0" link_damping="2.5" torque_limit="500"/>
  </transmission>
  <transmission name="joint2_sea">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor2"><mechanicalReduction>1</mechanicalReduction></actuator>
    <sea stiffness="50" rotor_inertia="0.2" rotor_damping="1.0" link_damping="2.5" torque_limit="500"/>
  </transmission>
</robot>
