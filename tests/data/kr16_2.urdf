<?xml version="1.0"?>
<!-- KUKA KR 16-2 as the ROS-Industrial description writes it (kuka_experimental,
     kuka_kr16_support/urdf/kr16_2_macro.xacro, expanded: joint origins, axes, limits and
     speeds of its joint table; the flange 0.158 m from the A6 frame, tool0 = flange turned
     +90 deg about y). The ROS-I file carries placeholder inertials; these are the estimates of
     generator/descriptions/kr16.toml moved from its DH frames to these link frames (links 1
     and 3 in principal axes, turned by rpy, as CAD tools write them), and its friction as
     <dynamics>. Rotor inertias are not in URDF. -->
<robot name="kuka_kr16_2">
  <link name="base_link"/>
  <link name="link_1">
    <inertial>
      <origin xyz="0.08244684350608572 -0.007686573561809065 -0.1874457968240677" rpy="2.694781786916997 -0.8786679887153246 -0.04917628314216777"/>
      <mass value="100.317"/>
      <inertia ixx="3.1676739989923104" ixy="0" ixz="0" iyy="5.873021621301906" iyz="0" izz="5.9726371068241"/>
    </inertial>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="0.3191571006887504 -0.25 0.00819940964250574" rpy="0 0 0"/>
      <mass value="30.49"/>
      <inertia ixx="0.1974651475893734" ixy="1.5000000000320313e-05" ixz="-0.005210724827812416" iyy="2.253980485077074" iyz="0" izz="2.1251553374877004"/>
    </inertial>
  </link>
  <link name="link_3">
    <inertial>
      <origin xyz="-0.08407798772308539 0.012325773525570984 -0.013030519059421337" rpy="0.04586806048432244 -0.049009447229265826 -0.2979986476396021"/>
      <mass value="45.0276"/>
      <inertia ixx="0.819218717525602" ixy="0" ixz="0" iyy="1.2122958585921857" iyz="0" izz="1.6504180076668684"/>
    </inertial>
  </link>
  <link name="link_4">
    <inertial>
      <origin xyz="-0.17876537313432836 -0.006686567164179105 0" rpy="0 0 0"/>
      <mass value="12.5625"/>
      <inertia ixx="0.063438928358209" ixy="0.015016291343283585" ixz="0" iyy="0.39379445093731347" iyz="0" izz="0.4015727792955224"/>
    </inertial>
  </link>
  <link name="link_5">
    <inertial>
      <origin xyz="0.059368696896882074 0 0" rpy="0 0 0"/>
      <mass value="4.45713"/>
      <inertia ixx="0.0105222" ixy="0" ixz="0" iyy="0.020785511639328447" iyz="0" izz="0.020407111639328446"/>
    </inertial>
  </link>
  <link name="link_6">
    <inertial>
      <origin xyz="0.13240945315403357 0 0" rpy="0 0 0"/>
      <mass value="1.45306"/>
      <inertia ixx="0.00116921" ixy="0" ixz="0" iyy="0.0009687257517514764" iyz="0" izz="0.0009687257517514764"/>
    </inertial>
  </link>
  <link name="flange"/>
  <link name="tool0"/>
  <link name="base"/>
  <joint name="joint_a1" type="revolute">
    <origin xyz="0 0 0.675" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <axis xyz="0 0 -1"/>
    <limit effort="0" lower="-3.2288591161895095" upper="3.2288591161895095" velocity="2.7227136331111539"/>
    <dynamics damping="5.929" friction="23.1"/>
  </joint>
  <joint name="joint_a2" type="revolute">
    <origin xyz="0.26 0 0" rpy="0 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 1 0"/>
    <limit effort="0" lower="-2.705260340591211" upper="0.6108652381980153" velocity="2.7227136331111539"/>
    <dynamics damping="5.929" friction="23.1"/>
  </joint>
  <joint name="joint_a3" type="revolute">
    <origin xyz="0.68 0 0" rpy="0 0 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="0 1 0"/>
    <limit effort="0" lower="-2.2689280275926285" upper="2.6878070480712677" velocity="2.7227136331111539"/>
    <dynamics damping="5.929" friction="23.1"/>
  </joint>
  <joint name="joint_a4" type="revolute">
    <origin xyz="0.67 0 -0.035" rpy="0 0 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="-1 0 0"/>
    <limit effort="0" lower="-6.1086523819801535" upper="6.1086523819801535" velocity="5.759586531581287"/>
    <dynamics damping="0.99372" friction="4.55"/>
  </joint>
  <joint name="joint_a5" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="0 1 0"/>
    <limit effort="0" lower="-2.2689280275926285" upper="2.2689280275926285" velocity="5.759586531581287"/>
    <dynamics damping="0.99372" friction="4.55"/>
  </joint>
  <joint name="joint_a6" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="-1 0 0"/>
    <limit effort="0" lower="-6.1086523819801535" upper="6.1086523819801535" velocity="10.733774899765127"/>
    <dynamics damping="0.28812" friction="2.45"/>
  </joint>
  <joint name="joint_a6-flange" type="fixed">
    <origin xyz="0.158 0 0" rpy="0 0 0"/>
    <parent link="link_6"/>
    <child link="flange"/>
  </joint>
  <joint name="link_6-tool0" type="fixed">
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
    <parent link="flange"/>
    <child link="tool0"/>
  </joint>
  <joint name="base_link-base" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="base"/>
  </joint>
</robot>
