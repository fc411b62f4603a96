<?xml version="1.0"?>
<package format="3">
  <name>parts_description</name>
  <version>0.0.0</version>
  <description>kinchain test package: xacro macros included through $(find) (CC0)</description>
  <maintainer email="none@example.com">kinchain</maintainer>
  <license>CC0</license>
</package>
