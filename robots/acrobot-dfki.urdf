<?xml version='1.0' encoding='utf-8'?>
<robot name="acrobot_dfki">
  <link name="base_link"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.2 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="0.5234602302310271"/>
      <inertia ixx="2.6173011511551354e-05" ixy="0.0" ixz="0.0" iyy="0.010948790382272026" iyz="0.0" izz="0.010948790382272026"/>
    </inertial>
    <visual name="link1_body">
      <geometry>
        <cylinder radius="0.01" length="0.2"/>
      </geometry>
      <origin xyz="0.1 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="link"/>
    </visual>
    <visual name="joint1_passive">
      <geometry>
        <cylinder radius="0.02" length="0.03"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="passive"/>
    </visual>
    <collision name="link1_capsule_body">
      <geometry>
        <cylinder radius="0.01" length="0.2"/>
      </geometry>
      <origin xyz="0.1 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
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
      <origin xyz="0.2 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.25569305436052964 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="0.6255677234174437"/>
      <inertia ixx="3.1278386170872184e-05" ixy="0.0" ixz="0.0" iyy="0.009970894693799519" iyz="0.0" izz="0.009970894693799519"/>
    </inertial>
    <visual name="link2_body">
      <geometry>
        <cylinder radius="0.01" length="0.3"/>
      </geometry>
      <origin xyz="0.15 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="link"/>
    </visual>
    <visual name="joint2_active">
      <geometry>
        <cylinder radius="0.02" length="0.03"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="active"/>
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
  <link name="tip"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="0.0" velocity="10.0" lower="-3.141592653589793" upper="3.141592653589793"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.2 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="6.0" velocity="10.0" lower="-3.141592653589793" upper="3.141592653589793"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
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
  <transmission name="joint2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="joint2_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1.0</mechanicalReduction>
    </actuator>
  </transmission>
</robot>
