<?xml version="1.0"?>
<!-- adaptarm's built-in demonstration arm: four moving joints (three revolute, one prismatic) and a
     fixed tool, written for this project. A vertical column turns about z, a shoulder pitches about y,
     a telescopic forearm slides along x and a wrist turns about an oblique axis. Centres of mass are
     off the joint axes and inertias have products, so that every term of the dynamics is exercised.
     SI units. -->
<robot name="adaptarm_demo">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/>
    </inertial>
  </link>

  <joint name="column_yaw" type="revolute">
    <parent link="base_link"/>
    <child link="column"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="80" velocity="2.5"/>
  </joint>
  <link name="column">
    <inertial>
      <origin xyz="0.01 -0.005 0.15" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.016" ixy="0.0004" ixz="-0.0002" iyy="0.015" iyz="0.0003" izz="0.004"/>
    </inertial>
  </link>

  <joint name="shoulder_pitch" type="revolute">
    <parent link="column"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.3" rpy="0.1 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="60" velocity="2.5"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.2 0.02 -0.01" rpy="0 0.05 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.002" ixy="0.0001" ixz="0.0002" iyy="0.021" iyz="-0.0001" izz="0.022"/>
    </inertial>
  </link>

  <joint name="forearm_slide" type="prismatic">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.4 0 0" rpy="0 0 0.2"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.25" effort="200" velocity="0.5"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.1 0.01 0.005" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0006" ixy="0.00005" ixz="0" iyy="0.0035" iyz="0.00002" izz="0.0036"/>
    </inertial>
  </link>

  <joint name="wrist_roll" type="revolute">
    <parent link="forearm"/>
    <child link="wrist"/>
    <origin xyz="0.2 0 0" rpy="0 0.3 0"/>
    <axis xyz="0.6 0 0.8"/>
    <limit lower="-3.1" upper="3.1" effort="10" velocity="4.0"/>
  </joint>
  <link name="wrist">
    <inertial>
      <origin xyz="0.05 0.02 0.03" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0004" ixy="0.00002" ixz="-0.00003" iyy="0.0005" iyz="0.00001" izz="0.0003"/>
    </inertial>
  </link>

  <joint name="tool_mount" type="fixed">
    <parent link="wrist"/>
    <child link="tool"/>
    <origin xyz="0.08 0 0.02" rpy="0 0 0.5"/>
  </joint>
  <link name="tool">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.00012" iyz="0" izz="0.00012"/>
    </inertial>
  </link>
</robot>
