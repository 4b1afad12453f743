<?xml version='1.0' encoding='utf-8'?>
<robot name="spatial_4r">
  <link name="base_link"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.15 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="0.3"/>
      <inertia ixx="1.5e-05" ixy="0.0" ixz="0.0" iyy="0.00225" iyz="0.0" izz="0.00225"/>
    </inertial>
    <visual name="link1_body">
      <geometry>
        <cylinder radius="0.01" length="0.3"/>
      </geometry>
      <origin xyz="0.15 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="link"/>
    </visual>
    <visual name="joint1_active">
      <geometry>
        <cylinder radius="0.02" length="0.03"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="active"/>
    </visual>
    <collision name="link1_capsule_body">
      <geometry>
        <cylinder radius="0.01" length="0.3"/>
      </geometry>
      <origin xyz="0.15 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </collision>
    <collision name="link1_capsule_cap0">
      <geometry>
        <sphere radius="0.01"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    </collision>
    <collision name="link1_capsule_cap1">
      <geometry>
        <sphere radius="0.01"/>
      </geometry>
      <origin xyz="0.3 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.15 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="0.3"/>
      <inertia ixx="1.5e-05" ixy="0.0" ixz="0.0" iyy="0.00225" iyz="0.0" izz="0.00225"/>
    </inertial>
    <visual name="link2_body">
      <geometry>
        <cylinder radius="0.01" length="0.3"/>
      </geometry>
      <origin xyz="0.15 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="link"/>
    </visual>
    <visual name="joint2_passive">
      <geometry>
        <cylinder radius="0.02" length="0.03"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="passive"/>
    </visual>
    <collision name="link2_capsule_body">
      <geometry>
        <cylinder radius="0.01" length="0.3"/>
      </geometry>
      <origin xyz="0.15 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </collision>
    <collision name="link2_capsule_cap0">
      <geometry>
        <sphere radius="0.01"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    </collision>
    <collision name="link2_capsule_cap1">
      <geometry>
        <sphere radius="0.01"/>
      </geometry>
      <origin xyz="0.3 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    </collision>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.15 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="0.3"/>
      <inertia ixx="1.5e-05" ixy="0.0" ixz="0.0" iyy="0.00225" iyz="0.0" izz="0.00225"/>
    </inertial>
    <visual name="link3_body">
      <geometry>
        <cylinder radius="0.01" length="0.3"/>
      </geometry>
      <origin xyz="0.15 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="link"/>
    </visual>
    <visual name="joint3_active">
      <geometry>
        <cylinder radius="0.02" length="0.03"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="-1.5707963267948966 1.5707963267948966 0.0"/>
      <material name="active"/>
    </visual>
    <collision name="link3_capsule_body">
      <geometry>
        <cylinder radius="0.01" length="0.3"/>
      </geometry>
      <origin xyz="0.15 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </collision>
    <collision name="link3_capsule_cap0">
      <geometry>
        <sphere radius="0.01"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    </collision>
    <collision name="link3_capsule_cap1">
      <geometry>
        <sphere radius="0.01"/>
      </geometry>
      <origin xyz="0.3 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    </collision>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0.15 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="0.3"/>
      <inertia ixx="1.5e-05" ixy="0.0" ixz="0.0" iyy="0.00225" iyz="0.0" izz="0.00225"/>
    </inertial>
    <visual name="link4_body">
      <geometry>
        <cylinder radius="0.01" length="0.3"/>
      </geometry>
      <origin xyz="0.15 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="link"/>
    </visual>
    <visual name="joint4_active">
      <geometry>
        <cylinder radius="0.02" length="0.03"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="active"/>
    </visual>
    <collision name="link4_capsule_body">
      <geometry>
        <cylinder radius="0.01" length="0.3"/>
      </geometry>
      <origin xyz="0.15 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </collision>
    <collision name="link4_capsule_cap0">
      <geometry>
        <sphere radius="0.01"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    </collision>
    <collision name="link4_capsule_cap1">
      <geometry>
        <sphere radius="0.01"/>
      </geometry>
      <origin xyz="0.3 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    </collision>
  </link>
  <link name="tip"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="10.0" velocity="10.0" lower="-3.141592653589793" upper="3.141592653589793"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.3 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit effort="0.0" velocity="10.0" lower="-3.141592653589793" upper="3.141592653589793"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.3 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="10.0" velocity="10.0" lower="-3.141592653589793" upper="3.141592653589793"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.3 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="10.0" velocity="10.0" lower="-3.141592653589793" upper="3.141592653589793"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link4"/>
    <child link="tip"/>
    <origin xyz="0.3 0.0 0.0" rpy="0.0 -0.0 0.0"/>
  </joint>
  <material name="link">
    <color rgba="0.62 0.64 0.68 1.0"/>
  </material>
  <material name="active">
    <color rgba="0.15 0.35 0.8 1.0"/>
  </material>
  <material name="passive">
    <color rgba="0.85 0.2 0.15 1.0"/>
  </material>
  <transmission name="joint1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="joint1_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1.0</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="joint3_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint3">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="joint3_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1.0</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="joint4_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint4">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="joint4_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1.0</mechanicalReduction>
    </actuator>
  </transmission>
</robot>
