<?xml version="1.0"?>
<!-- kinchain test file (CC0): arm_description/urdf/arm.urdf.xacro expanded by hand
     with prefix:=left_ reach:=0.5 (base_height 0.25, upper_length 0.55, fore_length 0.5) -->
<robot name="xarm">
  <material name="steel"><color rgba="0.6 0.6 0.65 1"/></material>
  <link name="left_base_link">
    <visual>
      <geometry><cylinder radius="0.08" length="0.25"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <link name="left_turret">
    <visual>
      <origin xyz="0 0 0.02" rpy="0 1.5707963267948966 0"/>
      <geometry><box size="0.1 0.12 0.04"/></geometry>
      <material name="blue"><color rgba="0 0 1 1"/></material>
    </visual>
  </link>
  <joint name="left_turret_joint" type="continuous">
    <parent link="left_base_link"/> <child link="left_turret"/>
    <origin xyz="0 0 0.25"/> <axis xyz="0 0 1"/>
  </joint>
  <link name="left_upper_link">
    <visual>
      <origin xyz="0 0 0.275"/>
      <geometry><mesh filename="package://parts_description/meshes/segment.stl" scale="1 1 0.55"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <joint name="left_upper_joint" type="revolute">
    <parent link="left_turret"/> <child link="left_upper_link"/>
    <origin xyz="0 0 0.05"/> <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="10" velocity="1"/>
  </joint>
  <link name="left_fore_link">
    <visual>
      <origin xyz="0 0 0.25"/>
      <geometry><mesh filename="package://parts_description/meshes/segment.stl" scale="1 1 0.5"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <joint name="left_fore_joint" type="revolute">
    <parent link="left_upper_link"/> <child link="left_fore_link"/>
    <origin xyz="0 0 0.55" rpy="0 0 0.5235987755982988"/> <axis xyz="0 1 0"/>
    <limit lower="-2.356194490192345" upper="2.356194490192345" effort="10" velocity="1"/>
  </joint>
  <link name="left_tool0">
    <visual><geometry><sphere radius="0.02"/></geometry></visual>
  </link>
  <joint name="left_tool0_joint" type="fixed">
    <parent link="left_fore_link"/> <child link="left_tool0"/>
    <origin xyz="0 0 0.5" rpy="-1.5707963267948966 0 0"/>
  </joint>
</robot>
