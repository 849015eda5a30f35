<?xml version="1.0"?>
<package format="2">
  <name>coop</name>
  <version>0.1.0</version>
  <description>Arms, object and scenes for cooperative manipulation in Drake.</description>
  <maintainer email="coop@localhost">coop</maintainer>
  <license>BSD-3-Clause</license>
</package>
