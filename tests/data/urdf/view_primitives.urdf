<?xml version="1.0"?>
<!-- A small 3-joint arm whose visuals are boxes, cylinders and spheres only (no mesh files),
     written for kinchain's browser view tests and pictures (docs/view.md). Lengths in metres. -->
<robot name="view_primitives">
  <material name="steel"><color rgba="0.62 0.64 0.68 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.1 1"/></material>

  <link name="base_link">
    <visual name="plate">
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><box size="0.3 0.3 0.05"/></geometry>
      <material name="steel"/>
    </visual>
    <visual name="column">
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.3"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="shoulder">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.07" length="0.16"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <link name="upper_arm">
    <visual>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <geometry><box size="0.4 0.08 0.08"/></geometry>
      <material name="orange"/>
    </visual>
    <visual name="elbow">
      <origin xyz="0.4 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.12"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <link name="forearm">
    <visual>
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="0.3"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="tool">
    <visual>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="tip"><color rgba="0.1 0.5 0.9 1"/></material>
    </visual>
  </link>

  <joint name="yaw" type="revolute">
    <parent link="base_link"/><child link="shoulder"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="10" velocity="2"/>
  </joint>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder"/><child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-0.5" upper="2.0" effort="10" velocity="2"/>
  </joint>
  <joint name="elbow_pitch" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="2"/>
  </joint>
  <joint name="tool_mount" type="fixed">
    <parent link="forearm"/><child link="tool"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
</robot>
