<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hexa_common</name>
  <version>0.1.0</version>
  <description>The pure base every hexa package may import (no ROS import): the HexaError root of every user-facing error, the YAML source that remembers positions, the time grid of ticks and blocks.</description>
  <maintainer email="maintainers@users.noreply.hexa.example">Hexa maintainers</maintainer>
  <license file="LICENSE">Apache-2.0</license>

  <!-- rosdep keys of every module the package imports (tests/test_packages.py checks them) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
