<?xml version="1.0"?>
<!-- kinchain test file (CC0): properties, math, xacro args, a macro included through $(find ...) -->
<robot name="xarm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="prefix" default=""/>
  <xacro:arg name="reach" default="0.4"/>
  <xacro:property name="prefix" value="$(arg prefix)"/>
  <xacro:property name="base_height" value="0.25"/>
  <xacro:property name="upper_length" value="${2 * base_height + 0.05}"/>
  <xacro:property name="fore_length" value="$(arg reach)"/>
  <xacro:include filename="$(find parts_description)/urdf/segment.xacro"/>

  <material name="steel"><color rgba="0.6 0.6 0.65 1"/></material>

  <link name="${prefix}base_link">
    <visual>
      <geometry><cylinder radius="0.08" length="${base_height}"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <link name="${prefix}turret">
    <visual>
      <origin xyz="0 0 0.02" rpy="0 ${pi / 2} 0"/>
      <geometry><box size="0.1 0.12 0.04"/></geometry>
      <material name="blue"><color rgba="0 0 1 1"/></material>
    </visual>
  </link>
  <joint name="${prefix}turret_joint" type="continuous">
    <parent link="${prefix}base_link"/>
    <child link="${prefix}turret"/>
    <origin xyz="0 0 ${base_height}" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <xacro:segment name="${prefix}upper" parent="${prefix}turret" length="${upper_length}" lower="-90" upper="${45 * 2}">
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
  </xacro:segment>
  <xacro:segment name="${prefix}fore" parent="${prefix}upper_link" length="${fore_length}" lower="-135" upper="135">
    <origin xyz="0 0 ${upper_length}" rpy="0 0 ${pi / 6}"/>
  </xacro:segment>

  <link name="${prefix}tool0">
    <visual><geometry><sphere radius="0.02"/></geometry></visual>
  </link>
  <joint name="${prefix}tool0_joint" type="fixed">
    <parent link="${prefix}fore_link"/>
    <child link="${prefix}tool0"/>
    <origin xyz="0 0 ${fore_length}" rpy="${-pi / 2} 0 0"/>
  </joint>
</robot>
