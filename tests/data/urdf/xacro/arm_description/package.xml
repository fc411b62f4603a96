<?xml version="1.0"?>
<package format="3">
  <name>arm_description</name>
  <version>0.0.0</version>
  <description>kinchain test package: a xacro arm (CC0)</description>
  <maintainer email="none@example.com">kinchain</maintainer>
  <license>CC0</license>
</package>
