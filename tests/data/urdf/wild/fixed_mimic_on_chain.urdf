<?xml version="1.0"?>
<!-- kinchain test file (written for the tests, CC0): class 1 ON the chain: the fixed tool joint carries a <mimic> (read as a fixed joint, one warning) -->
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
  <joint name="tool0_joint" type="fixed">
    <parent link="link3"/> <child link="tool0"/>
    <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
    <mimic joint="joint3" multiplier="2" offset="0.1"/>
  </joint>
</robot>
