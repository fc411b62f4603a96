<?xml version="1.0"?>
<!-- kinchain test file (written for the tests, CC0): class 7: ROS-Industrial layout, a fixed `base` leaf beside `tool0` -->
<robot name="arm">
  <link name="base_link"/>
  <link name="link1"/>
  <link name="link2"/>
  <link name="link3"/>
  <link name="tool0"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/> <child link="link1"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/> <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="10" velocity="1"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/> <child link="link2"/>
    <origin xyz="0.05 0 0.1" rpy="1.5707963267948966 0 0"/> <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="1"/>
  </joint>
  <joint name="joint3" type="continuous">
    <parent link="link2"/> <child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0.3"/> <axis xyz="0 0 1"/>
  </joint>
  <link name="flange"/>
  <link name="base"/>
  <joint name="flange_joint" type="fixed">
    <parent link="link3"/> <child link="flange"/>
    <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <joint name="flange-tool0" type="fixed">
    <parent link="flange"/> <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <!-- ROS-Industrial: the controller's base frame, a fixed leaf beside tool0 -->
  <joint name="base_link-base" type="fixed">
    <parent link="base_link"/> <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 -3.141592653589793"/>
  </joint>
</robot>
