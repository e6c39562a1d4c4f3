<?xml version="1.0"?>
<package format="2">
  <name>hfic_drake</name>
  <version>0.1.0</version>
  <description>Model files of hfic_drake: KUKA LWR IV+ and Franka Emika Panda arms, polishing tool, flat table, cylinder and sphere.</description>
  <maintainer email="hfic_drake@example.org">hfic_drake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
