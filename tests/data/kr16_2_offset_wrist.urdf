<!-- The KUKA KR 16-2 of kr16_2.urdf with its wrist joints placed elsewhere on their axes, as
     some URDF files do (joint A5 0.3 m along axis 4, joint A6 0.05 m along axis 6, the flange
     0.05 m nearer): the same arm, whose axes 4 and 5 no longer meet at a joint origin. -->
<robot name="kuka_kr16_2_offset_wrist">
  <link name="base_link"/>
  <link name="link_1"/>
  <link name="link_2"/>
  <link name="link_3"/>
  <link name="link_4"/>
  <link name="link_5"/>
  <link name="link_6"/>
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
    <origin xyz="0.37 0 -0.035" rpy="0 0 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="-1 0 0"/>
    <limit effort="0" lower="-6.1086523819801535" upper="6.1086523819801535" velocity="5.759586531581287"/>
    <dynamics damping="0.99372" friction="4.55"/>
  </joint>
  <joint name="joint_a5" type="revolute">
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="0 1 0"/>
    <limit effort="0" lower="-2.2689280275926285" upper="2.2689280275926285" velocity="5.759586531581287"/>
    <dynamics damping="0.99372" friction="4.55"/>
  </joint>
  <joint name="joint_a6" type="revolute">
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="-1 0 0"/>
    <limit effort="0" lower="-6.1086523819801535" upper="6.1086523819801535" velocity="10.733774899765127"/>
    <dynamics damping="0.28812" friction="2.45"/>
  </joint>
  <joint name="joint_a6-flange" type="fixed">
    <origin xyz="0.108 0 0" rpy="0 0 0"/>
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
