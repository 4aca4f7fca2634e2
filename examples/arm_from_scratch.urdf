<?xml version="1.0"?>
<!-- A 3-joint arm written from scratch for examples/arm_from_scratch.toml: a column turning about
     the vertical (yaw), a shoulder and an elbow pitching in the vertical plane, and a tool on a
     fixed joint. Each link is a rod (inertia about its centre of mass m L^2 / 12 + m r^2 / 4
     across, m r^2 / 2 along it), written in the link's frame at the joint. -->
<robot name="arm_from_scratch">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="5.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.025"/>
    </inertial>
  </link>

  <joint name="yaw" type="revolute">
    <parent link="base_link"/>
    <child link="column"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="60" velocity="2.0"/>
  </joint>
  <link name="column">  <!-- rod along z: L = 0.3 m, r = 0.05 m, 2 kg -->
    <inertial>
      <origin xyz="0 0 0.15"/>
      <mass value="2.0"/>
      <inertia ixx="0.01625" ixy="0" ixz="0" iyy="0.01625" iyz="0" izz="0.0025"/>
    </inertial>
  </link>

  <joint name="shoulder" type="revolute">
    <parent link="column"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="40" velocity="2.0"/>
  </joint>
  <link name="upper_arm">  <!-- rod along x: L = 0.4 m, r = 0.04 m, 1.5 kg -->
    <inertial>
      <origin xyz="0.2 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0012" ixy="0" ixz="0" iyy="0.0206" iyz="0" izz="0.0206"/>
    </inertial>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="20" velocity="3.0"/>
  </joint>
  <link name="forearm">  <!-- rod along x: L = 0.35 m, r = 0.03 m, 1 kg -->
    <inertial>
      <origin xyz="0.175 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00045" ixy="0" ixz="0" iyy="0.010433" iyz="0" izz="0.010433"/>
    </inertial>
  </link>

  <joint name="tool_mount" type="fixed">
    <parent link="forearm"/>
    <child link="tool"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool">  <!-- a 0.3 kg sphere of radius 0.04 m, 3 cm out -->
    <inertial>
      <origin xyz="0.03 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.000192" ixy="0" ixz="0" iyy="0.000192" iyz="0" izz="0.000192"/>
    </inertial>
  </link>
</robot>
