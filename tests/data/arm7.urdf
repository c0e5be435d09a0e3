<?xml version="1.0"?>
<!-- A 7-joint arm laid out like the KUKA LBR iiwa 14 R820 (kuka_experimental,
     lbr_iiwa_14_r820_macro.xacro: joint origins turned by rpy so that every axis is a local z),
     with plausible inertials: centres of mass off the axes, tensors in turned frames. Fixed
     links test the merging of inertias: a mass on link 4 off the chain (a sensor), a
     flange with mass after joint 7, and a massless tool0 as the tip. -->
<robot name="arm7 (iiwa-like)">
  <link name="world"/>
  <joint name="world-base" type="fixed">
    <origin xyz="0.1 -0.2 0.05" rpy="0 0 1.5707963267948966"/>
    <parent link="world"/>
    <child link="link_0"/>
  </joint>
  <link name="link_0">
    <inertial>
      <origin xyz="-0.1 0 0.07" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="0 -0.03 0.12" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.09" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="0.0003 0.059 0.042" rpy="0.2 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.018" iyz="0" izz="0.044"/>
    </inertial>
  </link>
  <link name="link_3">
    <inertial>
      <origin xyz="0 0.03 0.13" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.08" ixy="0.001" ixz="0" iyy="0.075" iyz="0.002" izz="0.01"/>
    </inertial>
  </link>
  <link name="link_4">
    <inertial>
      <origin xyz="0 0.067 0.034" rpy="0 0.3 0.1"/>
      <mass value="2.7"/>
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.029"/>
    </inertial>
  </link>
  <link name="sensor_4">
    <inertial>
      <origin xyz="0.01 0 0.02" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="link_4-sensor" type="fixed">
    <origin xyz="0.05 0.1 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link_4"/>
    <child link="sensor_4"/>
  </joint>
  <link name="link_5">
    <inertial>
      <origin xyz="0.0001 0.021 0.076" rpy="0 0 0"/>
      <mass value="1.7"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.018" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <link name="link_6">
    <inertial>
      <origin xyz="0 0.0006 0.0004" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.0036" iyz="0" izz="0.0047"/>
    </inertial>
  </link>
  <link name="link_7">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <link name="flange">
    <inertial>
      <origin xyz="0 0.01 0.03" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0007" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <link name="tool0"/>
  <joint name="joint_a1" type="revolute">
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <parent link="link_0"/>
    <child link="link_1"/>
    <axis xyz="0 0 1"/>
    <limit effort="320" lower="-2.96705972839" upper="2.96705972839" velocity="1.4835298641951802"/>
    <dynamics damping="0.5" friction="1.2"/>
  </joint>
  <joint name="joint_a2" type="revolute">
    <origin xyz="0 0 0.2025" rpy="1.5707963267948966 0 3.141592653589793"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 0 1"/>
    <limit effort="320" lower="-2.09439510239" upper="2.09439510239" velocity="1.4835298641951802"/>
    <dynamics damping="0.5" friction="1.2"/>
  </joint>
  <joint name="joint_a3" type="revolute">
    <origin xyz="0 0.2045 0" rpy="1.5707963267948966 0 3.141592653589793"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="0 0 1"/>
    <limit effort="176" lower="-2.96705972839" upper="2.96705972839" velocity="1.7453292519943295"/>
  </joint>
  <joint name="joint_a4" type="revolute">
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="0 0 1"/>
    <limit effort="176" lower="-2.09439510239" upper="2.09439510239" velocity="1.3089969389957472"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="joint_a5" type="revolute">
    <origin xyz="0 0.1845 0" rpy="-1.5707963267948966 3.141592653589793 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="0 0 1"/>
    <limit effort="110" lower="-2.96705972839" upper="2.96705972839" velocity="2.2689280275926285"/>
  </joint>
  <joint name="joint_a6" type="revolute">
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" lower="-2.09439510239" upper="2.09439510239" velocity="2.356194490192345"/>
  </joint>
  <joint name="joint_a7" type="continuous">
    <origin xyz="0 0.081 0" rpy="-1.5707963267948966 3.141592653589793 0"/>
    <parent link="link_6"/>
    <child link="link_7"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" velocity="2.356194490192345"/>
  </joint>
  <joint name="joint_a7-flange" type="fixed">
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <parent link="link_7"/>
    <child link="flange"/>
  </joint>
  <joint name="flange-tool0" type="fixed">
    <origin xyz="0 0 0.02" rpy="0 0 -0.7853981633974483"/>
    <parent link="flange"/>
    <child link="tool0"/>
  </joint>
</robot>
