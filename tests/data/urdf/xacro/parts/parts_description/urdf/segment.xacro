<?xml version="1.0"?>
<!-- kinchain test file (CC0): a macro with parameters, a block parameter and a default -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="segment" params="name parent length:=0.3 lower upper *joint_origin">
    <link name="${name}_link">
      <visual>
        <origin xyz="0 0 ${length / 2}"/>
        <geometry><mesh filename="package://parts_description/meshes/segment.stl" scale="1 1 ${length}"/></geometry>
        <material name="steel"/>
      </visual>
    </link>
    <joint name="${name}_joint" type="revolute">
      <parent link="${parent}"/>
      <child link="${name}_link"/>
      <xacro:insert_block name="joint_origin"/>
      <axis xyz="0 1 0"/>
      <limit lower="${radians(lower)}" upper="${radians(upper)}" effort="10" velocity="1"/>
    </joint>
  </xacro:macro>
</robot>
