<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hexa_ros</name>
  <version>0.1.0</version>
  <description>ROS 2 glue every hexa node shares: loopback-only DDS environment and Fast DDS profile, the QoS of each stream, parameter declaration with ranges, the lock-step tick barrier and numpy/message conversions.</description>
  <maintainer email="maintainers@users.noreply.hexa.example">Hexa maintainers</maintainer>
  <license file="LICENSE">Apache-2.0</license>

  <!-- rosdep keys of every module the package imports (tests/test_packages.py checks them) -->
  <exec_depend>hexa_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- not imported: the middleware the loopback-only Fast DDS profile (config/fastdds_loopback.xml) configures -->
  <exec_depend>rmw_fastrtps_cpp</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
