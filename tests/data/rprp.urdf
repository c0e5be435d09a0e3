<?xml version="1.0"?>
<!-- A 4-joint arm with two prismatic joints: a continuous column, a vertical lift, a revolute
     joint on a skew axis behind an origin turned by numeric (not 15-degree) angles, and a
     telescope along a skew axis. Plausible inertials in turned frames. -->
<robot name="rprp-arm">
  <link name="base_link"/>
  <link name="column">
    <inertial>
      <origin xyz="0.02 0.01 0.15" rpy="0 0 0.3"/>
      <mass value="6"/>
      <inertia ixx="0.07" ixy="0" ixz="0" iyy="0.08" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <link name="carriage">
    <inertial>
      <origin xyz="0.05 0 0.02" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <link name="arm">
    <inertial>
      <origin xyz="0.15 0.01 -0.01" rpy="0.1 0.2 0"/>
      <mass value="2"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.021"/>
    </inertial>
  </link>
  <link name="ram">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0004"/>
    </inertial>
  </link>
  <link name="tip"/>
  <joint name="column" type="continuous">
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="column"/>
    <axis xyz="0 0 1"/>
    <limit effort="100" velocity="2.0"/>
    <dynamics damping="1.5" friction="3.0"/>
  </joint>
  <joint name="lift" type="prismatic">
    <origin xyz="0.1 0 0.2" rpy="0 0 0"/>
    <parent link="column"/>
    <child link="carriage"/>
    <axis xyz="0 0 1"/>
    <limit effort="500" lower="0" upper="0.5" velocity="0.3"/>
    <dynamics damping="20" friction="5"/>
  </joint>
  <joint name="elbow" type="revolute">
    <origin xyz="0.4 0 0" rpy="0.3 0 0.2"/>
    <parent link="carriage"/>
    <child link="arm"/>
    <axis xyz="0 1 1"/>
    <limit effort="50" lower="-2" upper="2" velocity="1.5"/>
  </joint>
  <joint name="telescope" type="prismatic">
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <parent link="arm"/>
    <child link="ram"/>
    <axis xyz="0.6 0 0.8"/>
    <limit effort="200" lower="-0.1" upper="0.2" velocity="0.25"/>
  </joint>
  <joint name="ram-tip" type="fixed">
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <parent link="ram"/>
    <child link="tip"/>
  </joint>
</robot>
